//! The summed-area table (Crow 1984) of level 0, built on the first `sat`
//! sample of a texture and kept with it; `reference::sat` filters with it.

use super::{colour_channels, Texels, Texture};
use crate::codec as srgb;
use crate::error::{Error, Result};
use crate::types::Stats;
use rayon::prelude::*;

#[derive(Debug, Clone)]
enum SatData {
    I64(Vec<i64>),
    F64(Vec<f64>),
}

/// The summed-area table of level 0.
#[derive(Debug, Clone)]
pub struct SatTable {
    pub(crate) w: usize,
    pub(crate) h: usize,
    pub(crate) c: usize,
    /// Linear value = stored sum x scale, per channel.
    pub(crate) scale: [f64; 4],
    data: SatData,
}

const FIXED: f64 = (1u64 << 24) as f64;

impl SatTable {
    pub(crate) fn build(t: &Texture) -> Result<SatTable> {
        let (w, h, c) = (t.width() as usize, t.height() as usize, t.channels() as usize);
        let sc = t.stored_channels() as usize;
        let colour = colour_channels(t.channels()) as usize;
        let srgb_ch = |ch: usize| t.srgb() && ch < colour;
        let mut scale = [1.0f64; 4];
        let data = match t.texels() {
            Texels::U8(d) => {
                let mut lut = [[0i64; 256]; 4];
                for ch in 0..c {
                    for (x, e) in lut[ch].iter_mut().enumerate() {
                        *e = if srgb_ch(ch) { (srgb::srgb8_table()[x] as f64 * FIXED).round() as i64 } else { x as i64 };
                    }
                    scale[ch] = if srgb_ch(ch) { 1.0 / FIXED } else { 1.0 / 255.0 };
                }
                SatData::I64(prefix(w, h, c, |i, j, ch| lut[ch][d[(j * w + i) * sc + ch] as usize])?)
            }
            Texels::U16(d) => {
                for (ch, s) in scale.iter_mut().enumerate().take(c) {
                    *s = if srgb_ch(ch) { 1.0 / FIXED } else { 1.0 / 65535.0 };
                }
                let tab = srgb::srgb16_table();
                SatData::I64(prefix(w, h, c, |i, j, ch| {
                    let x = d[(j * w + i) * sc + ch];
                    if srgb_ch(ch) {
                        (tab[x as usize] as f64 * FIXED).round() as i64
                    } else {
                        x as i64
                    }
                })?)
            }
            // Float textures are stored linear already.
            Texels::F32(d) => SatData::F64(prefix(w, h, c, |i, j, ch| d[(j * w + i) * sc + ch] as f64)?),
        };
        Ok(SatTable { w, h, c, scale, data })
    }

    /// Bytes held by the table.
    pub fn bytes(&self) -> usize {
        (self.w + 1) * (self.h + 1) * self.c * 8
    }

    #[inline(always)]
    fn at(&self, i: usize, j: usize, ch: usize) -> f64 {
        let k = (j * (self.w + 1) + i) * self.c + ch;
        match &self.data {
            SatData::I64(d) => d[k] as f64,
            SatData::F64(d) => d[k],
        }
    }

    /// S at continuous table coordinates (x, y) in [0, W] x [0, H], all channels
    /// (unscaled), bilinear between the four entries around it.
    #[inline(always)]
    pub(crate) fn lookup(&self, x: f64, y: f64, st: &mut Stats) -> [f64; 4] {
        let i = (crate::math::floor_f64(x) as usize).min(self.w.saturating_sub(1));
        let j = (crate::math::floor_f64(y) as usize).min(self.h.saturating_sub(1));
        let (fx, fy) = (x - i as f64, y - j as f64);
        let mut out = [0.0; 4];
        for (ch, o) in out.iter_mut().enumerate().take(self.c) {
            let s00 = self.at(i, j, ch);
            let s10 = self.at(i + 1, j, ch);
            let s01 = self.at(i, j + 1, ch);
            let s11 = self.at(i + 1, j + 1, ch);
            let a = s00 + fx * (s10 - s00);
            let b = s01 + fx * (s11 - s01);
            *o = a + fy * (b - a);
        }
        st.texel_reads += 4;
        st.lerps += 3;
        out
    }
}

/// The table from a texel accessor, in parallel: row prefix sums, then column sums.
fn prefix<T>(w: usize, h: usize, c: usize, f: impl Fn(usize, usize, usize) -> T + Sync) -> Result<Vec<T>>
where
    T: Copy + Default + Send + Sync + std::ops::Add<Output = T>,
{
    let row = (w + 1) * c;
    let n = row * (h + 1);
    let mut v = Vec::new();
    // A failed allocation is an error for the caller, not an abort.
    v.try_reserve_exact(n).map_err(|_| {
        Error::arg(
            "filter",
            format!("sat: cannot allocate the summed-area table ({} MiB for {w}x{h}x{c})", (n * 8) >> 20),
        )
    })?;
    v.resize(n, T::default());
    v[row..].par_chunks_mut(row).enumerate().for_each(|(j, r)| {
        let mut acc = [T::default(); 4];
        for i in 0..w {
            for ch in 0..c {
                acc[ch] = acc[ch] + f(i, j, ch);
                r[(i + 1) * c + ch] = acc[ch];
            }
        }
    });
    // Column sums: each row adds the one above it (split in column blocks for the threads).
    let blocks: Vec<(usize, usize)> = (0..row).step_by(4096).map(|s| (s, (s + 4096).min(row))).collect();
    let ptr = SendPtr(v.as_mut_ptr());
    blocks.par_iter().for_each(|&(s, e)| {
        let p = ptr;
        for j in 2..=h {
            for k in s..e {
                // SAFETY: blocks are disjoint column ranges; rows j-1 and j are distinct.
                unsafe {
                    let above = *p.0.add((j - 1) * row + k);
                    let cur = p.0.add(j * row + k);
                    *cur = *cur + above;
                }
            }
        }
    });
    Ok(v)
}

#[derive(Clone, Copy)]
struct SendPtr<T>(*mut T);
unsafe impl<T> Send for SendPtr<T> {}
unsafe impl<T> Sync for SendPtr<T> {}

