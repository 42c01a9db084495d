//! An X3D (XML encoding) file with an image beside it (NUL-separated parts:
//! scene.x3d, t.png), loaded, converted and drawn.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = parvo_fuzz::parts(data, 2);
    let path = parvo_fuzz::write_case(&[("scene.x3d", p[0]), ("t.png", p[1])]);
    parvo_fuzz::load_check_render(&path);
});
