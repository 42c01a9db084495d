//! parvo-raster: parvo's software renderer.
//!
//! * [`camera`]: look-at cameras, perspective or orthographic;
//! * [`scene`]: meshes, materials, textures with sampler state (what scene
//!   loaders fill in);
//! * [`raster`]: the rasterizer (near-plane clipping, top-left fill rule,
//!   depth buffer, culling, perspective-correct attributes, GPU-style 2x2-quad
//!   derivatives or exact analytic ones) producing a [`GBuffer`];
//! * [`shade`]: rendering with any filter, the visualisation modes (`texture`,
//!   `uv`, `lod`, `levels`, `aniso`, `cost`) and the supersampled reference;
//! * [`surface`]: parametric surfaces r(u, v) with analytic tangents,
//!   tessellation and the lecture's patch-area table;
//! * [`scenes`]: the built-in scenes `plane`, `cylinder`, `tunnel`, `sphere`, `torus`;
//! * [`metrics`]: PSNR, SSIM and error maps against a reference;
//! * the analytic grazing plane ([`PlaneScene`], [`plane_gbuffer`]) and the
//!   procedural test texture.
//!
//! Conventions (docs/conventions.md): pixel (i, j) has its centre at
//! (i + 0.5, j + 0.5); row 0 is the top of the image; uv is normalised (the
//! texture spans [0, 1]); derivatives are in normalised uv units per pixel.
//! The renderer knows nothing of how a filter works: it hands uv and
//! derivatives to [`parvo_core::Texture::sample`].

// NaN-aware comparisons (`!(x > 0.0)`) are deliberate; `is_multiple_of` needs Rust 1.87 (MSRV 1.85).
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::manual_is_multiple_of)]

mod analytic;
pub mod camera;
pub mod font;
mod gbuffer;
pub mod metrics;
pub mod raster;
pub mod scene;
pub mod scenes;
pub mod shade;
pub mod surface;
mod texture;

pub use analytic::*;
pub use camera::{Camera, ClipVertex, Projection, View};
pub use gbuffer::{GBuffer, NO_ID};
pub use raster::{rasterize, Cull, Derivatives, Prepared, RasterOptions};
pub use scene::{Material, Mesh, Scene, SceneTexture};
pub use shade::{render_scene, Mode, RenderOptions, Rendered};
pub use texture::procedural_texture;
