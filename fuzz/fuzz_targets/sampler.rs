//! The sampler on arbitrary textures (size, channels, storage type, sRGB,
//! pyramid filter), sampler state (every filter and wrap, border, LOD bias and
//! clamps, max_aniso, spp, probe density, backend) and sample points (uv and
//! derivatives, any f32: NaN, infinities, huge and tiny values).
//!
//! Beyond "no panic": with finite input, every filter whose weights are
//! non-negative (all but the Catmull-Rom and Mitchell cubics) returns a convex
//! combination of stored texels (and the border colour), so each channel lies
//! within their range; the cubics return finite values. A result outside is
//! garbage.
#![no_main]
use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use parvo_fuzz::pick;
use parvo_core::{Backend, Filter, Lod, LodParams, PyramidFilter, Sampler, Texture, TextureOptions, Wrap};

#[derive(Arbitrary, Debug)]
struct Case {
    width: u8,
    height: u8,
    channels: u8,
    storage: u8,
    srgb: bool,
    mipmaps: bool,
    pyramid: u8,
    filter: u8,
    wrap_u: u8,
    wrap_v: u8,
    border: [f32; 4],
    lod_bias: f32,
    min_lod: f32,
    max_lod: f32,
    max_aniso: u8,
    spp: u16,
    probe_density: f32,
    backend: u8,
    lod: u8,
    level: f32,
    texels: Vec<u8>,
    points: Vec<([f32; 2], [f32; 2], [f32; 2])>,
}

fuzz_target!(|c: Case| {
    let (w, h) = (1 + c.width as u32 % 48, 1 + c.height as u32 % 48);
    let ch = 1 + c.channels as u32 % 4;
    let n = (w * h * ch) as usize;
    let byte = |i: usize| if c.texels.is_empty() { 0 } else { c.texels[i % c.texels.len()] };
    let opts = TextureOptions {
        srgb: c.srgb,
        mipmaps: c.mipmaps,
        pyramid_filter: pick(&PyramidFilter::ALL, c.pyramid),
        ..Default::default()
    };
    let tex = match c.storage % 3 {
        0 => Texture::from_u8(&(0..n).map(byte).collect::<Vec<_>>(), w, h, ch, opts),
        1 => Texture::from_u16(&(0..n).map(|i| (byte(i) as u16) * 257 ^ (i as u16 & 0x3f)).collect::<Vec<_>>(), w, h, ch, opts),
        // Finite float texels in [-1, 3): the range check below needs a finite hull.
        _ => Texture::from_f32(&(0..n).map(|i| (byte(i) as f32 - 64.0) / 64.0).collect::<Vec<_>>(), w, h, ch, opts),
    }
    .expect("a small texture builds");

    let sampler = Sampler {
        filter: pick(&Filter::ALL, c.filter),
        wrap_u: pick(&Wrap::ALL, c.wrap_u),
        wrap_v: pick(&Wrap::ALL, c.wrap_v),
        border: c.border,
        lod: LodParams { lod_bias: c.lod_bias, min_lod: c.min_lod, max_lod: c.max_lod },
        max_aniso: c.max_aniso as u32,
        spp: c.spp as u32,
        probe_density: c.probe_density,
    };
    let pts = &c.points[..c.points.len().min(64)];
    let uv: Vec<[f32; 2]> = pts.iter().map(|p| p.0).collect();
    let dx: Vec<[f32; 2]> = pts.iter().map(|p| p.1).collect();
    let dy: Vec<[f32; 2]> = pts.iter().map(|p| p.2).collect();
    let lod = match c.lod % 3 {
        0 => Lod::Base,
        1 => Lod::Derivatives { duv_dx: &dx, duv_dy: &dy },
        _ => Lod::Level(c.level),
    };
    let mut out = vec![0.0f32; uv.len() * ch as usize];
    let backend = pick(&Backend::ALL, c.backend);
    let stats = match tex.sample_with(&sampler, &uv, lod, &mut out, backend) {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    assert_eq!(stats.samples, uv.len() as u64);

    // The range every stored texel (any level, linear) and the border span.
    let mut lo = vec![f32::INFINITY; ch as usize];
    let mut hi = vec![f32::NEG_INFINITY; ch as usize];
    for k in 0..tex.level_count() {
        for t in tex.level_linear(k).unwrap().chunks_exact(ch as usize) {
            for (j, &x) in t.iter().enumerate() {
                lo[j] = lo[j].min(x);
                hi[j] = hi[j].max(x);
            }
        }
    }
    if sampler.wrap_u == Wrap::ClampToBorder || sampler.wrap_v == Wrap::ClampToBorder {
        for j in 0..ch as usize {
            lo[j] = lo[j].min(c.border[j]);
            hi[j] = hi[j].max(c.border[j]);
        }
    }
    let cubic = matches!(sampler.filter, Filter::Bicubic | Filter::Mitchell);
    for (i, px) in out.chunks_exact(ch as usize).enumerate() {
        let finite_in = uv[i].iter().all(|x| x.is_finite())
            && (c.lod % 3 != 1 || dx[i].iter().chain(&dy[i]).all(|x| x.is_finite()));
        if !finite_in {
            continue;
        }
        for (j, &v) in px.iter().enumerate() {
            assert!(v.is_finite(), "point {i}: channel {j} is {v} for finite input ({:?})", pts[i]);
            if !cubic {
                let tol = 1e-4 * (1.0 + hi[j].abs().max(lo[j].abs()));
                assert!(
                    v >= lo[j] - tol && v <= hi[j] + tol,
                    "point {i}: channel {j} = {v} outside the texels' range [{}, {}] ({:?})",
                    lo[j],
                    hi[j],
                    pts[i]
                );
            }
        }
    }
    // The LOD and footprint entry points on the same derivatives.
    let mut lam = vec![0.0f32; dx.len()];
    let _ = tex.lod(&dx, &dy, &sampler.lod, &mut lam);
    let mut axes = vec![[0.0f32; 4]; dx.len()];
    let _ = tex.footprint_axes(&dx, &dy, &mut axes);
});
