//! An OBJ file with a material library and a texture beside it (the input's
//! NUL-separated parts: scene.obj, m.mtl, t.png), loaded, converted and drawn.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = parvo_fuzz::parts(data, 3);
    let path = parvo_fuzz::write_case(&[("scene.obj", p[0]), ("m.mtl", p[1]), ("t.png", p[2])]);
    parvo_fuzz::load_check_render(&path);
});
