//! The core's limits (docs/limits.md) are enforced before the memory they
//! guard is spent, measured by a counting global allocator; the storage pool
//! keeps no more than its limit.

use parvo_core::{Limits, Texture, TextureOptions};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{peak, SERIAL};

#[test]
fn max_texels_is_checked_before_the_pyramid_is_allocated() {
    let data = vec![0u8; 2048 * 2048 * 4];
    let opts = TextureOptions { limits: Limits { max_texels: 1 << 20 }, ..Default::default() };
    let (r, bytes) = peak(|| Texture::from_u8(&data, 2048, 2048, 4, opts));
    let e = r.expect_err("4 Mi texels above a 1 Mi limit");
    assert_eq!(e.kind(), parvo_core::ErrorKind::TooLarge, "{e}");
    assert!(e.to_string().contains("max_texels"), "{e}");
    assert!(bytes < 64 << 10, "{bytes} B allocated before refusing");
    // The same call under the default limit builds (and allocates) the pyramid.
    let (r, bytes) = peak(|| Texture::from_u8(&data, 2048, 2048, 4, TextureOptions::default()));
    assert!(r.is_ok() && bytes > 16 << 20, "{bytes}");
}

#[test]
fn the_storage_pool_keeps_at_most_its_limit() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    parvo_core::release_storage();
    let data = vec![7u8; 1500 * 1000 * 4];
    let build = || Texture::from_u8(&data, 1500, 1000, 4, TextureOptions::default()).unwrap();
    drop(build());
    let kept = parvo_core::parked_storage_bytes();
    assert!(kept >= 1500 * 1000 * 4, "a dropped 6 MB pyramid is kept for reuse ({kept} B)");
    // A limit below it frees it now, and keeps nothing new over it.
    let old = parvo_core::set_storage_pool_limit(1 << 20);
    assert_eq!(old, 1 << 30, "the default limit is 1 GiB");
    assert_eq!(parvo_core::parked_storage_bytes(), 0);
    drop(build());
    assert_eq!(parvo_core::parked_storage_bytes(), 0);
    parvo_core::set_storage_pool_limit(old);
    drop(build());
    assert!(parvo_core::parked_storage_bytes() >= 1500 * 1000 * 4);
    assert!(parvo_core::release_storage() > 0 && parvo_core::parked_storage_bytes() == 0);
}
