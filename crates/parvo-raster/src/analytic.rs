//! The analytic built-in scene: an infinite ground plane seen at a grazing
//! angle, with exact per-pixel texture coordinates and their exact
//! screen-space derivatives from the ray-plane intersection (no triangles).
//! The rasterized `plane` scene ([`crate::scenes`]) uses the same camera and
//! texture mapping and is tested against it.

use crate::gbuffer::GBuffer;
use parvo_core::{srgb, Lod, Sampler, Stats, Texture};

/// An infinite plane y = 0 under a pinhole camera.
///
/// World axes: y up; with `yaw_deg` = 0 the camera looks along -z, screen
/// right is +x. The texture lies on the plane with u = x and v = z (times
/// `uv_per_unit`, plus `uv_offset`), so seen from above with the default
/// camera it is not mirrored: u grows to the right and v towards the viewer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneScene {
    /// Camera position; `eye[1]` is its height above the plane.
    pub eye: [f64; 3],
    /// Rotation about the vertical axis, degrees (positive turns left, towards -x).
    pub yaw_deg: f64,
    /// Downward tilt of the view direction below the horizon, degrees.
    pub pitch_deg: f64,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f64,
    /// Texture repeats per world unit: uv = (x, z) * uv_per_unit + uv_offset.
    pub uv_per_unit: f64,
    pub uv_offset: [f64; 2],
}

impl Default for PlaneScene {
    /// Camera 1 unit above the plane, looking 12 degrees down, 60 degree vertical
    /// field of view: the horizon is about a third of the way down a 4:3 frame.
    /// The texture repeats every 13.3 world units: with a 2048-texel texture at
    /// 640x480 the bottom rows read about 0.6 texels per pixel (magnified, a
    /// texel spans 1.6 pixels) and the rows just under the horizon thousands
    /// of texels per pixel. The camera is turned 30 degrees left, so checkers and
    /// lines run diagonally across the frame (where moire shows most), and it
    /// stands at uv (0.1, 0.45), inside the test texture's line-grid cell.
    fn default() -> Self {
        PlaneScene {
            eye: [0.0, 1.0, 0.0],
            yaw_deg: 30.0,
            pitch_deg: 12.0,
            fov_y_deg: 60.0,
            uv_per_unit: 0.075,
            uv_offset: [0.1, 0.45],
        }
    }
}

/// Texture coordinates and their derivatives at one screen point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneHit {
    pub uv: [f64; 2],
    pub duv_dx: [f64; 2],
    pub duv_dy: [f64; 2],
    /// Ray parameter (distance along the un-normalised ray direction).
    pub t: f64,
}

type V3 = [f64; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

impl PlaneScene {
    /// Camera basis (forward, right, up), orthonormal, right-handed.
    fn basis(&self) -> (V3, V3, V3) {
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        let (sy, cy) = self.yaw_deg.to_radians().sin_cos();
        // Rotation about y applied to the yaw-0 basis: f = (0, -sp, -cp), r = (1, 0, 0), u = (0, cp, -sp).
        let rot = |v: V3| [v[0] * cy + v[2] * sy, v[1], -v[0] * sy + v[2] * cy];
        (rot([0.0, -sp, -cp]), rot([1.0, 0.0, 0.0]), rot([0.0, cp, -sp]))
    }

    /// The ray through screen point (px, py) of a width x height frame, in
    /// continuous pixel coordinates (pixel centres at i + 0.5), with the
    /// intersection of the plane and its exact derivatives. `None` if the ray
    /// does not meet the plane in front of the camera.
    ///
    /// With d(px, py) = f + sx r + sy u (sx, sy the screen offsets scaled by
    /// tan(fov/2)), the hit is P = O + t d with t = -O_y / d_y, so
    /// dt/dp = O_y d'_y / d_y^2 and dP/dp = t' d + t d', where d' is the
    /// derivative of the ray direction (r or -u times the pixel size).
    pub fn hit(&self, px: f64, py: f64, width: u32, height: u32) -> Option<PlaneHit> {
        let (f, r, u) = self.basis();
        let (w, h) = (width as f64, height as f64);
        let th = (self.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = w / h;
        let sx = (2.0 * px / w - 1.0) * th * aspect;
        let sy = (1.0 - 2.0 * py / h) * th;
        let d = add(add(f, scale(r, sx)), scale(u, sy));
        let dd_dx = scale(r, 2.0 * th * aspect / w);
        let dd_dy = scale(u, -2.0 * th / h);
        let oy = self.eye[1];
        if d[1] == 0.0 || oy == 0.0 {
            return None;
        }
        let t = -oy / d[1];
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        let dt = |dd: V3| oy * dd[1] / (d[1] * d[1]);
        let dp = |dd: V3| add(scale(d, dt(dd)), scale(dd, t));
        let p = add(self.eye, scale(d, t));
        let s = self.uv_per_unit;
        let (px_, py_) = (dp(dd_dx), dp(dd_dy));
        Some(PlaneHit {
            uv: [p[0] * s + self.uv_offset[0], p[2] * s + self.uv_offset[1]],
            duv_dx: [px_[0] * s, px_[2] * s],
            duv_dy: [py_[0] * s, py_[2] * s],
            t,
        })
    }

    /// Screen row (continuous y) of the horizon for a frame of `height`
    /// rows, when the camera has no roll (always, here): rays above it miss.
    pub fn horizon_y(&self, height: u32) -> f64 {
        let th = (self.fov_y_deg.to_radians() * 0.5).tan();
        // d_y = -sin(p) + sy cos(p) = 0  =>  sy = tan(p) (for a camera above the plane).
        let sy = self.pitch_deg.to_radians().tan();
        height as f64 * 0.5 * (1.0 - sy / th)
    }
}

/// The G-buffer of the plane scene: uv and exact analytic derivatives at
/// every pixel centre, the sky masked out.
pub fn plane_gbuffer(width: u32, height: u32, scene: &PlaneScene) -> GBuffer {
    let mut g = GBuffer::new(width, height);
    let f32x2 = |a: [f64; 2]| [a[0] as f32, a[1] as f32];
    for j in 0..height {
        for i in 0..width {
            let k = j as usize * width as usize + i as usize;
            if let Some(hit) = scene.hit(i as f64 + 0.5, j as f64 + 0.5, width, height) {
                let (uv, dx, dy) = (f32x2(hit.uv), f32x2(hit.duv_dx), f32x2(hit.duv_dy));
                // Far beyond f32's range the hit is of no use (and cannot be sampled).
                if uv.iter().chain(&dx).chain(&dy).all(|x| x.is_finite()) {
                    g.uv[k] = uv;
                    g.duv_dx[k] = dx;
                    g.duv_dy[k] = dy;
                    // The ray direction has unit length along the view axis: t is the eye depth.
                    g.depth[k] = hit.t as f32;
                    g.mask[k] = true;
                    g.texture_id[k] = 0;
                    g.material_id[k] = 0;
                    g.normal[k] = [0.0, 1.0, 0.0];
                }
            }
        }
    }
    g
}

/// The sky, as 8-bit sRGB: a pale blue.
pub const SKY_SRGB8: [u8; 3] = [168, 200, 236];

/// The sky colour in linear light for an image of `channels` channels (grey
/// images get its luminance; alpha is 1).
pub fn sky_linear(channels: u32) -> [f32; 4] {
    let t = srgb::srgb8_table();
    let [r, g, b] = SKY_SRGB8.map(|c| t[c as usize]);
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    match channels {
        1 | 2 => [y, 1.0, 0.0, 0.0],
        _ => [r, g, b, 1.0],
    }
}

/// Render the G-buffer with `texture` under `sampler`: covered pixels are
/// sampled through [`Texture::sample`] (level of detail from the analytic
/// derivatives, or the explicit `level` when given, like textureLod), sky
/// pixels get [`sky_linear`]. Returns `texture.channels()` linear floats per
/// pixel and the sampler's cost counters (covered pixels only).
pub fn render(
    gbuf: &GBuffer,
    texture: &Texture,
    sampler: &Sampler,
    level: Option<f32>,
) -> parvo_core::Result<(Vec<f32>, Stats)> {
    let c = texture.channels() as usize;
    let idx: Vec<usize> = (0..gbuf.len()).filter(|&k| gbuf.mask[k]).collect();
    let uv: Vec<[f32; 2]> = idx.iter().map(|&k| gbuf.uv[k]).collect();
    let dx: Vec<[f32; 2]> = idx.iter().map(|&k| gbuf.duv_dx[k]).collect();
    let dy: Vec<[f32; 2]> = idx.iter().map(|&k| gbuf.duv_dy[k]).collect();
    let lod = match level {
        Some(l) => Lod::Level(l),
        None => Lod::Derivatives { duv_dx: &dx, duv_dy: &dy },
    };
    let mut samples = vec![0.0f32; idx.len() * c];
    let stats = texture.sample(sampler, &uv, lod, &mut samples)?;
    let sky = sky_linear(texture.channels());
    let mut out = Vec::with_capacity(gbuf.len() * c);
    for _ in 0..gbuf.len() {
        out.extend_from_slice(&sky[..c]);
    }
    for (s, &k) in idx.iter().enumerate() {
        out[k * c..k * c + c].copy_from_slice(&samples[s * c..s * c + c]);
    }
    Ok((out, stats))
}

/// Linear floats to 8-bit for display: colour channels (the first of grey or
/// grey + alpha, the first three of RGB or RGBA) sRGB-encoded with
/// [`srgb::linear_to_srgb8`], alpha quantised linearly.
pub fn linear_to_srgb8_image(linear: &[f32], channels: u32) -> Vec<u8> {
    use rayon::prelude::*;
    // Texels per parallel task: a frame's encoding is a few ms of one core otherwise.
    const TEXELS: usize = 16384;
    let c = channels.max(1) as usize;
    let colour = if c <= 2 { 1 } else { 3 };
    let mut out = vec![0u8; linear.len()];
    out.par_chunks_mut(TEXELS * c).zip(linear.par_chunks(TEXELS * c)).for_each(|(o, l)| {
        for (ot, lt) in o.chunks_mut(c).zip(l.chunks(c)) {
            for (ch, (d, &x)) in ot.iter_mut().zip(lt).enumerate() {
                *d = if ch < colour { srgb::linear_to_srgb8(x) } else { quantise8(x) };
            }
        }
    });
    out
}

/// Linear floats to 8-bit without any transfer function (round to nearest, clamped).
pub fn quantise8(x: f32) -> u8 {
    if x.is_nan() {
        return 0;
    }
    (x * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural_texture;
    use parvo_core::{Filter, TextureOptions, Wrap};

    fn rel_close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * a.abs().max(b.abs()).max(1e-12)
    }

    #[test]
    fn derivatives_match_central_differences() {
        let scenes = [
            PlaneScene::default(),
            PlaneScene {
                yaw_deg: 27.0,
                pitch_deg: 20.0,
                eye: [3.0, 2.5, -1.0],
                uv_per_unit: 0.3,
                ..Default::default()
            },
            PlaneScene { pitch_deg: 75.0, fov_y_deg: 90.0, ..Default::default() },
        ];
        let (w, h) = (640u32, 480u32);
        let mut checked = 0;
        for s in &scenes {
            for &(i, j) in &[(0u32, 479u32), (320, 400), (639, 300), (17, 250), (500, 200), (320, 479), (100, 160)] {
                let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
                let Some(hit) = s.hit(px, py, w, h) else { continue };
                let e = 1e-3;
                let fx = |dx: f64, dy: f64| s.hit(px + dx, py + dy, w, h).unwrap().uv;
                let (a, b) = (fx(e, 0.0), fx(-e, 0.0));
                let (c, d) = (fx(0.0, e), fx(0.0, -e));
                for k in 0..2 {
                    let cd_x = (a[k] - b[k]) / (2.0 * e);
                    let cd_y = (c[k] - d[k]) / (2.0 * e);
                    // Components that are exactly zero (du/dx under no yaw ...) compare absolutely.
                    let scale_x = hit.duv_dx[0].abs().max(hit.duv_dx[1].abs());
                    let scale_y = hit.duv_dy[0].abs().max(hit.duv_dy[1].abs());
                    assert!(
                        (hit.duv_dx[k] - cd_x).abs() <= 1e-3 * scale_x,
                        "dx[{k}] at ({i},{j}): {} vs {cd_x}",
                        hit.duv_dx[k]
                    );
                    assert!(
                        (hit.duv_dy[k] - cd_y).abs() <= 1e-3 * scale_y,
                        "dy[{k}] at ({i},{j}): {} vs {cd_y}",
                        hit.duv_dy[k]
                    );
                    if hit.duv_dx[k].abs() > 1e-3 * scale_x {
                        assert!(rel_close(hit.duv_dx[k], cd_x, 1e-3));
                    }
                    if hit.duv_dy[k].abs() > 1e-3 * scale_y {
                        assert!(rel_close(hit.duv_dy[k], cd_y, 1e-3));
                    }
                }
                checked += 1;
            }
        }
        assert!(checked >= 15, "{checked}");
    }

    #[test]
    fn gbuffer_stores_the_analytic_values() {
        let s = PlaneScene { yaw_deg: 10.0, ..Default::default() };
        let g = plane_gbuffer(64, 48, &s);
        let k = 40 * 64 + 13;
        let hit = s.hit(13.5, 40.5, 64, 48).unwrap();
        assert!(g.mask[k]);
        assert_eq!(g.uv[k], [hit.uv[0] as f32, hit.uv[1] as f32]);
        assert_eq!(g.duv_dx[k], [hit.duv_dx[0] as f32, hit.duv_dx[1] as f32]);
        assert_eq!(g.duv_dy[k], [hit.duv_dy[0] as f32, hit.duv_dy[1] as f32]);
        assert_eq!(g.len(), 64 * 48);
    }

    #[test]
    fn sky_is_masked_and_ground_is_not() {
        let s = PlaneScene::default();
        let (w, h) = (640u32, 480u32);
        let g = plane_gbuffer(w, h, &s);
        let hy = s.horizon_y(h);
        // 12 degrees down, 30 degree half-fov: horizon at 240 (1 - tan12/tan30) = 151.6.
        assert!((hy - 240.0 * (1.0 - 12f64.to_radians().tan() / 30f64.to_radians().tan())).abs() < 1e-9);
        assert!(hy > 140.0 && hy < 160.0, "{hy}");
        for j in 0..h {
            let yc = j as f64 + 0.5;
            for i in [0u32, 1, 320, 638, 639] {
                let m = g.mask[(j * w + i) as usize];
                if yc < hy {
                    assert!(!m, "row {j} above the horizon is covered");
                } else if yc > hy {
                    assert!(m, "row {j} below the horizon is sky");
                }
            }
        }
        // Every sky pixel has zeroed data.
        for k in 0..g.len() {
            if !g.mask[k] {
                assert_eq!(g.uv[k], [0.0, 0.0]);
            }
        }
        assert_eq!(g.covered(), (h - hy.ceil() as u32) as usize * w as usize);
    }

    #[test]
    fn hand_values() {
        // Looking straight down from height 2, the centre pixel sees the point under the camera.
        let s = PlaneScene {
            eye: [3.0, 2.0, -5.0],
            yaw_deg: 0.0,
            pitch_deg: 90.0,
            uv_per_unit: 0.25,
            uv_offset: [0.125, 0.5],
            ..Default::default()
        };
        let hit = s.hit(50.5, 50.5, 101, 101).unwrap();
        assert!((hit.uv[0] - (3.0 * 0.25 + 0.125)).abs() < 1e-12, "{:?}", hit.uv);
        assert!((hit.uv[1] - (-5.0 * 0.25 + 0.5)).abs() < 1e-12, "{:?}", hit.uv);
        // One pixel spans 2 tan(30 deg) * 2 / 101 world units, in u along x and v along z
        // (screen up is -z when looking down with yaw 0, screen y is down => +z).
        let step = 2.0 * 30f64.to_radians().tan() * 2.0 / 101.0 * 0.25;
        assert!((hit.duv_dx[0] - step).abs() < 1e-12 && hit.duv_dx[1].abs() < 1e-12, "{:?}", hit.duv_dx);
        assert!(hit.duv_dy[0].abs() < 1e-12 && (hit.duv_dy[1] - step).abs() < 1e-12, "{:?}", hit.duv_dy);

        // 45 degrees down from height 1: the centre ray meets the plane 1 unit ahead (z = -1).
        let s =
            PlaneScene { pitch_deg: 45.0, yaw_deg: 0.0, uv_per_unit: 0.5, uv_offset: [0.0, 0.0], ..Default::default() };
        let hit = s.hit(50.5, 50.5, 101, 101).unwrap();
        assert!(hit.uv[0].abs() < 1e-12 && (hit.uv[1] + 0.5).abs() < 1e-12, "{:?}", hit.uv);
        // d(z)/d(py) = H / D^2 * 2 tan(30)/h with D = sin 45 at the centre => 2 H (2 tan 30 / 101).
        let dz = 2.0 * (2.0 * 30f64.to_radians().tan() / 101.0);
        assert!((hit.duv_dy[1] - dz * 0.5).abs() < 1e-12, "{:?}", hit.duv_dy);
        // Yawed 90 degrees left (looking along -x), the centre ray lands 1 unit towards -x.
        let s = PlaneScene {
            pitch_deg: 45.0,
            yaw_deg: 90.0,
            uv_per_unit: 0.5,
            uv_offset: [0.25, 0.0],
            ..Default::default()
        };
        let hit = s.hit(50.5, 50.5, 101, 101).unwrap();
        assert!((hit.uv[0] - (0.25 - 0.5)).abs() < 1e-12 && hit.uv[1].abs() < 1e-12, "{:?}", hit.uv);
        // Looking up: no hit.
        let s = PlaneScene { pitch_deg: -10.0, ..Default::default() };
        assert!(s.hit(50.5, 50.5, 101, 101).is_none());
    }

    #[test]
    fn default_scene_spans_magnification_to_heavy_minification() {
        let s = PlaneScene::default();
        let g = plane_gbuffer(640, 480, &s);
        let rho = |k: usize| {
            let (a, b) = (g.duv_dx[k], g.duv_dy[k]);
            let n = 2048.0f32;
            ((a[0] * n).hypot(a[1] * n)).max((b[0] * n).hypot(b[1] * n))
        };
        let bottom = rho(479 * 640 + 320);
        assert!(bottom > 0.5 && bottom < 1.0, "bottom texels per pixel {bottom}");
        let top = (0..g.len()).filter(|&k| g.mask[k]).map(rho).fold(0.0f32, f32::max);
        assert!(top > 500.0, "most minified {top}");
    }

    #[test]
    fn render_fills_sky_and_samples_ground() {
        let size = 64;
        let tex = procedural_texture(size);
        let t = Texture::from_u8(&tex, size, size, 3, TextureOptions { srgb: true, ..Default::default() }).unwrap();
        let g = plane_gbuffer(80, 60, &PlaneScene::default());
        let s = Sampler::new(Filter::Bilinear, Wrap::Repeat);
        let (img, st) = render(&g, &t, &s, None).unwrap();
        assert_eq!(img.len(), 80 * 60 * 3);
        assert_eq!(st.samples, g.covered() as u64);
        assert_eq!(st.texel_reads, 4 * g.covered() as u64);
        let sky = sky_linear(3);
        assert_eq!(&img[0..3], &sky[..3]);
        let k = 59 * 80 + 40;
        // The bottom pixel equals a direct bilinear sample at its uv.
        let mut one = [0.0f32; 3];
        t.sample(&s, &[g.uv[k]], Lod::Base, &mut one).unwrap();
        assert_eq!(&img[k * 3..k * 3 + 3], &one);
        // Forced level: every read comes from the 1x1 level -> the texture mean everywhere.
        let top = (t.level_count() - 1) as f32;
        let (img, _) = render(&g, &t, &Sampler::new(Filter::Trilinear, Wrap::Repeat), Some(top)).unwrap();
        let mean = t.level_linear(t.level_count() - 1).unwrap();
        assert!((img[k * 3] - mean[0]).abs() < 1e-6);
        let enc = linear_to_srgb8_image(&img, 3);
        assert_eq!(&enc[0..3], &SKY_SRGB8);
    }

    #[test]
    fn srgb8_image_encodes_colour_not_alpha() {
        let v = linear_to_srgb8_image(&[0.5, 0.5, 0.5, 0.5], 4);
        assert_eq!(v, vec![188, 188, 188, 128]);
        let v = linear_to_srgb8_image(&[0.5, 0.5], 2);
        assert_eq!(v, vec![188, 128]);
        assert_eq!(linear_to_srgb8_image(&[1.5, -1.0, f32::NAN], 1), vec![255, 0, 0]);
    }
}
