//! How each format's sampler state maps onto parvo's filters and wrap modes
//! (names as in docs/vocabulary.md).
//!
//! parvo's named filters choose the reconstruction for minification *and*
//! magnification together (`nearest-mip-*` magnify with nearest, the others
//! with bilinear). [`SamplerState::filter`] is therefore the file's
//! **minification** filter mapped below; the file's magnification filter is
//! kept beside it in [`SamplerState::mag_filter`] (`nearest` or `bilinear`)
//! for a renderer that can honour both.
//!
//! ## glTF 2.0 samplers
//!
//! | glTF `minFilter` | parvo `filter` | mip-maps |
//! |---|---|---|
//! | 9728 NEAREST | `nearest` | no |
//! | 9729 LINEAR | `bilinear` | no |
//! | 9984 NEAREST_MIPMAP_NEAREST | `nearest-mip-nearest` | yes |
//! | 9985 LINEAR_MIPMAP_NEAREST | `bilinear-mip-nearest` | yes |
//! | 9986 NEAREST_MIPMAP_LINEAR | `nearest-mip-linear` | yes |
//! | 9987 LINEAR_MIPMAP_LINEAR | `trilinear` | yes |
//! | (absent: "implementation's choice") | `trilinear` | yes |
//!
//! | glTF `magFilter` | parvo `mag_filter` |
//! |---|---|
//! | 9728 NEAREST | `nearest` |
//! | 9729 LINEAR | `bilinear` |
//! | (absent) | `bilinear` |
//!
//! | glTF `wrapS` / `wrapT` | parvo `wrap_u` / `wrap_v` |
//! |---|---|
//! | 10497 REPEAT (default) | `repeat` |
//! | 33648 MIRRORED_REPEAT | `mirrored-repeat` |
//! | 33071 CLAMP_TO_EDGE | `clamp-to-edge` |
//!
//! glTF has no anisotropy setting: `max_aniso` is parvo's default (16).
//! A sampler-less texture gets the defaults (absent filters, REPEAT).
//!
//! ## X3D `TextureProperties` (ISO/IEC 19775-1, 18.4.9)
//!
//! The minification filter depends on `generateMipMaps` (default FALSE), which
//! the spec requires for the MIPMAP modes: without it a mip-mapped mode falls
//! back to the same reconstruction on level 0 only.
//!
//! | `minificationFilter` | `generateMipMaps` TRUE | FALSE |
//! |---|---|---|
//! | AVG_PIXEL_AVG_MIPMAP | `trilinear` | `bilinear` |
//! | AVG_PIXEL_NEAREST_MIPMAP | `bilinear-mip-nearest` | `bilinear` |
//! | NEAREST_PIXEL_AVG_MIPMAP | `nearest-mip-linear` | `nearest` |
//! | NEAREST_PIXEL_NEAREST_MIPMAP | `nearest-mip-nearest` | `nearest` |
//! | AVG_PIXEL | `bilinear` | `bilinear` |
//! | NEAREST_PIXEL | `nearest` | `nearest` |
//! | NICEST | `trilinear` | `bilinear` |
//! | DEFAULT | `trilinear` | `bilinear` |
//! | FASTEST (the default value) | `nearest` | `nearest` |
//!
//! `anisotropicDegree` (default 1) becomes `max_aniso` (rounded, clamped to
//! 1..=64); when it is above 1 and the filter above is `trilinear`, the filter
//! is `aniso` (as EXT_texture_filter_anisotropic layers anisotropy over
//! LINEAR_MIPMAP_LINEAR).
//!
//! | `magnificationFilter` | parvo `mag_filter` |
//! |---|---|
//! | AVG_PIXEL | `bilinear` |
//! | NEAREST_PIXEL | `nearest` |
//! | NICEST | `bilinear` |
//! | DEFAULT | `bilinear` |
//! | FASTEST (the default value) | `nearest` |
//!
//! | `boundaryModeS` / `boundaryModeT` | parvo `wrap_u` / `wrap_v` |
//! |---|---|
//! | REPEAT (default) | `repeat` |
//! | MIRRORED_REPEAT | `mirrored-repeat` |
//! | CLAMP | `clamp-to-edge` (GL's old CLAMP blends in the border; parvo has no such mode) |
//! | CLAMP_TO_EDGE | `clamp-to-edge` |
//! | CLAMP_TO_BOUNDARY | `clamp-to-border`, with `borderColor` (default 0 0 0 0) as the border |
//!
//! `boundaryModeR`, `borderWidth`, `textureCompression` and `texturePriority`
//! do not apply to 2-D textures and are read but ignored. Enum values are
//! matched without regard to case and to stray quotes; any other value is a
//! [`crate::SceneErrorKind::Invalid`] error naming the file, line and the
//! accepted values.
//!
//! A texture **without** `TextureProperties` (X3D and OBJ) gets parvo's
//! default: `trilinear` with mip-maps, `max_aniso` 16; X3D's `repeatS` /
//! `repeatT` (default TRUE) give `repeat`, FALSE gives `clamp-to-edge`. OBJ's
//! `map_Kd -clamp on` gives `clamp-to-edge`. When a `TextureProperties` node is
//! present, its boundary modes replace `repeatS` / `repeatT` (as the spec says).
//!
//! [`SamplerState::filter`]: crate::SamplerState::filter
//! [`SamplerState::mag_filter`]: crate::SamplerState::mag_filter

use super::SamplerState;
use parvo_core::{Filter, Wrap, MAX_ANISO};

/// glTF `minFilter` (a GL enum value, or None when absent) to a parvo filter
/// and whether it reads mip-maps. Unknown codes: None.
pub fn gltf_min_filter(code: Option<u32>) -> Option<(Filter, bool)> {
    Some(match code {
        None => (Filter::Trilinear, true),
        Some(9728) => (Filter::Nearest, false),
        Some(9729) => (Filter::Bilinear, false),
        Some(9984) => (Filter::NearestMipNearest, true),
        Some(9985) => (Filter::BilinearMipNearest, true),
        Some(9986) => (Filter::NearestMipLinear, true),
        Some(9987) => (Filter::Trilinear, true),
        Some(_) => return None,
    })
}

/// glTF `magFilter` to `nearest` / `bilinear`. Unknown codes: None.
pub fn gltf_mag_filter(code: Option<u32>) -> Option<Filter> {
    match code {
        None | Some(9729) => Some(Filter::Bilinear),
        Some(9728) => Some(Filter::Nearest),
        Some(_) => None,
    }
}

/// glTF `wrapS` / `wrapT` to a parvo wrap mode. Unknown codes: None.
pub fn gltf_wrap(code: u32) -> Option<Wrap> {
    match code {
        10497 => Some(Wrap::Repeat),
        33648 => Some(Wrap::MirroredRepeat),
        33071 => Some(Wrap::ClampToEdge),
        _ => None,
    }
}

/// The sampler state of a glTF sampler given as GL codes.
pub fn gltf_sampler(min: Option<u32>, mag: Option<u32>, wrap_s: u32, wrap_t: u32) -> Result<SamplerState, String> {
    let (filter, mipmaps) = gltf_min_filter(min).ok_or_else(|| format!("unknown minFilter {}", min.unwrap_or(0)))?;
    let mag_filter = gltf_mag_filter(mag).ok_or_else(|| format!("unknown magFilter {}", mag.unwrap_or(0)))?;
    let wrap_u = gltf_wrap(wrap_s).ok_or_else(|| format!("unknown wrapS {wrap_s}"))?;
    let wrap_v = gltf_wrap(wrap_t).ok_or_else(|| format!("unknown wrapT {wrap_t}"))?;
    Ok(SamplerState { filter, mag_filter, wrap_u, wrap_v, mipmaps, ..SamplerState::default() })
}

/// Accepted X3D `minificationFilter` values.
pub const X3D_MIN_FILTERS: [&str; 9] = [
    "AVG_PIXEL",
    "AVG_PIXEL_AVG_MIPMAP",
    "AVG_PIXEL_NEAREST_MIPMAP",
    "DEFAULT",
    "FASTEST",
    "NEAREST_PIXEL",
    "NEAREST_PIXEL_AVG_MIPMAP",
    "NEAREST_PIXEL_NEAREST_MIPMAP",
    "NICEST",
];
/// Accepted X3D `magnificationFilter` values.
pub const X3D_MAG_FILTERS: [&str; 5] = ["AVG_PIXEL", "DEFAULT", "FASTEST", "NEAREST_PIXEL", "NICEST"];
/// Accepted X3D `boundaryModeS/T/R` values.
pub const X3D_BOUNDARY_MODES: [&str; 5] = ["CLAMP", "CLAMP_TO_EDGE", "CLAMP_TO_BOUNDARY", "MIRRORED_REPEAT", "REPEAT"];
/// Accepted X3D `textureCompression` values (read, ignored).
pub const X3D_COMPRESSIONS: [&str; 6] = ["DEFAULT", "FASTEST", "HIGH", "LOW", "MEDIUM", "NICEST"];

/// `"nicest"`, `'"NICEST"'`, ` NICEST ` -> `NICEST`.
pub(crate) fn enum_key(s: &str) -> String {
    s.trim().trim_matches(|c| c == '"' || c == '\'').trim().to_ascii_uppercase()
}

/// X3D `minificationFilter` (with `generateMipMaps`) to a parvo filter and
/// whether it reads mip-maps; None for an unknown value.
pub fn x3d_min_filter(value: &str, generate_mipmaps: bool) -> Option<(Filter, bool)> {
    use Filter::*;
    let (with, without) = match enum_key(value).as_str() {
        "AVG_PIXEL_AVG_MIPMAP" => (Trilinear, Bilinear),
        "AVG_PIXEL_NEAREST_MIPMAP" => (BilinearMipNearest, Bilinear),
        "NEAREST_PIXEL_AVG_MIPMAP" => (NearestMipLinear, Nearest),
        "NEAREST_PIXEL_NEAREST_MIPMAP" => (NearestMipNearest, Nearest),
        "AVG_PIXEL" => (Bilinear, Bilinear),
        "NEAREST_PIXEL" => (Nearest, Nearest),
        "NICEST" | "DEFAULT" => (Trilinear, Bilinear),
        "FASTEST" => (Nearest, Nearest),
        _ => return None,
    };
    let f = if generate_mipmaps { with } else { without };
    Some((f, f.mip_mode() != parvo_core::MipMode::None))
}

/// X3D `magnificationFilter` to `nearest` / `bilinear`; None for an unknown value.
pub fn x3d_mag_filter(value: &str) -> Option<Filter> {
    match enum_key(value).as_str() {
        "AVG_PIXEL" | "NICEST" | "DEFAULT" => Some(Filter::Bilinear),
        "NEAREST_PIXEL" | "FASTEST" => Some(Filter::Nearest),
        _ => None,
    }
}

/// X3D `boundaryModeS/T` to a parvo wrap mode; None for an unknown value.
pub fn x3d_boundary_mode(value: &str) -> Option<Wrap> {
    match enum_key(value).as_str() {
        "REPEAT" => Some(Wrap::Repeat),
        "MIRRORED_REPEAT" => Some(Wrap::MirroredRepeat),
        "CLAMP" | "CLAMP_TO_EDGE" => Some(Wrap::ClampToEdge),
        "CLAMP_TO_BOUNDARY" => Some(Wrap::ClampToBorder),
        _ => None,
    }
}

/// X3D `anisotropicDegree` to `max_aniso` (rounded, clamped to 1..=MAX_ANISO).
pub fn x3d_max_aniso(degree: f32) -> u32 {
    if !degree.is_finite() || degree <= 1.0 {
        1
    } else {
        (degree.round() as u32).clamp(1, MAX_ANISO)
    }
}

/// The whole X3D TextureProperties rule: `filter` after the anisotropy rule.
pub fn x3d_filter_with_aniso(filter: Filter, max_aniso: u32) -> Filter {
    if filter == Filter::Trilinear && max_aniso > 1 {
        Filter::Aniso
    } else {
        filter
    }
}
