//! sin and cos of L lanes at once, by a polynomial the compiler
//! vectorises (libm's `sin_cos` is one call per value and a quarter of the
//! scalar run's time).
//!
//! Range reduction: x = k·π/2 + r, |r| ≤ π/4, k the nearest integer to
//! x·2/π (the 1.5·2⁵² trick, whose low mantissa bits are k mod 4), with
//! π/2 in three parts (fdlibm's `pio2_1`, `pio2_2`, `pio2_3`: the first
//! two of 33 bits, so k·pio2_1 and k·pio2_2 are exact for |k| < 2²⁰).
//! Kernels: fdlibm's `__kernel_sin` and `__kernel_cos` minimax
//! polynomials on [−π/4, π/4]. The quadrant's swap and signs are applied
//! with bit masks. Lanes with |x| > [`POLY_RANGE`] (or not finite) are
//! computed by libm instead, so the result is defined everywhere.
//!
//! Accuracy, measured against libm (`tests::agrees_with_libm`, 4·10⁶
//! arguments in [−400, 400] plus the neighbourhoods of k·π/4 there):
//! within 1.2e-16 of libm's value in absolute terms, about one unit of
//! 2⁻⁵³ (see docs/performance.md, "Batched lanes").
//! The result is therefore not libm's bits: the batched right-hand side
//! agrees with the scalar one to rounding, not bit for bit.

// The constants are fdlibm's, digit for digit (each rounds to the f64 it
// names).
#![allow(clippy::excessive_precision)]

use super::lanes::Lanes;

/// Largest |x| (rad) computed by the polynomial; beyond it, libm. Link
/// angles and gait phases ωt + iβ of any plausible run are far inside.
pub const POLY_RANGE: f64 = 1.0e5;

const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// 1.5·2⁵²: adding it rounds to an integer (to nearest, even on ties).
const ROUNDER: f64 = 6_755_399_441_055_744.0;
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// (sin x, cos x) of every lane.
#[inline(always)]
pub fn sin_cos<const L: usize>(x: Lanes<L>) -> (Lanes<L>, Lanes<L>) {
    let x = x.0;
    let mut s_out = [0.0; L];
    let mut c_out = [0.0; L];
    // In range: |x| ≤ POLY_RANGE (false for NaN).
    let inside: [bool; L] = std::array::from_fn(|l| x[l].abs() <= POLY_RANGE);
    let outside = inside.iter().any(|&i| !i);
    for l in 0..L {
        // Lanes outside the range reduce a harmless 0 (libm below).
        let xv = if inside[l] { x[l] } else { 0.0 };
        let t = xv * TWO_OVER_PI + ROUNDER;
        let k = t - ROUNDER;
        let q = t.to_bits();
        let r = ((xv - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
        let z = r * r;
        let sin_r = r + (z * r) * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        let poly = C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))));
        let cos_r = w + (((1.0 - w) - hz) + (z * z) * poly);
        let swap = q & 1 != 0;
        let (s, c) = if swap { (cos_r, sin_r) } else { (sin_r, cos_r) };
        let sin_sign = (q & 2) << 62;
        let cos_sign = (q.wrapping_add(1) & 2) << 62;
        s_out[l] = f64::from_bits(s.to_bits() ^ sin_sign);
        c_out[l] = f64::from_bits(c.to_bits() ^ cos_sign);
    }
    if outside {
        for l in 0..L {
            if !inside[l] {
                (s_out[l], c_out[l]) = x[l].sin_cos();
            }
        }
    }
    (Lanes(s_out), Lanes(c_out))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Largest |poly − libm| over `xs`, for sin and cos.
    fn worst(xs: impl Iterator<Item = f64>) -> (f64, f64, f64) {
        let (mut ws, mut wc, mut at) = (0.0f64, 0.0f64, 0.0);
        let xs: Vec<f64> = xs.collect();
        for chunk in xs.chunks_exact(4) {
            let (s, c) = sin_cos(Lanes([chunk[0], chunk[1], chunk[2], chunk[3]]));
            for l in 0..4 {
                let (es, ec) = chunk[l].sin_cos();
                let (ds, dc) = ((s.0[l] - es).abs(), (c.0[l] - ec).abs());
                if ds.max(dc) > ws.max(wc) {
                    at = chunk[l];
                }
                ws = ws.max(ds);
                wc = wc.max(dc);
            }
        }
        (ws, wc, at)
    }

    /// The polynomial against libm: within one unit of 2⁻⁵³ absolute over
    /// the range the model uses (link angles, gait phases up to ω·t of a
    /// long run) and near every multiple of π/4 (the reduction's and the
    /// quadrant switch's edges), and libm's own values outside the range.
    #[test]
    fn agrees_with_libm() {
        let bound = 1.2e-16;
        let n = 4_000_000;
        let uniform = (0..n).map(|i| -400.0 + 800.0 * (i as f64 + 0.5) / n as f64);
        let (ws, wc, at) = worst(uniform);
        assert!(ws <= bound && wc <= bound, "uniform: {ws:e} {wc:e} at {at}");
        let edges = (-2000i32..2000).flat_map(|k| {
            let c = k as f64 * std::f64::consts::FRAC_PI_4;
            (-50..50).map(move |d| c + d as f64 * 1e-9 + 1e-17 * d as f64)
        });
        let (ws, wc, at) = worst(edges);
        assert!(ws <= bound && wc <= bound, "edges: {ws:e} {wc:e} at {at}");
        let small = (-2000..2000).map(|i| i as f64 * 1e-7);
        let (ws, wc, _) = worst(small);
        assert!(ws <= bound && wc <= bound);
        // Outside the polynomial's range and non-finite: libm exactly.
        let odd = [1e6, -3e7, f64::INFINITY, f64::NAN];
        let (s, c) = sin_cos(Lanes(odd));
        for l in 0..4 {
            let (es, ec) = odd[l].sin_cos();
            assert_eq!(s.0[l].to_bits(), es.to_bits());
            assert_eq!(c.0[l].to_bits(), ec.to_bits());
        }
        // Tiny arguments: sin x = x, cos x = 1 (as libm).
        let (s, c) = sin_cos(Lanes([1e-300, -1e-20, 0.0, -0.0]));
        assert_eq!(s.0, [1e-300, -1e-20, 0.0, -0.0]);
        assert_eq!(c.0, [1.0; 4]);
    }

    /// Sign and quadrant: sin²+cos² = 1 and the signs of every quadrant.
    #[test]
    fn quadrants_and_identity() {
        use std::f64::consts::PI;
        let xs = Lanes([0.3, 0.3 + PI / 2.0, 0.3 + PI, 0.3 - PI / 2.0]);
        let (s, c) = sin_cos(xs);
        let (s0, c0) = (0.3f64.sin(), 0.3f64.cos());
        let expect = [(s0, c0), (c0, -s0), (-s0, -c0), (-c0, s0)];
        for l in 0..4 {
            assert!((s.0[l] - expect[l].0).abs() < 1e-15, "{l}");
            assert!((c.0[l] - expect[l].1).abs() < 1e-15, "{l}");
            assert!((s.0[l] * s.0[l] + c.0[l] * c.0[l] - 1.0).abs() < 4e-16);
        }
    }
}
