//! Load time of scene files: `cargo run -p parvo-scene --release --example load_bench [FILE...]`.
//!
//! With no arguments it loads the Sponza atrium (OBJ + MTL + JPEG textures)
//! and DamagedHelmet (glTF) from `../shared/assets` beside the repository.
//! Each file is loaded 5 times (after one warm-up load); the median is
//! printed, for the whole load (geometry + texture decoding) and for the
//! geometry alone (`decode_textures: false`).

use parvo_scene::{load_scene, SceneOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn time(path: &Path, opts: &SceneOptions, runs: usize) -> f64 {
    load_scene(path, opts).expect("load");
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                let s = load_scene(path, opts).expect("load");
                let dt = t.elapsed().as_secs_f64();
                std::hint::black_box(s);
                dt
            })
            .collect(),
    )
}

fn main() {
    let mut files: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if files.is_empty() {
        let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets");
        files = vec![assets.join("sponza/sponza.obj"), assets.join("gltf/2.0/DamagedHelmet/glTF/DamagedHelmet.gltf")];
    }
    let full = SceneOptions::default();
    let geom = SceneOptions { decode_textures: false, ..SceneOptions::default() };
    println!(
        "{:<28} {:>10} {:>9} {:>9} {:>14} {:>14}",
        "file", "triangles", "vertices", "textures", "full load ms", "geometry ms"
    );
    for f in files {
        if !f.exists() {
            println!("{}: not found, skipped", f.display());
            continue;
        }
        let s = load_scene(&f, &full).unwrap_or_else(|e| panic!("{e}"));
        let tf = time(&f, &full, 5);
        let tg = time(&f, &geom, 5);
        println!(
            "{:<28} {:>10} {:>9} {:>9} {:>14.1} {:>14.1}",
            f.file_name().unwrap().to_string_lossy(),
            s.triangle_count(),
            s.vertex_count(),
            s.textures.len(),
            tf * 1e3,
            tg * 1e3
        );
        if std::env::var_os("PARVO_BENCH_VERBOSE").is_some() {
            for t in &s.textures {
                let im = t.image.as_ref().unwrap();
                println!("  texture {} {}x{}x{} {:?}", t.name, im.width, im.height, im.channels, t.sampler);
            }
            for c in &s.cameras {
                println!("  camera {:?}", c);
            }
            for w in &s.warnings {
                println!("  warning: {w}");
            }
            println!("  bounds {:?}", s.bounds);
        }
    }
}
