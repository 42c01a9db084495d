//! parvo-core: the texture-filtering engine. Pure computation: textures
//! (8/16-bit and float, sRGB), Vulkan wrap modes, mip pyramids, level of detail
//! from derivatives, the GL filter set, the cubics, the footprint filters
//! (aniso, aniso-ellipse, ewa, sat, supersample), and exact cost counters.
//!
//! Conventions (shared/docs/mission.md): (u, v) normalised to [0, 1], texel
//! (i, j) centred at ((i + 0.5)/W, (j + 0.5)/H), row 0 at the top; derivatives
//! in normalised units per pixel; filtering on linear values.

pub mod error;
pub mod filter;
pub mod footprint;
pub mod lod;
pub mod map_jacobian;
pub mod mip;
pub mod sample;
pub mod sat;
mod simd;
pub mod srgb;
pub mod storage_pool;
pub mod texture;
pub mod warp;
pub mod wrap;

pub use error::{Error, Result};
pub use filter::{Filter, Footprint, MipMode, Reconstruction};
pub use lod::{choose_levels, fast_log2, lambda_base, LevelChoice, LodParams};
pub use mip::PyramidFilter;
pub use sample::{
    Backend, Cost, CostProfile, Lod, Sampler, Stats, MAX_ANISO, MAX_EWA_TEXELS_PER_LEVEL, MAX_PROBES, MAX_SPP,
    PROBE_DENSITY_RANGE,
};
pub use texture::{Level, Limits, SampleType, Texels, Texture, TextureOptions};
pub use wrap::Wrap;
