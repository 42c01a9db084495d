//! parvo-io: the one place in parvo that touches files.
//!
//! * [`load_image`] decodes any format the `image` crate reads (PNG, JPEG, BMP,
//!   TGA, GIF, TIFF, HDR, PNM, WebP, QOI). It reads the header first and refuses
//!   an image above a texel limit *before* decoding, and it sets the decoder's
//!   own limits so that a hostile file cannot make it allocate without bound.
//! * [`load_texture`] builds a [`parvo_core::Texture`] from a file, with the
//!   default sRGB rule of [`LoadedImage::default_srgb`].
//! * [`write_png_atomic`] / [`write_png16_atomic`] write a PNG to a temporary
//!   file in the target directory, then rename it over the target: an output is
//!   written whole or not at all; [`write_bytes_atomic`] does the same for
//!   any file contents (text reports, JSON).
//!
//! Scene files (OBJ, glTF, X3D) are read by the parvo-scene crate, which
//! decodes their textures with [`load_image`] / [`load_image_bytes`].
//!
//! Every error names the file it is about.

use image::{DynamicImage, ImageDecoder, ImageError, ImageReader};
use parvo_core::{Texture, TextureOptions};
use std::fmt;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Default largest accepted image, in texels (2^28 = 16384 x 16384).
pub const DEFAULT_MAX_TEXELS: u64 = 1 << 28;

/// Limits applied while loading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoadOptions {
    /// Largest width x height accepted; checked from the header, before decoding.
    pub max_texels: u64,
    /// Largest total allocation the decoder may make, in bytes. `None`: 16 bytes
    /// per allowed texel (RGBA f32, the widest decoded format) plus 64 MiB for
    /// metadata and decoder state.
    pub max_alloc: Option<u64>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions { max_texels: DEFAULT_MAX_TEXELS, max_alloc: None }
    }
}

impl LoadOptions {
    /// The decoder allocation limit actually applied.
    pub fn effective_max_alloc(&self) -> u64 {
        self.max_alloc.unwrap_or_else(|| self.max_texels.saturating_mul(16).saturating_add(64 << 20))
    }
}

/// Decoded texel values, in the file's own sample type.
#[derive(Debug, Clone, PartialEq)]
pub enum ImageData {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

impl ImageData {
    pub fn len(&self) -> usize {
        match self {
            ImageData::U8(v) => v.len(),
            ImageData::U16(v) => v.len(),
            ImageData::F32(v) => v.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// "u8", "u16" or "f32".
    pub fn dtype(&self) -> &'static str {
        match self {
            ImageData::U8(_) => "u8",
            ImageData::U16(_) => "u16",
            ImageData::F32(_) => "f32",
        }
    }
}

/// An image as decoded from a file: row-major, row 0 at the top, `channels`
/// interleaved (1 grey, 2 grey + alpha, 3 RGB, 4 RGBA, as in the file).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedImage {
    pub width: u32,
    pub height: u32,
    pub channels: u32,
    pub data: ImageData,
    /// Whether the colour channels should be taken as sRGB-encoded when no one
    /// says otherwise: true for 8-bit files (PNG, JPEG ... 8-bit grey and colour
    /// are sRGB by convention), false for 16-bit and float files (taken as linear).
    pub default_srgb: bool,
}

/// Everything that can go wrong in file I/O. Every message names the file.
#[derive(Debug)]
pub enum IoError {
    /// The file does not exist.
    NotFound { path: PathBuf },
    /// Any other operating-system error (permissions, a directory, disk full ...).
    Io { path: PathBuf, source: io::Error },
    /// The file is not an image parvo can read, or it is truncated or corrupt.
    Decode { path: PathBuf, message: String },
    /// The image is above the configured size or allocation limit.
    TooLarge { path: PathBuf, detail: String },
    /// The pixels could not be encoded (bad shape, encoder failure).
    Encode { path: PathBuf, message: String },
    /// The decoded image was refused by parvo-core.
    Core { path: PathBuf, source: parvo_core::Error },
}

impl IoError {
    /// The file this error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::NotFound { path }
            | IoError::Io { path, .. }
            | IoError::Decode { path, .. }
            | IoError::TooLarge { path, .. }
            | IoError::Encode { path, .. }
            | IoError::Core { path, .. } => path,
        }
    }

    fn io(path: &Path, e: io::Error) -> IoError {
        match e.kind() {
            io::ErrorKind::NotFound => IoError::NotFound { path: path.to_path_buf() },
            io::ErrorKind::UnexpectedEof | io::ErrorKind::InvalidData => {
                IoError::Decode { path: path.to_path_buf(), message: format!("truncated or corrupt: {e}") }
            }
            _ => IoError::Io { path: path.to_path_buf(), source: e },
        }
    }

    fn image(path: &Path, e: ImageError) -> IoError {
        let p = path.to_path_buf();
        match e {
            ImageError::IoError(e) => IoError::io(path, e),
            ImageError::Limits(l) => IoError::TooLarge { path: p, detail: l.to_string() },
            ImageError::Unsupported(u) => IoError::Decode { path: p, message: format!("unsupported image: {u}") },
            ImageError::Decoding(d) => IoError::Decode { path: p, message: d.to_string() },
            ImageError::Encoding(d) => IoError::Encode { path: p, message: d.to_string() },
            ImageError::Parameter(d) => IoError::Decode { path: p, message: d.to_string() },
        }
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IoError::NotFound { path } => write!(f, "{}: file not found", path.display()),
            IoError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            IoError::Decode { path, message } => write!(f, "{}: cannot decode image: {message}", path.display()),
            IoError::TooLarge { path, detail } => write!(f, "{}: image too large: {detail}", path.display()),
            IoError::Encode { path, message } => write!(f, "{}: cannot encode image: {message}", path.display()),
            IoError::Core { path, source } => write!(f, "{}: {source}", path.display()),
        }
    }
}

impl std::error::Error for IoError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            IoError::Io { source, .. } => Some(source),
            IoError::Core { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Decode an image file. The header is read first; an image with more than
/// `opts.max_texels` texels is refused with [`IoError::TooLarge`] before any
/// pixel is decoded. The decoder itself runs under `image::Limits` (largest
/// side, largest allocation), so a file that lies in its header still cannot
/// allocate without bound.
pub fn load_image(path: &Path, opts: LoadOptions) -> Result<LoadedImage, IoError> {
    let p = path.to_path_buf();
    if path.is_dir() {
        return Err(IoError::Io { path: p, source: io::Error::other("is a directory, not an image file") });
    }
    let reader = ImageReader::open(path).map_err(|e| IoError::io(path, e))?;
    decode_with_limits(reader, path, opts)
}

/// Decode an image held in memory (a texture embedded in a scene file: a .glb
/// buffer view, a data URI), under the same limits as [`load_image`]. The
/// format is found from the content; `name` only names the image in errors
/// (e.g. `scene.glb#images[2]`).
pub fn load_image_bytes(bytes: &[u8], name: &Path, opts: LoadOptions) -> Result<LoadedImage, IoError> {
    let reader = ImageReader::new(io::Cursor::new(bytes));
    decode_with_limits(reader, name, opts)
}

fn decode_with_limits<R: io::BufRead + io::Seek>(
    mut reader: ImageReader<R>,
    path: &Path,
    opts: LoadOptions,
) -> Result<LoadedImage, IoError> {
    let p = path.to_path_buf();
    reader = reader.with_guessed_format().map_err(|e| IoError::io(path, e))?;
    if reader.format().is_none() {
        return Err(IoError::Decode { path: p, message: "not a recognised image format".into() });
    }
    let side = u32::try_from(opts.max_texels).unwrap_or(u32::MAX);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(side);
    limits.max_image_height = Some(side);
    limits.max_alloc = Some(opts.effective_max_alloc());
    reader.limits(limits.clone());

    // Header only: no pixel is decoded yet.
    let mut decoder = reader.into_decoder().map_err(|e| IoError::image(path, e))?;
    let (w, h) = decoder.dimensions();
    let texels = w as u64 * h as u64;
    if texels > opts.max_texels {
        return Err(IoError::TooLarge {
            path: p,
            detail: format!(
                "{w}x{h} = {texels} texels, above the limit of {} (raise LoadOptions::max_texels to allow it)",
                opts.max_texels
            ),
        });
    }
    if w == 0 || h == 0 {
        return Err(IoError::Decode { path: p, message: format!("image has a zero size ({w}x{h})") });
    }
    // As image's own `decode` does: the output buffer counts against the allocation
    // limit, and the decoder keeps only the rest for its own state.
    let total = decoder.total_bytes();
    if limits.reserve(total).is_err() {
        return Err(IoError::TooLarge {
            path: p,
            detail: format!(
                "{w}x{h} needs {total} bytes decoded, above the allocation limit of {} bytes",
                opts.effective_max_alloc()
            ),
        });
    }
    limits.max_image_width = Some(w);
    limits.max_image_height = Some(h);
    decoder.set_limits(limits).map_err(|e| IoError::image(path, e))?;
    let orientation = decoder.orientation().unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut img = DynamicImage::from_decoder(decoder).map_err(|e| IoError::image(path, e))?;
    img.apply_orientation(orientation);
    Ok(from_dynamic(img))
}

fn from_dynamic(img: DynamicImage) -> LoadedImage {
    let (width, height) = (img.width(), img.height());
    let (channels, data) = match img {
        DynamicImage::ImageLuma8(b) => (1, ImageData::U8(b.into_raw())),
        DynamicImage::ImageLumaA8(b) => (2, ImageData::U8(b.into_raw())),
        DynamicImage::ImageRgb8(b) => (3, ImageData::U8(b.into_raw())),
        DynamicImage::ImageRgba8(b) => (4, ImageData::U8(b.into_raw())),
        DynamicImage::ImageLuma16(b) => (1, ImageData::U16(b.into_raw())),
        DynamicImage::ImageLumaA16(b) => (2, ImageData::U16(b.into_raw())),
        DynamicImage::ImageRgb16(b) => (3, ImageData::U16(b.into_raw())),
        DynamicImage::ImageRgba16(b) => (4, ImageData::U16(b.into_raw())),
        DynamicImage::ImageRgb32F(b) => (3, ImageData::F32(b.into_raw())),
        DynamicImage::ImageRgba32F(b) => (4, ImageData::F32(b.into_raw())),
        other => (4, ImageData::F32(other.into_rgba32f().into_raw())),
    };
    let default_srgb = matches!(data, ImageData::U8(_));
    LoadedImage { width, height, channels, data, default_srgb }
}

/// Build a core texture (with its full mip pyramid) from a loaded image.
/// `srgb`: `None` applies [`LoadedImage::default_srgb`]. `path` only names the
/// file in errors.
pub fn texture_from_image(
    img: &LoadedImage,
    srgb: Option<bool>,
    opts: LoadOptions,
    path: &Path,
) -> Result<Texture, IoError> {
    let mut topts = TextureOptions { srgb: srgb.unwrap_or(img.default_srgb), ..TextureOptions::default() };
    topts.limits.max_texels = opts.max_texels;
    let (w, h, c) = (img.width, img.height, img.channels);
    let r = match &img.data {
        ImageData::U8(d) => Texture::from_u8(d, w, h, c, topts),
        ImageData::U16(d) => Texture::from_u16(d, w, h, c, topts),
        ImageData::F32(d) => Texture::from_f32(d, w, h, c, topts),
    };
    r.map_err(|source| IoError::Core { path: path.to_path_buf(), source })
}

/// Load a file as a core texture. `srgb`: `None` = the file's default
/// ([`LoadedImage::default_srgb`]), `Some(b)` overrides it.
pub fn load_texture(path: &Path, srgb: Option<bool>, opts: LoadOptions) -> Result<Texture, IoError> {
    let img = load_image(path, opts)?;
    texture_from_image(&img, srgb, opts, path)
}

fn colour_type(channels: u32, sixteen: bool) -> Option<image::ExtendedColorType> {
    use image::ExtendedColorType as E;
    Some(match (channels, sixteen) {
        (1, false) => E::L8,
        (2, false) => E::La8,
        (3, false) => E::Rgb8,
        (4, false) => E::Rgba8,
        (1, true) => E::L16,
        (2, true) => E::La16,
        (3, true) => E::Rgb16,
        (4, true) => E::Rgba16,
        _ => return None,
    })
}

fn check_write_shape(path: &Path, width: u32, height: u32, channels: u32, len: usize) -> Result<(), IoError> {
    let enc = |m: String| IoError::Encode { path: path.to_path_buf(), message: m };
    if width == 0 || height == 0 {
        return Err(enc(format!("zero size {width}x{height}")));
    }
    if !(1..=4).contains(&channels) {
        return Err(enc(format!("{channels} channels; accepted: 1, 2, 3 or 4")));
    }
    let expect = width as u64 * height as u64 * channels as u64;
    if len as u64 != expect {
        return Err(enc(format!("{len} values for {width}x{height}x{channels} (= {expect})")));
    }
    Ok(())
}

/// Write `bytes` (already encoded file contents, produced by `encode`) to a
/// temporary file beside `path`, then rename it to `path`. Creates the parent
/// directories. On any error the target is left as it was.
fn write_atomic(path: &Path, encode: impl FnOnce(&mut dyn Write) -> Result<(), IoError>) -> Result<(), IoError> {
    let ioe = |e: io::Error| IoError::Io { path: path.to_path_buf(), source: e };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(ioe)?;
    let mut tmp = tempfile::Builder::new().prefix(".parvo-").suffix(".tmp").tempfile_in(&dir).map_err(ioe)?;
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        encode(&mut w)?;
        w.flush().map_err(ioe)?;
    }
    tmp.as_file().sync_all().map_err(ioe)?;
    #[cfg(unix)]
    {
        // tempfile creates files readable by the owner only; an output image is for everyone.
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o644)).map_err(ioe)?;
    }
    tmp.persist(path).map_err(|e| ioe(e.error))?;
    Ok(())
}

/// Write `bytes` (a whole file: text, JSON, an encoded image) atomically, as
/// the PNG writers do: a temporary file beside `path`, then a rename over
/// it. Creates the parent directories; on any error the target is left as it
/// was.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic(path, |w| w.write_all(bytes).map_err(|e| IoError::Io { path: path.to_path_buf(), source: e }))
}

/// Write an 8-bit PNG atomically: `data` is row-major, row 0 at the top,
/// `channels` (1 grey, 2 grey + alpha, 3 RGB, 4 RGBA) interleaved.
pub fn write_png_atomic(path: &Path, width: u32, height: u32, channels: u32, data: &[u8]) -> Result<(), IoError> {
    check_write_shape(path, width, height, channels, data.len())?;
    let ct = colour_type(channels, false).expect("checked");
    write_atomic(path, |w| {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(w).write_image(data, width, height, ct).map_err(|e| IoError::image(path, e))
    })
}

/// Write a 16-bit PNG atomically (values in native order; PNG's big-endian
/// byte order is the encoder's business).
pub fn write_png16_atomic(path: &Path, width: u32, height: u32, channels: u32, data: &[u16]) -> Result<(), IoError> {
    check_write_shape(path, width, height, channels, data.len())?;
    let ct = colour_type(channels, true).expect("checked");
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_ne_bytes()).collect();
    write_atomic(path, |w| {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(w)
            .write_image(&bytes, width, height, ct)
            .map_err(|e| IoError::image(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file `name` in a new temporary folder (kept while the folder lives).
    fn temp_path(name: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        (dir, p)
    }

    /// Write `bytes` to `p` and load them, expecting an error.
    fn write_and_load_err(p: &Path, bytes: &[u8]) -> IoError {
        std::fs::write(p, bytes).unwrap();
        load_image(p, LoadOptions::default()).unwrap_err()
    }

    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }

    fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
        let mut v = (data.len() as u32).to_be_bytes().to_vec();
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        v.extend_from_slice(&body);
        v.extend_from_slice(&crc32(&body).to_be_bytes());
        v
    }

    /// A PNG whose IHDR declares `w` x `h` RGB8, with a tiny (bogus) IDAT: a
    /// decoder that believed the header would need w*h*3 bytes.
    fn png_declaring(w: u32, h: u32) -> Vec<u8> {
        let mut f = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
        let mut ihdr = w.to_be_bytes().to_vec();
        ihdr.extend_from_slice(&h.to_be_bytes());
        ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
        f.extend(chunk(b"IHDR", &ihdr));
        f.extend(chunk(b"IDAT", &[0x78, 0x9C, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]));
        f.extend(chunk(b"IEND", &[]));
        f
    }

    #[test]
    fn crc_matches_known_value() {
        // CRC-32 of "IEND" with no data is the well-known AE426082.
        assert_eq!(crc32(b"IEND"), 0xAE42_6082);
    }

    #[test]
    fn png_round_trip_is_exact_for_every_channel_count() {
        let dir = tempfile::tempdir().unwrap();
        for c in 1..=4u32 {
            let (w, h) = (7u32, 5u32);
            let data: Vec<u8> = (0..w * h * c).map(|i| (i * 37 % 256) as u8).collect();
            let p = dir.path().join(format!("sub/dir/rt{c}.png"));
            write_png_atomic(&p, w, h, c, &data).unwrap();
            let img = load_image(&p, LoadOptions::default()).unwrap();
            assert_eq!((img.width, img.height, img.channels), (w, h, c));
            assert_eq!(img.data, ImageData::U8(data));
            assert!(img.default_srgb);
        }
        // No temporary file is left behind.
        let left: Vec<_> =
            std::fs::read_dir(dir.path().join("sub/dir")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left.len(), 4, "{left:?}");
    }

    #[test]
    fn png16_loads_as_u16_and_linear() {
        let (_dir, p) = temp_path("deep.png");
        let data: Vec<u16> = vec![0, 1, 256, 65535, 12345, 54321];
        write_png16_atomic(&p, 3, 2, 1, &data).unwrap();
        let img = load_image(&p, LoadOptions::default()).unwrap();
        assert_eq!((img.width, img.height, img.channels), (3, 2, 1));
        assert_eq!(img.data, ImageData::U16(data));
        assert!(!img.default_srgb);
        let t = load_texture(&p, None, LoadOptions::default()).unwrap();
        assert!(!t.srgb());
        assert_eq!(t.sample_type(), parvo_core::SampleType::U16);
        let l0 = t.level_linear(0).unwrap();
        assert_eq!(l0[3], 1.0);
        assert!((l0[4] - 12345.0 / 65535.0).abs() < 1e-7);
    }

    #[test]
    fn load_texture_applies_srgb_rule_and_override() {
        let (_dir, p) = temp_path("c.png");
        // 4x4 RGB, every texel (188, 0, 255).
        let data: Vec<u8> = (0..16).flat_map(|_| [188u8, 0, 255]).collect();
        write_png_atomic(&p, 4, 4, 3, &data).unwrap();
        let t = load_texture(&p, None, LoadOptions::default()).unwrap();
        assert!(t.srgb());
        assert_eq!(t.level_count(), 3);
        let l0 = t.level_linear(0).unwrap();
        assert!((l0[0] - 0.502886).abs() < 1e-5, "{}", l0[0]);
        let t = load_texture(&p, Some(false), LoadOptions::default()).unwrap();
        assert!((t.level_linear(0).unwrap()[0] - 188.0 / 255.0).abs() < 1e-7);
    }

    #[test]
    fn truncated_png_is_a_decode_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("good.png");
        let data: Vec<u8> = (0..64 * 64 * 3).map(|i| (i * 7 % 251) as u8).collect();
        write_png_atomic(&good, 64, 64, 3, &data).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        for cut in [bytes.len() / 2, 40, 20, 9] {
            let p = dir.path().join(format!("cut{cut}.png"));
            let e = write_and_load_err(&p, &bytes[..cut]);
            assert!(matches!(e, IoError::Decode { .. }), "cut {cut}: {e:?}");
            assert!(e.to_string().contains(&format!("cut{cut}.png")), "{e}");
        }
    }

    #[test]
    fn random_bytes_are_a_decode_error() {
        let (_dir, p) = temp_path("noise.png");
        let mut x = 0x1234_5678u32;
        let bytes: Vec<u8> = (0..5000)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                x as u8
            })
            .collect();
        let e = write_and_load_err(&p, &bytes);
        assert!(matches!(e, IoError::Decode { .. }), "{e:?}");
        assert!(e.to_string().contains("noise.png"), "{e}");
        // Random bytes after a valid PNG signature: still an error, not a panic.
        let mut sig = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
        sig.extend_from_slice(&bytes);
        let e = write_and_load_err(&p, &sig);
        assert!(matches!(e, IoError::Decode { .. }), "{e:?}");
    }

    #[test]
    fn missing_file_and_directory_are_errors() {
        let (dir, p) = temp_path("nope.png");
        let e = load_image(&p, LoadOptions::default()).unwrap_err();
        assert!(matches!(e, IoError::NotFound { .. }), "{e:?}");
        assert!(e.to_string().contains("nope.png") && e.to_string().contains("not found"), "{e}");
        assert_eq!(e.path(), p.as_path());
        let e = load_image(dir.path(), LoadOptions::default()).unwrap_err();
        assert!(matches!(e, IoError::Io { .. }), "{e:?}");
    }

    #[test]
    fn huge_declared_size_is_refused_before_decoding() {
        let (_dir, p) = temp_path("huge.png");
        std::fs::write(&p, png_declaring(100_000, 100_000)).unwrap();
        let t0 = std::time::Instant::now();
        let e = load_image(&p, LoadOptions::default()).unwrap_err();
        assert!(t0.elapsed().as_secs_f64() < 1.0);
        assert!(matches!(e, IoError::TooLarge { .. }), "{e:?}");
        let msg = e.to_string();
        assert!(msg.contains("huge.png") && msg.contains("100000x100000"), "{msg}");
        // Below the side limit but above the texel limit (20000^2 > 2^28).
        let e = write_and_load_err(&p, &png_declaring(20_000, 20_000));
        assert!(matches!(e, IoError::TooLarge { .. }), "{e:?}");
        // One side above the texel limit on its own: refused by the decoder's limits.
        let e = write_and_load_err(&p, &png_declaring(1 << 29, 1));
        assert!(matches!(e, IoError::TooLarge { .. }), "{e:?}");
    }

    #[test]
    fn texel_limit_is_configurable() {
        let (_dir, p) = temp_path("small.png");
        write_png_atomic(&p, 40, 30, 1, &[9; 1200]).unwrap();
        let opts = LoadOptions { max_texels: 1199, ..Default::default() };
        assert!(matches!(load_image(&p, opts), Err(IoError::TooLarge { .. })));
        assert!(matches!(load_texture(&p, None, opts), Err(IoError::TooLarge { .. })));
        let opts = LoadOptions { max_texels: 1200, ..Default::default() };
        assert_eq!(load_image(&p, opts).unwrap().data, ImageData::U8(vec![9; 1200]));
        // The allocation limit counts the decoded buffer (1200 bytes here).
        let opts = LoadOptions { max_alloc: Some(1000), ..Default::default() };
        let e = load_image(&p, opts).unwrap_err();
        assert!(matches!(e, IoError::TooLarge { .. }) && e.to_string().contains("1200 bytes"), "{e}");
    }

    #[test]
    fn bad_write_shapes_are_errors_and_leave_no_file() {
        let (dir, p) = temp_path("bad.png");
        let e = write_png_atomic(&p, 2, 2, 3, &[0; 11]).unwrap_err();
        assert!(matches!(e, IoError::Encode { .. }) && e.to_string().contains("bad.png"), "{e}");
        assert!(write_png_atomic(&p, 2, 2, 5, &[0; 20]).is_err());
        assert!(write_png_atomic(&p, 0, 2, 1, &[]).is_err());
        assert!(!p.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn bytes_are_written_whole_and_replace_the_target() {
        let (dir, p) = temp_path("a/b/report.json");
        write_bytes_atomic(&p, b"{\"first\": 1}").unwrap();
        write_bytes_atomic(&p, b"{}").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"{}");
        // Only the target is left in its folder (no temporary file).
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 1);
        // A folder in the way of the target: an I/O error naming it, the folder untouched.
        let e = write_bytes_atomic(&dir.path().join("a"), b"x").unwrap_err();
        assert!(matches!(e, IoError::Io { .. }) && e.path() == dir.path().join("a"), "{e:?}");
        assert!(dir.path().join("a/b/report.json").is_file());
    }

    #[test]
    fn rewrite_replaces_whole_file() {
        let (_dir, p) = temp_path("x.png");
        write_png_atomic(&p, 2, 1, 1, &[1, 2]).unwrap();
        write_png_atomic(&p, 1, 3, 1, &[4, 5, 6]).unwrap();
        let img = load_image(&p, LoadOptions::default()).unwrap();
        assert_eq!((img.width, img.height), (1, 3));
        assert_eq!(img.data, ImageData::U8(vec![4, 5, 6]));
    }

    #[test]
    fn other_formats_decode() {
        let (dir, p) = temp_path("img.bmp");
        let rgb = image::RgbImage::from_fn(3, 2, |x, y| image::Rgb([x as u8 * 10, y as u8 * 20, 7]));
        rgb.save(&p).unwrap();
        let img = load_image(&p, LoadOptions::default()).unwrap();
        assert_eq!((img.width, img.height, img.channels), (3, 2, 3));
        assert_eq!(img.data, ImageData::U8(rgb.into_raw()));
        // A JPEG with a misleading extension is found by content.
        let p = dir.path().join("photo.dat");
        let grey = image::GrayImage::from_fn(16, 8, |x, _| image::Luma([x as u8 * 16]));
        grey.save_with_format(&p, image::ImageFormat::Jpeg).unwrap();
        let img = load_image(&p, LoadOptions::default()).unwrap();
        assert_eq!((img.width, img.height, img.channels), (16, 8, 1));
        assert!(img.default_srgb);
    }
}
