//! `parvo`: inspect textures, write their mip pyramids (and Williams' packed
//! layout), render the built-in scenes with any filter and visualisation
//! mode, compare filters against a supersampled reference, and print the
//! lecture's patch-area table of a parametric surface.
//!
//! Exit status: 0 on success, 1 when a file cannot be read or written, 2 for
//! bad usage (unknown filter or wrap names, a malformed size, a texture that
//! does not fit the request).

mod common;
mod compare;
mod render;
mod surface;
mod williams;

use parvo_raster::font;

use clap::{Args, Parser, Subcommand};
use parvo_core::{Filter, SampleType, Texture, Wrap};
use parvo_io::{IoError, LoadOptions};
use parvo_raster::{linear_to_srgb8_image, procedural_texture, quantise8};
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(
    name = "parvo",
    version,
    about = "Texture filtering: mip maps, level of detail, filters, and the pictures that show them"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Print an image's size, channels, sample type, sRGB flag and mip levels.
    Info {
        /// The image file (PNG, JPEG, BMP, TGA, GIF, TIFF, HDR, PNM, WebP, QOI).
        image: PathBuf,
        #[command(flatten)]
        srgb: SrgbFlags,
    },
    /// Write every mip level as PNG (level_00.png, level_01.png ...), and
    /// optionally Williams' 1983 packed layout.
    Mips {
        image: PathBuf,
        /// Output directory (created if needed).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Also write Williams' packed layout (square power-of-two textures).
        #[arg(long, value_name = "FILE")]
        williams: Option<PathBuf>,
        #[command(flatten)]
        srgb: SrgbFlags,
    },
    /// Render a scene with one or more filters and visualisation modes.
    Render(render::RenderArgs),
    /// Render a scene with several filters and a supersampled reference; write
    /// the images, error maps, metrics.json and an index.html page.
    Compare(compare::CompareArgs),
    /// Print the lecture's table of patch parallelograms against the exact
    /// patch areas for a parametric surface.
    Surface(surface::SurfaceArgs),
    /// Write the procedural test texture (the plane's default texture) as PNG.
    Texture {
        /// Side in texels.
        #[arg(long, value_name = "N", default_value_t = 2048, value_parser = clap::value_parser!(u32).range(1..=16384))]
        size: u32,
        #[arg(long, value_name = "FILE.png", default_value = "out/texture.png")]
        out: PathBuf,
    },
}

#[derive(Args, Debug, Clone, Copy)]
pub(crate) struct SrgbFlags {
    /// Treat the colour channels as sRGB-encoded (default: 8-bit files are, 16-bit and float are not).
    #[arg(long, overrides_with = "no_srgb")]
    pub(crate) srgb: bool,
    /// Treat the values as linear.
    #[arg(long = "no-srgb", overrides_with = "srgb")]
    pub(crate) no_srgb: bool,
}

impl SrgbFlags {
    pub(crate) fn choice(self) -> Option<bool> {
        match (self.srgb, self.no_srgb) {
            (true, _) => Some(true),
            (_, true) => Some(false),
            _ => None,
        }
    }
}

pub(crate) fn parse_filter(s: &str) -> Result<Filter, String> {
    s.trim().parse::<Filter>().map_err(|e| e.to_string())
}

pub(crate) fn parse_wrap(s: &str) -> Result<Wrap, String> {
    s.trim().parse::<Wrap>().map_err(|e| e.to_string())
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WIDTHxHEIGHT such as 640x480, got {s:?}");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(format!("size must be at least 1x1, got {s:?}"));
    }
    if w as u64 * h as u64 > 1 << 26 {
        return Err(format!("{w}x{h} is above the limit of 2^26 pixels"));
    }
    Ok((w, h))
}

/// A failure, with the exit status it maps to.
pub(crate) enum Fail {
    /// A file could not be read or written (exit 1).
    Io(IoError),
    /// Bad usage or input that does not fit the request (exit 2).
    Usage(String),
}

impl From<IoError> for Fail {
    /// Every file problem, including a texture the core refuses (the file's fault), exits 1.
    fn from(e: IoError) -> Self {
        Fail::Io(e)
    }
}

impl From<parvo_core::Error> for Fail {
    fn from(e: parvo_core::Error) -> Self {
        Fail::Usage(e.to_string())
    }
}

/// The sampling backend of this process: `PARVO_BACKEND` (`auto`, `scalar`,
/// `avx2`, `avx512`) read once; unset or unknown names mean `auto`.
pub(crate) fn backend() -> parvo_core::Backend {
    static B: std::sync::OnceLock<parvo_core::Backend> = std::sync::OnceLock::new();
    *B.get_or_init(|| parvo_core::Backend::from_env().unwrap_or_default())
}

/// Run the command line `args` (the first item is the program name) and
/// return the exit status: 0 success, 1 a file problem, 2 bad usage. Used by
/// the `parvo` binary and by the Python package's `parvo` entry point.
pub fn run<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let args: Vec<T> = args.into_iter().collect();
    // `parvo lecture` (matplotlib) and `parvo lab` (a web server) are written in
    // Python: the package's `parvo` command runs them before reaching here; the
    // bare Rust binary says where they are.
    if args.get(1).is_some_and(|a| a.clone().into() == "lecture") {
        eprintln!("parvo: error: `parvo lecture` is part of the Python package: pip install parvo[lecture], then run `parvo lecture --out DIR` (or python -m parvo lecture --out DIR)");
        return 2;
    }
    if args.get(1).is_some_and(|a| a.clone().into() == "lab") {
        eprintln!("parvo: error: `parvo lab` is part of the Python package: pip install parvo[lab], then run `parvo lab [SCENE]` (or python -m parvo lab)");
        return 2;
    }
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            // --help and --version are "errors" that print to stdout and exit 0.
            let _ = e.print();
            return e.exit_code();
        }
    };
    let r = match cli.cmd {
        Cmd::Info { image, srgb } => info(&image, srgb.choice()),
        Cmd::Mips { image, out, williams, srgb } => mips(&image, &out, williams.as_deref(), srgb.choice()),
        Cmd::Render(a) => render::run(&a),
        Cmd::Compare(a) => compare::run(&a),
        Cmd::Surface(a) => surface::run(&a),
        Cmd::Texture { size, out } => parvo_io::write_png_atomic(&out, size, size, 3, &procedural_texture(size))
            .map(|()| println!("texture: {size}x{size} RGB8 sRGB -> {}", out.display()))
            .map_err(Fail::Io),
    };
    match r {
        Ok(()) => 0,
        Err(Fail::Io(e)) => {
            eprintln!("parvo: error: {e}");
            1
        }
        Err(Fail::Usage(m)) => {
            eprintln!("parvo: error: {m}");
            2
        }
    }
}

fn channel_names(c: u32) -> &'static str {
    match c {
        1 => "grey",
        2 => "grey+alpha",
        3 => "RGB",
        _ => "RGBA",
    }
}

fn info(path: &Path, srgb: Option<bool>) -> Result<(), Fail> {
    let opts = LoadOptions::default();
    let img = parvo_io::load_image(path, opts)?;
    let tex = parvo_io::texture_from_image(&img, srgb, opts, path)?;
    println!("file:     {}", path.display());
    println!("size:     {}x{}", img.width, img.height);
    println!("channels: {} ({})", img.channels, channel_names(img.channels));
    println!("dtype:    {}", img.data.dtype());
    let why = match srgb {
        Some(_) => "as requested".to_string(),
        None => format!("default for {} files", if img.default_srgb { "8-bit" } else { "16-bit and float" }),
    };
    println!("srgb:     {} ({why})", tex.srgb());
    println!("levels:   {}", tex.level_count());
    for (k, lv) in tex.levels().iter().enumerate() {
        println!("  level {k:2}: {}x{}", lv.width, lv.height);
    }
    println!("storage:  {} bytes (whole pyramid)", tex.storage_bytes());
    Ok(())
}

/// Level `k` as 8-bit values for display/output: sRGB textures are encoded back
/// to sRGB, linear ones quantised as they are.
fn level_8bit(tex: &Texture, k: usize) -> Result<Vec<u8>, Fail> {
    let lin = tex.level_linear(k)?;
    Ok(if tex.srgb() {
        linear_to_srgb8_image(&lin, tex.channels())
    } else {
        lin.iter().map(|&x| quantise8(x)).collect()
    })
}

fn mips(path: &Path, out: &Path, williams_out: Option<&Path>, srgb: Option<bool>) -> Result<(), Fail> {
    let tex = parvo_io::load_texture(path, srgb, LoadOptions::default())?;
    let c = tex.channels();
    // Linear 16-bit and float textures keep 16 bits in their level files.
    let deep = !tex.srgb() && tex.sample_type() != SampleType::U8;
    if williams_out.is_some() {
        // Check before writing anything.
        if tex.width() != tex.height() || !tex.width().is_power_of_two() {
            return Err(Fail::Usage(format!(
                "{}: --williams needs a square power-of-two texture, this one is {}x{} (parvo does not resize)",
                path.display(),
                tex.width(),
                tex.height()
            )));
        }
    }
    let mut eight = Vec::with_capacity(tex.level_count());
    for (k, lv) in tex.levels().iter().enumerate() {
        let file = out.join(format!("level_{k:02}.png"));
        let data8 = level_8bit(&tex, k)?;
        if deep {
            let lin = tex.level_linear(k)?;
            let d16: Vec<u16> = lin.iter().map(|&x| (x * 65535.0 + 0.5).clamp(0.0, 65535.0) as u16).collect();
            parvo_io::write_png16_atomic(&file, lv.width, lv.height, c, &d16)?;
        } else {
            parvo_io::write_png_atomic(&file, lv.width, lv.height, c, &data8)?;
        }
        println!("level {k:2}: {:>5}x{:<5} -> {}", lv.width, lv.height, file.display());
        eight.push(data8);
    }
    if let Some(w) = williams_out {
        let (side, img) = williams::pack(tex.width(), c, &eight).map_err(Fail::Usage)?;
        parvo_io::write_png_atomic(w, side, side, 3, &img)?;
        println!("williams: {side}x{side} -> {}", w.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("640x480"), Ok((640, 480)));
        assert_eq!(parse_size("1X2"), Ok((1, 2)));
        assert!(parse_size("640").is_err());
        assert!(parse_size("0x5").is_err());
        assert!(parse_size("axb").is_err());
        assert!(parse_size("100000x100000").is_err());
    }

    #[test]
    fn per_panel_names() {
        use common::panel_path;
        assert_eq!(panel_path(Path::new("out/plane.png"), "nearest"), PathBuf::from("out/plane_nearest.png"));
        assert_eq!(panel_path(Path::new("x"), "bilinear"), PathBuf::from("x_bilinear.png"));
    }

    #[test]
    fn filter_errors_list_accepted_names() {
        let e = parse_filter("linear").unwrap_err();
        assert!(e.contains("trilinear") && e.contains("nearest-mip-linear"), "{e}");
        let e = parse_wrap("clamp").unwrap_err();
        assert!(e.contains("clamp-to-edge"), "{e}");
    }

    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
