//! Texture build time (level 0 copy + mip pyramid):
//! cargo run --release -p parvo-core --example bench_pyramid
use parvo_core::*;
use std::time::Instant;

fn noise(len: usize) -> Vec<u8> {
    let mut x = 12345u32;
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 24) as u8
        })
        .collect()
}

fn median_ms(data: &[u8], w: u32, h: u32, c: u32, opts: TextureOptions) -> (f64, f64) {
    let mut ts = vec![];
    for _ in 0..9 {
        let t0 = Instant::now();
        let t = Texture::from_u8(data, w, h, c, opts).unwrap();
        ts.push(t0.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(t);
    }
    ts.sort_by(|a, b| a.total_cmp(b));
    (ts[4], ts[0])
}

fn main() {
    let cases: [(u32, u32, u32); 2] = [(2048, 2048, 4), (4000, 3000, 3)];
    for (w, h, c) in cases {
        let data = noise((w * h * c) as usize);
        for srgb in [true, false] {
            for mipmaps in [true, false] {
                let (med, min) = median_ms(&data, w, h, c, TextureOptions { srgb, mipmaps, ..Default::default() });
                println!("{w}x{h}x{c} u8 srgb={srgb} mipmaps={mipmaps}: median {med:.2} ms (min {min:.2})");
            }
        }
    }
}
