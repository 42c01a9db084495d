//! Image decoding (PNG, JPEG, TIFF, BMP, TGA, WebP, HDR, EXR ... whatever the
//! `image` crate is built with) under the limits, then the texture and its
//! pyramid built from what was decoded.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let opts = parvo_fuzz::image_options();
    let img = match parvo_io::load_image_bytes(data, Path::new("case"), opts) {
        Ok(i) => i,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    // Sound: the decoder said as many texels as it gave, within the limit.
    let n = img.width as u64 * img.height as u64;
    assert!(n <= opts.max_texels, "{} x {} decoded past the limit", img.width, img.height);
    assert_eq!(img.data.len() as u64, n * img.channels as u64);
    let t = parvo_io::texture_from_image(&img, None, opts, Path::new("case")).expect("a decoded image makes a texture");
    assert_eq!((t.width(), t.height()), (img.width, img.height));
});
