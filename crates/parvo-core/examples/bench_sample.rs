//! Sampler benchmark: a 1024x768 grazing-plane frame from a 2048x2048 RGB8
//! texture (noise on a checkerboard, repeat wrap), every backend this CPU has,
//! timed interleaved run by run on the rayon pool; prints median and minimum.
//!
//! ```text
//! cargo run --release -p parvo-core --example bench_sample -- \
//!     [--runs 15] [--threads 2] [--filter trilinear,aniso,...] [--colour linear|srgb] \
//!     [--pitch 20] [--tex 2048] [--simd-only] [--max-aniso 16] [--density 1] [--spp 16]
//! ```
//!
//! `--filter all` times every filter (`--filter footprint` the footprint
//! filters, aniso at probe densities 1, 1.5 and 2). nearest, bilinear and the
//! cubics are called without derivatives (level 0, like `cv2.remap`), the
//! mipmapped and footprint filters with per-pixel derivatives. Every
//! SIMD result is checked against the scalar reference (colours within 1e-5,
//! identical counters) before its time is printed. `--simd-only` times the
//! scalar reference once.

use parvo_core::{Backend, Cost, Filter, Footprint, Lod, MipMode, Sampler, Stats, Texture, TextureOptions, Wrap};
use std::time::Instant;

const W: usize = 1024;
const H: usize = 768;

/// Per-pixel uv and its screen-space derivatives.
struct Frame {
    uv: Vec<[f32; 2]>,
    dx: Vec<[f32; 2]>,
    dy: Vec<[f32; 2]>,
}

/// Camera at height 1 above the plane, 60 degree vertical field of view,
/// pitched down by `pitch` degrees; each pixel's ray is intersected with the
/// plane (rays at or above the horizon are held just below it, so every pixel
/// samples the far plane). The texture repeats every 8 units.
fn plane_point(x: f32, y: f32, pitch: f32) -> [f32; 2] {
    let tan_half = (30f32).to_radians().tan();
    let aspect = W as f32 / H as f32;
    let xn = (2.0 * x / W as f32 - 1.0) * tan_half * aspect;
    let yn = (1.0 - 2.0 * y / H as f32) * tan_half;
    let (s, c) = pitch.to_radians().sin_cos();
    let dy = (yn * c - s).min(-2e-3);
    let dz = yn * s + c;
    let t = 1.0 / -dy;
    let scale = 1.0 / 8.0;
    [xn * t * scale, dz * t * scale]
}

/// Derivatives by forward differences to the next pixel.
fn frame(pitch: f32) -> Frame {
    let mut f = Frame { uv: Vec::with_capacity(W * H), dx: Vec::with_capacity(W * H), dy: Vec::with_capacity(W * H) };
    for y in 0..H {
        for x in 0..W {
            let (xf, yf) = (x as f32 + 0.5, y as f32 + 0.5);
            let p = plane_point(xf, yf, pitch);
            let px = plane_point(xf + 1.0, yf, pitch);
            let py = plane_point(xf, yf + 1.0, pitch);
            f.uv.push(p);
            f.dx.push([px[0] - p[0], px[1] - p[1]]);
            f.dy.push([py[0] - p[0], py[1] - p[1]]);
        }
    }
    f
}

fn texture(srgb: bool, size: u32) -> Texture {
    let n = size as usize;
    let mut data = vec![0u8; n * n * 3];
    let mut s: u32 = 0x1234_5678;
    for j in 0..n {
        for i in 0..n {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            let check = if ((i / 64) ^ (j / 64)) & 1 == 0 { 200u32 } else { 40 };
            for c in 0..3 {
                let noise = (s >> (8 * c)) & 63;
                data[(j * n + i) * 3 + c] = (check + noise).min(255) as u8;
            }
        }
    }
    Texture::from_u8(&data, size, size, 3, TextureOptions { srgb, ..Default::default() }).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let opt = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let num = |name: &str, d: f64| opt(name).map(|v| v.parse::<f64>().unwrap()).unwrap_or(d);
    let runs = num("--runs", 15.0).max(1.0) as usize;
    let threads = num("--threads", 2.0) as usize;
    let tex_size = num("--tex", 2048.0) as u32;
    let pitch = num("--pitch", 20.0) as f32;
    let simd_only = args.iter().any(|a| a == "--simd-only");
    let colours: Vec<bool> = match opt("--colour").as_deref() {
        Some("linear") => vec![false],
        Some("srgb") => vec![true],
        _ => vec![false, true],
    };
    let max_aniso = num("--max-aniso", 16.0) as u32;
    let spp = num("--spp", 16.0) as u32;
    let density = num("--density", 1.0) as f32;
    // (filter, probe density)
    let filters: Vec<(Filter, f32)> = match opt("--filter").as_deref() {
        Some("all") => Filter::ALL.iter().map(|&f| (f, density)).collect(),
        Some("footprint") => vec![
            (Filter::Trilinear, 1.0),
            (Filter::Aniso, 1.0),
            (Filter::Aniso, 1.5),
            (Filter::Aniso, 2.0),
            (Filter::AnisoEllipse, density),
            (Filter::Ewa, density),
            (Filter::Sat, density),
            (Filter::Supersample, density),
        ],
        Some(list) => list.split(',').map(|f| (f.parse().unwrap(), density)).collect(),
        None => vec![
            Filter::Nearest,
            Filter::Bilinear,
            Filter::Trilinear,
            Filter::BilinearMipNearest,
            Filter::NearestMipLinear,
        ]
        .into_iter()
        .map(|f| (f, density))
        .collect(),
    };
    rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().unwrap();
    let fr = frame(pitch);
    let n = fr.uv.len();

    let probe = texture(false, tex_size);
    let mut lambda = vec![0f32; n];
    probe.lod(&fr.dx, &fr.dy, &Default::default(), &mut lambda).unwrap();
    let magnified = lambda.iter().filter(|l| l.is_nan() || **l <= 0.0).count() as f64 / n as f64;
    let mean = lambda.iter().map(|l| l.max(0.0) as f64).sum::<f64>() / n as f64;
    println!(
        "{W}x{H} frame (pitch {pitch} deg: {:.0}% magnified, mean max(lambda, 0) {mean:.2}), \
         {tex_size}x{tex_size} RGB8 texture, {threads} threads, {runs} runs (ms)",
        magnified * 100.0
    );
    let all = [Backend::Scalar, Backend::Avx2, Backend::Avx512];
    println!("{:<22} {:>7} {:>16} {:>16} {:>16}  reads/sample", "filter", "colour", "scalar", "avx2", "avx512");
    println!("{:<22} {:>7} {:>16} {:>16} {:>16}", "", "", "median / min", "median / min", "median / min");
    for srgb in colours {
        let tex = texture(srgb, tex_size);
        for &(f, d) in &filters {
            let s = Sampler { max_aniso, spp, probe_density: d, ..Sampler::new(f, Wrap::Repeat) };
            let lod = if f.mip_mode() == MipMode::None && f.footprint() == Footprint::Lambda {
                Lod::Base
            } else {
                Lod::Derivatives { duv_dx: &fr.dx, duv_dy: &fr.dy }
            };
            let bes: Vec<Backend> = all.into_iter().filter(|&b| tex.resolve_backend(&s, b) == b).collect();
            let mut outs: Vec<Vec<f32>> = bes.iter().map(|_| vec![0f32; n * 3]).collect();
            let mut sts = vec![Stats::default(); bes.len()];
            let mut times: Vec<Vec<f64>> = bes.iter().map(|_| Vec::new()).collect();
            // Interleaved, so that a change in the machine's speed during the
            // measurement affects every backend alike. Run 0 warms up.
            for run in 0..=runs {
                for (bi, &be) in bes.iter().enumerate() {
                    if be == Backend::Scalar && simd_only && run > 1 {
                        continue;
                    }
                    let t0 = Instant::now();
                    sts[bi] = tex.sample_with(&s, &fr.uv, lod, &mut outs[bi], be).unwrap();
                    if run > 0 {
                        times[bi].push(t0.elapsed().as_secs_f64() * 1e3);
                    }
                }
            }
            let mut cells = Vec::new();
            for be in all {
                let Some(bi) = bes.iter().position(|&b| b == be) else {
                    cells.push(format!("{:>16}", "-"));
                    continue;
                };
                if bi > 0 {
                    let maxd = outs[0].iter().zip(&outs[bi]).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
                    assert_eq!(sts[bi], sts[0], "counters differ for {f} {be}");
                    assert!(maxd <= 1e-5, "{f} {be}: max difference {maxd}");
                }
                let t = &mut times[bi];
                t.sort_by(|a, b| a.partial_cmp(b).unwrap());
                cells.push(format!("{:>7.2} / {:>6.2}", t[t.len() / 2], t[0]));
            }
            let label = if f == Filter::Aniso || f == Filter::AnisoEllipse {
                format!("{} d={d}", f.name())
            } else {
                f.name().to_string()
            };
            println!(
                "{:<22} {:>7} {}  {:.2}",
                label,
                if srgb { "srgb" } else { "linear" },
                cells.join(" "),
                sts[0].per_sample(Cost::TexelReads)
            );
        }
    }
}
