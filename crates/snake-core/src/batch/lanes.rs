//! The number type the physics is written over once: [`f64`] for the
//! scalar path, [`Lanes`] (L independent f64 lanes, one per case) for the
//! batched right-hand side.
//!
//! [`Real`] has only the operations IEEE 754 rounds exactly (+, −, ×, ÷,
//! negation) plus constants, so code generic over it performs, lane by
//! lane, the very operations of its `f64` instance in the same order: the
//! scalar path is the instance of width 1 and keeps its bits, and each
//! lane of a [`Lanes`] instance gives the bits the scalar code gives on
//! that lane's inputs. (Rust never contracts `a * b + c` into a fused
//! multiply–add, so no instance rounds differently.)

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real number or L lanes of them: what the banded elimination, the
/// chain walk, the viscous friction force, the PD law and the serpenoid
/// references are written over.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The constant `v` (in every lane).
    fn splat(v: f64) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
}

/// L f64 lanes, combined lane by lane (the loops auto-vectorise into one
/// packed instruction per operation at L = 4 with AVX2, 8 with AVX-512F).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const L: usize>(pub [f64; L]);

impl<const L: usize> Lanes<L> {
    /// Lane `l` is `f(l)`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(std::array::from_fn(f))
    }

    /// `self` where `mask` is set, `other` elsewhere.
    #[inline(always)]
    pub fn select(self, mask: &[bool; L], other: Self) -> Self {
        let mut out = other.0;
        for l in 0..L {
            if mask[l] {
                out[l] = self.0[l];
            }
        }
        Lanes(out)
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const L: usize> $trait for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                let mut out = self.0;
                for l in 0..L {
                    out[l] $op rhs.0[l];
                }
                Lanes(out)
            }
        }
    };
}

lane_op!(Add, add, +=);
lane_op!(Sub, sub, -=);
lane_op!(Mul, mul, *=);
lane_op!(Div, div, /=);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut out = self.0;
        for v in &mut out {
            *v = -*v;
        }
        Lanes(out)
    }
}

impl<const L: usize> Real for Lanes<L> {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; L])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The generic expression on lanes gives, lane by lane, the bits of
    /// the same expression on f64 (including signed zeros and a NaN lane).
    #[test]
    fn lanes_round_as_f64_lane_by_lane() {
        fn expr<T: Real>(a: T, b: T, c: T) -> T {
            -(a * b + c) / (T::splat(2.0) * c - a) + b
        }
        let a = Lanes([1.5, -0.0, 3.0e300, f64::NAN]);
        let b = Lanes([0.1, 2.0, 1e-310, 1.0]);
        let c = Lanes([-7.25, 0.0, 2.0, 0.5]);
        let v = expr(a, b, c);
        for l in 0..4 {
            let s = expr(a.0[l], b.0[l], c.0[l]);
            assert_eq!(v.0[l].to_bits(), s.to_bits(), "lane {l}");
        }
        let m = [true, false, true, false];
        assert_eq!(a.select(&m, c).0[1], c.0[1]);
        assert_eq!(a.select(&m, c).0[2], a.0[2]);
    }
}
