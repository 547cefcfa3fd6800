//! Closed intervals of reals with outward rounding.
//!
//! Every operation returns an interval that contains the exact result of the operation applied
//! to any reals of its operands. Sums, products and quotients are rounded outwards by one ulp on
//! each side (IEEE 754 rounds to nearest, so the exact result lies within half an ulp of the
//! computed one); `sqrt` likewise; `sin` and `cos` come from the platform's libm, which is not
//! correctly rounded, so their results are widened by [`TRIG_SLACK`] in absolute terms (far more
//! than any libm's error on arguments of the size used here, |x| < 100).
//!
//! An interval may be unbounded (an infinite end) but never holds NaN: operations whose result
//! is undefined (inf - inf, 0 * inf) return the whole real line.

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Absolute widening of `sin` and `cos` results.
pub const TRIG_SLACK: f64 = 1e-14;

/// A closed interval [lo, hi] with lo <= hi (both may be infinite).
#[derive(Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl fmt::Debug for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{:e}, {:e}]", self.lo, self.hi)
    }
}

/// The next float above x (x itself for infinities and NaN, where `f64::next_up` takes -inf to
/// the lowest finite float).
#[inline]
pub fn next_up(x: f64) -> f64 {
    if x.is_finite() && x != 0.0 {
        // One ulp away from 0 for x > 0, towards it for x < 0: the bits' step is the sign's
        // (+1 or -1, without a branch on the sign, which the ends of intervals make unpredictable).
        let bits = x.to_bits() as i64;
        f64::from_bits(bits.wrapping_add((bits >> 63) | 1) as u64)
    } else if x == 0.0 {
        f64::from_bits(1)
    } else {
        x
    }
}

/// The next float below x.
#[inline]
pub fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

#[inline]
fn down(x: f64) -> f64 {
    next_down(x)
}

#[inline]
fn up(x: f64) -> f64 {
    next_up(x)
}

impl Interval {
    /// The whole real line.
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// [lo, hi]; the ends are swapped when given in the wrong order, and NaN gives the whole line.
    pub fn new(lo: f64, hi: f64) -> Self {
        if lo.is_nan() || hi.is_nan() {
            Self::ENTIRE
        } else if lo <= hi {
            Interval { lo, hi }
        } else {
            Interval { lo: hi, hi: lo }
        }
    }

    /// The single point x (exact).
    pub fn point(x: f64) -> Self {
        Self::new(x, x)
    }

    /// x +- r (r >= 0), rounded outwards.
    pub fn around(x: f64, r: f64) -> Self {
        Self::new(down(x - r), up(x + r))
    }

    /// Midpoint (finite intervals).
    pub fn mid(self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    /// hi - lo.
    pub fn width(self) -> f64 {
        self.hi - self.lo
    }

    /// True when both ends are finite.
    pub fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// True when x lies in the interval.
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// True when `other` lies inside this interval's interior (both bounded).
    pub fn contains_strictly(self, other: Interval) -> bool {
        self.is_bounded() && other.is_bounded() && self.lo < other.lo && other.hi < self.hi
    }

    /// The intersection, `None` when empty.
    pub fn intersect(self, other: Interval) -> Option<Interval> {
        let lo = greater(other.lo, self.lo);
        let hi = lesser(other.hi, self.hi);
        (lo <= hi).then_some(Interval { lo, hi })
    }

    /// The smallest interval holding both.
    pub fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: lesser(other.lo, self.lo),
            hi: greater(other.hi, self.hi),
        }
    }

    /// Widened by `r` on both sides.
    pub fn inflate(self, r: f64) -> Interval {
        Interval::new(down(self.lo - r), up(self.hi + r))
    }

    /// x^2 (tighter than x * x).
    pub fn sqr(self) -> Interval {
        let (a, b) = (self.lo * self.lo, self.hi * self.hi);
        if self.lo >= 0.0 {
            Interval::new(down(a), up(b))
        } else if self.hi <= 0.0 {
            Interval::new(down(b), up(a))
        } else {
            Interval::new(0.0, up(a.max(b)))
        }
    }

    /// sqrt of the non-negative part; `None` when the interval lies below 0.
    pub fn sqrt(self) -> Option<Interval> {
        if self.hi < 0.0 {
            return None;
        }
        let lo = self.lo.max(0.0);
        Some(Interval::new(down(lo.sqrt()).max(0.0), up(self.hi.sqrt())))
    }

    /// (sin, cos) of the interval.
    pub fn sin_cos(self) -> (Interval, Interval) {
        (self.sin(), self.cos())
    }

    /// cos over the interval.
    pub fn cos(self) -> Interval {
        if !self.is_bounded() || self.width() >= 6.2 {
            return Interval::new(-1.0, 1.0);
        }
        let (ca, cb) = (self.lo.cos(), self.hi.cos());
        let mut lo = ca.min(cb);
        let mut hi = ca.max(cb);
        // Extremes at multiples of pi inside the interval: cos = 1 at even, -1 at odd multiples.
        // The test is made generous by a margin so that rounding of k pi cannot hide one.
        let margin = 1e-9;
        let k0 = ((self.lo - margin) / std::f64::consts::PI).ceil() as i64;
        let k1 = ((self.hi + margin) / std::f64::consts::PI).floor() as i64;
        for k in k0..=k1 {
            if k.rem_euclid(2) == 0 {
                hi = 1.0;
            } else {
                lo = -1.0;
            }
        }
        Interval::new((lo - TRIG_SLACK).max(-1.0), (hi + TRIG_SLACK).min(1.0))
    }

    /// sin over the interval.
    pub fn sin(self) -> Interval {
        // sin x = cos(x - pi/2); the shift is rounded outwards.
        let h = std::f64::consts::FRAC_PI_2;
        let shifted = Interval::new(down(self.lo - h), up(self.hi - h));
        let c = shifted.cos();
        // The shift's rounding (and pi/2's own) moves the argument by far less than the margin
        // already in TRIG_SLACK... but widen once more to be safe.
        c.inflate(TRIG_SLACK)
            .intersect(Interval::new(-1.0, 1.0))
            .unwrap_or(Interval::new(-1.0, 1.0))
    }

    /// 1 / x; the whole line when x contains 0.
    pub fn recip(self) -> Interval {
        if self.lo > 0.0 || self.hi < 0.0 {
            Interval::new(down(1.0 / self.hi), up(1.0 / self.lo))
        } else {
            Self::ENTIRE
        }
    }

    /// Scaled by an exact constant.
    pub fn scale(self, k: f64) -> Interval {
        self * Interval::point(k)
    }
}

/// The interval of four products (or quotients) of the ends, rounded outwards; the whole line
/// when one is undefined (0 * inf: an end is unbounded and the other operand touches 0).
#[inline]
fn extremes(a: f64, b: f64, c: f64, d: f64) -> Interval {
    // The sum is NaN when one is or when infinities of both signs meet: the whole line is their
    // hull (or holds it, after a finite overflow), so one test covers both.
    if (a + b + c + d).is_nan() {
        return Interval::ENTIRE;
    }
    Interval {
        lo: down(lesser(lesser(a, b), lesser(c, d))),
        hi: up(greater(greater(a, b), greater(c, d))),
    }
}

/// The smaller of two floats that are not NaN (no interval end is): a plain comparison, where
/// `f64::min` pays for handling NaN (a fair part of the bound's time goes to these).
#[inline]
fn lesser(x: f64, y: f64) -> f64 {
    if x < y { x } else { y }
}

/// The greater of two floats that are not NaN, as [`lesser`].
#[inline]
fn greater(x: f64, y: f64) -> f64 {
    if x > y { x } else { y }
}

impl Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        Interval::new(down(self.lo + o.lo), up(self.hi + o.hi))
    }
}

impl Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        Interval::new(down(self.lo - o.hi), up(self.hi - o.lo))
    }
}

impl Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        extremes(self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
    }
}

impl Div for Interval {
    type Output = Interval;
    fn div(self, o: Interval) -> Interval {
        if o.lo > 0.0 || o.hi < 0.0 {
            extremes(self.lo / o.lo, self.lo / o.hi, self.hi / o.lo, self.hi / o.hi)
        } else {
            Self::ENTIRE
        }
    }
}

impl Add<f64> for Interval {
    type Output = Interval;
    fn add(self, o: f64) -> Interval {
        self + Interval::point(o)
    }
}

impl Sub<f64> for Interval {
    type Output = Interval;
    fn sub(self, o: f64) -> Interval {
        self - Interval::point(o)
    }
}

impl Mul<f64> for Interval {
    type Output = Interval;
    fn mul(self, o: f64) -> Interval {
        // The product by the point [o, o], with two products instead of four.
        let (a, b) = (self.lo * o, self.hi * o);
        if a.is_nan() || b.is_nan() {
            return Self::ENTIRE;
        }
        if o >= 0.0 {
            Interval {
                lo: down(a),
                hi: up(b),
            }
        } else {
            Interval {
                lo: down(b),
                hi: up(a),
            }
        }
    }
}

/// The upper end of `a + b` for intervals with upper ends `a` and `b`, as `Add` rounds it (the
/// whole line's, +inf, when undefined): for the callers that need no lower end.
#[inline]
pub fn upper_sum(a: f64, b: f64) -> f64 {
    let x = a + b;
    if x.is_nan() { f64::INFINITY } else { up(x) }
}

/// The upper end of `x * k`, as `Mul<f64>` rounds it (+inf when undefined).
#[inline]
pub fn upper_times(x: Interval, k: f64) -> f64 {
    let (a, b) = (x.lo * k, x.hi * k);
    if a.is_nan() || b.is_nan() {
        f64::INFINITY
    } else {
        up(a.max(b))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::bound::testing::lcg;

    /// A deterministic pseudo-random sequence (no dependency needed).
    fn random_interval(st: &mut u64, scale: f64) -> Interval {
        let a = (lcg(st) - 0.5) * scale;
        let b = a + lcg(st) * scale * 0.3;
        Interval::new(a, b)
    }

    fn sample(st: &mut u64, x: Interval) -> f64 {
        x.lo + lcg(st) * (x.hi - x.lo)
    }

    /// The upper-end shortcuts give the upper ends of the full operations, bit for bit.
    #[test]
    fn the_upper_ends_alone_are_those_of_the_full_operations() {
        let mut st = 5;
        for _ in 0..20_000 {
            let (x, y) = (random_interval(&mut st, 10.0), random_interval(&mut st, 1e3));
            let k = (lcg(&mut st) - 0.5) * 1e2;
            assert_eq!(upper_sum(x.hi, y.hi).to_bits(), (x + y).hi.to_bits());
            assert_eq!(upper_times(x, k).to_bits(), (x * k).hi.to_bits());
            assert_eq!(upper_times(x, k).to_bits(), (x * Interval::point(k)).hi.to_bits());
        }
        let whole = Interval::ENTIRE;
        assert_eq!(upper_times(whole, 0.0), f64::INFINITY);
        assert_eq!(upper_sum(f64::INFINITY, f64::NEG_INFINITY), f64::INFINITY);
    }

    #[test]
    fn every_operation_contains_the_pointwise_results() {
        let mut st = 7;
        for _ in 0..20_000 {
            let x = random_interval(&mut st, 20.0);
            let y = random_interval(&mut st, 20.0);
            let (a, b) = (sample(&mut st, x), sample(&mut st, y));
            assert!((x + y).contains(a + b));
            assert!((x - y).contains(a - b));
            assert!((x * y).contains(a * b));
            assert!((x / y).contains(a / b) || !(a / b).is_finite());
            assert!(x.sqr().contains(a * a));
            assert!(x.sin().contains(a.sin()), "sin {x:?} at {a}");
            assert!(x.cos().contains(a.cos()), "cos {x:?} at {a}");
            if a >= 0.0 {
                assert!(x.sqrt().unwrap().contains(a.sqrt()));
            }
            assert!(y.recip().contains(1.0 / b) || b == 0.0);
        }
    }

    #[test]
    fn trigonometric_extremes_inside_the_interval_are_reached() {
        let c = Interval::new(-0.1, 0.1).cos();
        assert_eq!(c.hi, 1.0);
        let c = Interval::new(3.0, 3.3).cos();
        assert_eq!(c.lo, -1.0);
        let s = Interval::new(1.5, 1.6).sin();
        assert_eq!(s.hi, 1.0);
        let s = Interval::new(-1.6, -1.5).sin();
        assert_eq!(s.lo, -1.0);
        // Without an extreme inside, the result hugs the end values.
        let c = Interval::new(0.5, 0.6).cos();
        assert!((c.hi - 0.5f64.cos()).abs() < 1e-13 && (c.lo - 0.6f64.cos()).abs() < 1e-13);
    }

    #[test]
    fn next_up_and_down_step_one_float() {
        for x in [1.0, -1.0, 0.0, 1e-300, -3.5e10, f64::MIN_POSITIVE] {
            assert!(next_up(x) > x && next_down(x) < x);
            assert_eq!(next_down(next_up(x)), if x == 0.0 { 0.0 } else { x });
        }
        assert_eq!(next_up(f64::INFINITY), f64::INFINITY);
        assert_eq!(next_up(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert!(next_up(f64::NAN).is_nan());
        // The branch-free step agrees with the standard library's on every finite float kind.
        let tiny = f64::from_bits(1);
        for x in [
            1.0,
            -1.0,
            0.0,
            -0.0,
            tiny,
            -tiny,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            0.1,
            -7e-310,
        ] {
            assert_eq!(next_up(x).to_bits(), x.next_up().to_bits(), "{x:e}");
            assert_eq!(next_down(x).to_bits(), x.next_down().to_bits(), "{x:e}");
        }
    }

    #[test]
    fn division_by_an_interval_holding_zero_is_unbounded() {
        let q = Interval::new(1.0, 2.0) / Interval::new(-1.0, 1.0);
        assert!(!q.is_bounded());
        let p = Interval::ENTIRE * Interval::point(0.0);
        assert!(!p.is_bounded());
        assert!(!p.lo.is_nan() && !p.hi.is_nan());
    }
}
