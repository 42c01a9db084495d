//! `PARVO_BACKEND` is read by the programs (the CLI, the binding) once, through
//! `Backend::from_env`, and passed down; the core itself never reads the
//! environment. Its own test binary, so that changing the environment races
//! with no other test.

use parvo_core::{Backend, Sampler, Texture, TextureOptions};

#[test]
fn parvo_backend_names_the_backend_the_caller_passes() {
    let t = Texture::from_u8(&[0; 12], 2, 2, 3, TextureOptions::default()).unwrap();
    let s = Sampler::default();
    let from_env = || Backend::from_env().unwrap_or_default();
    // SAFETY (edition 2024 wording): this binary has a single test and no other threads.
    std::env::set_var("PARVO_BACKEND", "scalar");
    assert_eq!(t.resolve_backend(&s, from_env()), Backend::Scalar);
    // An explicit request is not overridden.
    let simd = t.resolve_backend(&s, Backend::Avx512);
    std::env::set_var("PARVO_BACKEND", "AVX2");
    let a = t.resolve_backend(&s, from_env());
    assert!(a == Backend::Avx2 || a == Backend::Scalar);
    std::env::set_var("PARVO_BACKEND", "no-such-backend");
    assert_eq!(Backend::from_env(), None);
    assert_eq!(t.resolve_backend(&s, from_env()), simd);
    std::env::remove_var("PARVO_BACKEND");
    assert_eq!(t.resolve_backend(&s, from_env()), simd);
    // The core does not read the variable: Auto is the best kernel whatever it says.
    std::env::set_var("PARVO_BACKEND", "scalar");
    assert_eq!(t.resolve_backend(&s, Backend::Auto), simd);
    let mut out = vec![0.0; 3];
    let st = t.sample_with(&s, &[[0.5, 0.5]], parvo_core::Lod::Base, &mut out, from_env()).unwrap();
    assert_eq!(st.texel_reads, 4);
    std::env::remove_var("PARVO_BACKEND");
}
