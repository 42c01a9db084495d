"""Load time of the same scene files with trimesh, for comparison with
`cargo run -p parvo-scene --release --example load_bench` (not a test).

    python crates/parvo-scene/examples/load_bench_trimesh.py [FILE...]

Defaults to Sponza (OBJ + MTL + JPEG textures) and DamagedHelmet (glTF) in
../shared/assets beside the repository. Median of 5 loads after one warm-up;
`trimesh.load(..., force="scene")` decodes the textures (Pillow), as parvo's
full load does; the geometry-only row passes `skip_materials=True`.
"""

import statistics
import sys
import time
from pathlib import Path

import trimesh


def bench(path: Path, **kw: object) -> float:
    trimesh.load(str(path), force="scene", **kw)
    times = []
    for _ in range(5):
        t = time.perf_counter()
        s = trimesh.load(str(path), force="scene", **kw)
        # Make sure texture images are decoded (PIL loads lazily).
        for g in s.geometry.values():
            img = getattr(getattr(getattr(g, "visual", None), "material", None), "image", None)
            if img is None:
                img = getattr(getattr(getattr(g, "visual", None), "material", None), "baseColorTexture", None)
            if img is not None:
                img.load()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    files = [Path(a) for a in sys.argv[1:]]
    if not files:
        assets = Path(__file__).resolve().parents[4] / "shared" / "assets"
        files = [assets / "sponza/sponza.obj", assets / "gltf/2.0/DamagedHelmet/glTF/DamagedHelmet.gltf"]
    print(f"trimesh {trimesh.__version__}")
    print(f"{'file':<28} {'triangles':>10} {'full load ms':>14} {'geometry ms':>14}")
    for f in files:
        s = trimesh.load(str(f), force="scene")
        tris = sum(len(g.faces) for g in s.geometry.values())
        full = bench(f)
        geom = bench(f, skip_materials=True)
        print(f"{f.name:<28} {tris:>10} {full * 1e3:>14.1f} {geom * 1e3:>14.1f}")


if __name__ == "__main__":
    main()
