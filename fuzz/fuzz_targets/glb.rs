//! A binary glTF (GLB: header, JSON chunk, BIN chunk with embedded images),
//! loaded, converted and drawn.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = parvo_fuzz::write_case(&[("scene.glb", data)]);
    parvo_fuzz::load_check_render(&path);
});
