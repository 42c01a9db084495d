//! A glTF JSON file with a buffer and an image beside it (the input's
//! NUL-separated parts: scene.gltf, b.bin, t.png), loaded, converted and drawn.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = parvo_fuzz::parts(data, 3);
    let path = parvo_fuzz::write_case(&[("scene.gltf", p[0]), ("b.bin", p[1]), ("t.png", p[2])]);
    parvo_fuzz::load_check_render(&path);
});
