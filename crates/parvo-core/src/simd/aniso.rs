//! The aniso filter (`crate::footprint`, `Kernel::aniso`), written once over
//! [`Lanes`]: N (or the dense scheme's M), lambda' and the probe line per
//! lane with the scalar's operations (so every lane takes the same probes,
//! levels and weights), then the probes in lock step, lanes with fewer probes
//! masked off.

use super::kernel::{self, by_step, fast_log2, level, nch, reduce, At, Spec, K};
use super::lanes::{Lanes, Out};
use super::{CostProfile, Counts, LodSrc, MipMode, Plan, MAX_PROBES};

/// Sample one chunk; `lod` must hold per-sample derivatives.
#[inline(always)]
pub(crate) unsafe fn chunk<L: Lanes, S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out {
    debug_assert!(p.mode == MipMode::Linear);
    let k = kernel::make_k::<L, S>(p);
    let (amax, dens) = p.aniso.expect("aniso plan");
    let mut cnt = Counts { aniso: true, profile: p.profile.then(CostProfile::default), ..Default::default() };
    let LodSrc::Derivs { dx, dy } = lod else { unreachable!("aniso runs SIMD with derivatives only") };
    by_step!(L, p.channels, uv, dx, dy, out, step::<L, S>, (&k, amax, dens, &mut cnt));
    let st = cnt.stats(uv.len(), true);
    (st, cnt.profile.take())
}

/// One step of N samples: the probe plan per lane, the probes, store.
#[inline(always)]
unsafe fn step<L: Lanes, S: Spec>(at: At, k: &K<L>, amax: u32, dens: f32, cnt: &mut Counts) {
    let (u0, v0) = L::load2(at.uv);
    let (dxu, dxv) = L::load2(at.dx);
    let (dyu, dyv) = L::load2(at.dy);
    let (zero, one, inf) = (L::splat(0.0), L::splat(1.0), L::splat(f32::INFINITY));
    let fin = kernel::finite::<L>(u0, v0);
    let (m2, px2, py2) = kernel::footprint2::<L>(k, dxu, dxv, dyu, dyv);
    let lam = L::mul(L::splat(0.5), fast_log2::<L>(m2));
    // The major derivative: dx where Px^2 >= Py^2.
    let xm = L::ge(px2, py2);
    let (pmax2, pmin2) = (L::sel(xm, py2, px2), L::sel(xm, px2, py2));
    let (maju, majv) = (L::sel(xm, dyu, dxu), L::sel(xm, dyv, dxv));
    // N = min(ceil(Pmax / Pmin), max_aniso); 1 where lambda is not finite.
    let af = L::splat(amax as f32);
    let r = L::sqrt(L::div(pmax2, pmin2));
    let nr = L::min(L::max(L::ceil(r), one), af);
    let nr = L::sel(L::ge(r, af), nr, af);
    let nf = L::sel(L::gt(pmin2, zero), af, nr);
    let lamfin = L::lt(L::abs(lam), inf);
    let nf = L::sel(lamfin, one, nf);
    let base = L::sel(L::eq(nf, one), L::sub(lam, fast_log2::<L>(nf)), lam);
    // probe_density > 1 (and max_aniso > 1): the dense scheme on the true
    // footprint, `footprint::dense_plan` operation by operation.
    let (mf, base, maju, majv, dense) = if dens > 1.0 && amax > 1 {
        let (ax, ay) = (L::mul(dxu, k.w0f), L::mul(dxv, k.h0f));
        let (bx, by) = (L::mul(dyu, k.w0f), L::mul(dyv, k.h0f));
        let p = L::add(L::mul(ax, ax), L::mul(bx, bx));
        let q = L::add(L::mul(ax, ay), L::mul(bx, by));
        let r = L::add(L::mul(ay, ay), L::mul(by, by));
        let half = L::mul(L::splat(0.5), L::sub(p, r));
        let disc = L::sqrt(L::add(L::mul(half, half), L::mul(q, q)));
        let l1 = L::add(L::mul(L::splat(0.5), L::add(p, r)), disc);
        let dense = L::and(L::and(L::gt(l1, zero), L::lt(l1, inf)), lamfin);
        let smax = L::sqrt(l1);
        let det = L::sub(L::mul(ax, by), L::mul(ay, bx));
        let smin = L::min(L::div(L::abs(det), smax), smax);
        let ratio = L::sel(L::gt(L::mul(smin, af), smax), af, L::div(smax, smin));
        let dm = L::ceil(L::mul(L::splat(dens), ratio));
        let dm = L::min(L::max(dm, one), L::splat(MAX_PROBES as f32));
        let db = L::sub(L::mul(L::splat(0.5), fast_log2::<L>(l1)), fast_log2::<L>(ratio));
        let db = L::add(db, L::splat(super::DENSE_LEVEL_BIAS));
        let pr = L::ge(p, r);
        let v0 = L::sel(pr, q, L::sub(l1, r));
        let v1 = L::sel(pr, L::sub(l1, p), q);
        let mv = L::max(L::abs(v0), L::abs(v1));
        let good = L::and(L::gt(mv, zero), L::lt(mv, inf));
        let (s0, s1) = (L::div(v0, mv), L::div(v1, mv));
        let nn = L::sqrt(L::add(L::mul(s0, s0), L::mul(s1, s1)));
        let e0 = L::sel(good, one, L::div(s0, nn));
        let e1 = L::sel(good, zero, L::div(s1, nn));
        let du = L::div(L::mul(e0, smax), k.w0f);
        let dv = L::div(L::mul(e1, smax), k.h0f);
        (L::sel(dense, nf, dm), L::sel(dense, base, db), L::sel(dense, maju, du), L::sel(dense, majv, dv), dense)
    } else {
        (nf, base, maju, majv, L::mask(false))
    };
    let (d, frac, two) = kernel::choose(k, kernel::apply_lod(k, base));
    let la = level::<L, S>(k, d);
    let lb = level::<L, S>(k, L::mini(L::addi(d, L::splati(1)), L::splati(k.q)));
    let two = L::and(two, fin);
    let inv = L::div(one, L::sel(dense, L::add(mf, one), mf));
    let w = L::div(one, mf);
    let single = L::eq(mf, one);
    let mi = L::cvtt(mf);
    let mmax = L::max_lane(fin, mi);
    let mut acc = [zero; 4];
    let (wu, wv) = kernel::wraps::<L, S>(k);
    for i in 1..=mmax {
        let active = L::and(fin, L::gti(mi, L::splati(i - 1)));
        let fi = L::splat(i as f32);
        let t = L::sel(dense, fi, L::sub(fi, L::splat(0.5)));
        let t = L::sub(L::mul(t, inv), L::splat(0.5));
        let uu = L::sel(single, L::add(u0, L::mul(t, maju)), u0);
        let vv = L::sel(single, L::add(v0, L::mul(t, majv)), v0);
        let uu = L::keep(active, reduce::<L>(wu, uu));
        let vv = L::keep(active, reduce::<L>(wv, vv));
        let t2 = L::and(active, two);
        let px = kernel::levels::<L, S>(k, uu, vv, active, &la, &lb, None, frac, t2, cnt);
        for c in 0..nch(S::A) {
            acc[c] = L::sel(active, acc[c], L::fma(w, px[c], acc[c]));
        }
    }
    let ms = L::lanes(L::seli(fin, L::splati(0), mi));
    let twobits = L::bits(two);
    for (lane, &m) in ms.iter().take(L::N).enumerate() {
        let m = m as u64;
        cnt.probes += m;
        if m > 1 {
            cnt.weights += m;
        }
        if lane < at.valid {
            if let Some(p) = cnt.profile.as_mut() {
                let tw = ((twobits >> lane) & 1) as u64;
                let levels = m * (1 + tw);
                p.record_n([4 * levels, 3 * levels + m * tw, if m > 1 { m } else { 0 }, m], 1);
            }
        }
    }
    kernel::finish::<L, S>(k, &mut acc, fin);
    L::store(acc, at.out, if kernel::is_grey(S::F) { 1 } else { nch(S::A) });
}
