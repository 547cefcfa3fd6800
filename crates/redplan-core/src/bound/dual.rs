//! Interval dual numbers: an enclosure of a function's values over a box together with
//! enclosures of its partial derivatives over the same box, for centred (mean-value) forms.
//!
//! For a function F that is continuously differentiable on a box B and a point x0 of B, every
//! F(x) with x in B lies in F(x0) + sum_k dF/dx_k(B) (x_k - x0_k) (the mean-value theorem along
//! the segment from x0 to x, which stays in B). Its excess over the true range shrinks with the
//! square of B's width, where the plain interval evaluation's shrinks only linearly, and on the
//! torque model the difference is large: on the default's boxes of a few cells the plain
//! evaluation of the admissible eta'' is 10 to 20 times wider than the range it encloses
//! (docs/bound.md). The model is written once, generic over [`Scalar`], and evaluated with
//! [`Interval`] (values) or [`Dual`] (values and derivatives by the chain rule, each step in
//! interval arithmetic, so the derivative enclosures are as rigorous as the values).
//!
//! Where the function may not be differentiable over the box (a square root or a reciprocal
//! whose argument reaches 0), the derivative becomes the whole line and the centred form gives
//! nothing: callers intersect it with the plain enclosure.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::interval::Interval;

/// Variables of the derivatives: arc length s, orientation eta, its rate eta'.
pub const VARS: usize = 3;

/// What the model's evaluation needs of a number: the field operations, squares, square roots,
/// sines and cosines, and intersections of the value with known bounds.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
{
    /// An exact constant.
    fn constant(x: f64) -> Self;
    /// The enclosure of the values.
    fn value(self) -> Interval;
    /// x^2.
    fn sqr(self) -> Self;
    /// sqrt of the non-negative part; `None` when the value lies below 0.
    fn sqrt(self) -> Option<Self>;
    /// (sin, cos).
    fn sin_cos(self) -> (Self, Self);
    /// 1 / x.
    fn recip(self) -> Self;
    /// The value intersected with `bound`, known to hold the function's true values (the
    /// derivatives are those of the same function); `None` when the intersection is empty.
    fn within(self, bound: Interval) -> Option<Self>;
    /// The value widened by `r` on both sides (rounding of constants; derivatives unchanged).
    fn inflate(self, r: f64) -> Self;
    /// The value replaced (the derivatives kept).
    fn with_value(self, value: Interval) -> Self;
}

impl Scalar for Interval {
    fn constant(x: f64) -> Self {
        Interval::point(x)
    }
    fn value(self) -> Interval {
        self
    }
    fn sqr(self) -> Self {
        Interval::sqr(self)
    }
    fn sqrt(self) -> Option<Self> {
        Interval::sqrt(self)
    }
    fn sin_cos(self) -> (Self, Self) {
        Interval::sin_cos(self)
    }
    fn recip(self) -> Self {
        Interval::recip(self)
    }
    fn within(self, bound: Interval) -> Option<Self> {
        self.intersect(bound)
    }
    fn inflate(self, r: f64) -> Self {
        Interval::inflate(self, r)
    }
    fn with_value(self, value: Interval) -> Self {
        value
    }
}

/// Values over a box and the partial derivatives over the same box.
#[derive(Debug, Clone, Copy)]
pub struct Dual {
    /// Enclosure of the values.
    pub v: Interval,
    /// Enclosures of d/ds, d/d eta, d/d eta'.
    pub d: [Interval; VARS],
    /// The variables the quantity may depend on (bit k: variable k); the derivatives in the
    /// others are exactly 0 and the operations skip them (most of the model depends on s and
    /// eta alone). Hence a quantity is built by [`Dual::new`], which finds the set, and its
    /// entries are read, never written in place.
    vars: u8,
}

/// Exact zero.
const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };

/// Whether variable `k` is among `vars`.
#[inline]
const fn has(vars: u8, k: usize) -> bool {
    vars & (1 << k) != 0
}

/// The variables with a nonzero entry among `d` (and `h`, by [`UNPAIRED`]).
fn vars_of(d: &[Interval], h: &[Interval]) -> u8 {
    let nonzero = |x: &Interval| x.lo != 0.0 || x.hi != 0.0;
    let mut vars = 0;
    for (k, x) in d.iter().enumerate() {
        if nonzero(x) {
            vars |= 1 << k;
        }
    }
    for (i, x) in h.iter().enumerate() {
        if nonzero(x) {
            let (k, l) = UNPAIRED[i];
            vars |= (1 << k) | (1 << l);
        }
    }
    vars
}

/// The derivative entries of `vars`, by `f`; exact zeros elsewhere.
#[inline]
fn first(vars: u8, f: impl Fn(usize) -> Interval) -> [Interval; VARS] {
    std::array::from_fn(|k| if has(vars, k) { f(k) } else { ZERO })
}

impl Dual {
    /// The variable number `k` over `range`.
    pub fn variable(range: Interval, k: usize) -> Self {
        let mut d = [ZERO; VARS];
        d[k] = Interval::point(1.0);
        Dual {
            v: range,
            d,
            vars: 1 << k,
        }
    }

    /// A quantity of the values `v` with derivatives `d`.
    pub fn new(v: Interval, d: [Interval; VARS]) -> Self {
        Dual {
            v,
            d,
            vars: vars_of(&d, &[]),
        }
    }

    /// A function of the quantity: values `v`, derivatives `f` of its own (the chain rule's
    /// factor applied entry by entry), over the same variables.
    fn derived(self, v: Interval, f: impl Fn(Interval) -> Interval) -> Dual {
        Dual {
            v,
            d: first(self.vars, |k| f(self.d[k])),
            vars: self.vars,
        }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        let vars = self.vars | o.vars;
        Dual {
            v: self.v + o.v,
            d: first(vars, |k| self.d[k] + o.d[k]),
            vars,
        }
    }
}

impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        let vars = self.vars | o.vars;
        Dual {
            v: self.v - o.v,
            d: first(vars, |k| self.d[k] - o.d[k]),
            vars,
        }
    }
}

impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        self.derived(-self.v, |x| -x)
    }
}

impl Mul for Dual {
    type Output = Dual;
    // The product rule.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Dual) -> Dual {
        let vars = self.vars | o.vars;
        Dual {
            v: self.v * o.v,
            d: first(vars, |k| self.d[k] * o.v + self.v * o.d[k]),
            vars,
        }
    }
}

impl Div for Dual {
    type Output = Dual;
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Dual) -> Dual {
        // (f / g)' = (f' - (f / g) g') / g, with f / g enclosed directly (tighter than f * 1/g).
        let q = self.v / o.v;
        let vars = self.vars | o.vars;
        Dual {
            v: q,
            d: first(vars, |k| (self.d[k] - q * o.d[k]) / o.v),
            vars,
        }
    }
}

impl Mul<f64> for Dual {
    type Output = Dual;
    fn mul(self, k: f64) -> Dual {
        self.derived(self.v * k, |x| x * k)
    }
}

impl Scalar for Dual {
    fn constant(x: f64) -> Self {
        Dual {
            v: Interval::point(x),
            d: [ZERO; VARS],
            vars: 0,
        }
    }
    fn value(self) -> Interval {
        self.v
    }
    fn sqr(self) -> Self {
        let twice = self.v * 2.0;
        self.derived(self.v.sqr(), |x| x * twice)
    }
    fn sqrt(self) -> Option<Self> {
        let r = self.v.sqrt()?;
        // Unbounded where the root reaches 0 (recip of an interval holding 0).
        let half_inv = (r * 2.0).recip();
        Some(self.derived(r, |x| x * half_inv))
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.derived(s, |x| x * c), self.derived(c, |x| -(x * s)))
    }
    fn recip(self) -> Self {
        let r = self.v.recip();
        let minus_r2 = -r.sqr();
        self.derived(r, |x| x * minus_r2)
    }
    fn within(self, bound: Interval) -> Option<Self> {
        Some(Dual {
            v: self.v.intersect(bound)?,
            ..self
        })
    }
    fn inflate(self, r: f64) -> Self {
        Dual {
            v: self.v.inflate(r),
            ..self
        }
    }
    fn with_value(self, value: Interval) -> Self {
        Dual { v: value, ..self }
    }
}

/// Index of the second derivative d^2 / dx_k dx_l (k <= l) in [`Dual2::h`].
pub const fn pair(k: usize, l: usize) -> usize {
    let (k, l) = if k <= l { (k, l) } else { (l, k) };
    // (0,0) (0,1) (0,2) (1,1) (1,2) (2,2)
    k * (2 * VARS - k - 1) / 2 + l
}

/// Second derivatives of the [`VARS`] variables (the symmetric pairs).
pub const PAIRS: usize = VARS * (VARS + 1) / 2;

/// Values over a box with the first and second partial derivatives over the same box, for
/// Taylor forms of second order: F(x) in F(x0) + F'(x0) (x - x0) + (x - x0)^T F''(B) (x - x0) / 2
/// (Taylor's theorem with the Lagrange remainder along the segment from x0, which stays in B),
/// whose excess over the true range shrinks with the cube of the box where the centred form's
/// (with first derivatives over the box) shrinks with the square, and whose affine part is
/// exact up to rounding (docs/bound.md, "Affine bounds in the flow").
#[derive(Debug, Clone, Copy)]
pub struct Dual2 {
    /// Enclosure of the values.
    pub v: Interval,
    /// First derivatives.
    pub d: [Interval; VARS],
    /// Second derivatives, indexed by [`pair`].
    pub h: [Interval; PAIRS],
    /// The variables the quantity may depend on, as for [`Dual`].
    vars: u8,
}

/// The second-derivative entries whose both variables are among `vars`, by `f`; exact zeros
/// elsewhere.
#[inline]
fn second(vars: u8, f: impl Fn(usize, usize, usize) -> Interval) -> [Interval; PAIRS] {
    std::array::from_fn(|i| {
        let (k, l) = UNPAIRED[i];
        if has(vars, k) && has(vars, l) {
            f(i, k, l)
        } else {
            ZERO
        }
    })
}

impl Dual2 {
    /// The variable number `k` over `range`.
    pub fn variable(range: Interval, k: usize) -> Self {
        let mut x = Dual2::constant(0.0);
        x.v = range;
        x.d[k] = Interval::point(1.0);
        x.vars = 1 << k;
        x
    }

    /// A quantity of the values `v`, derivatives `d` and second derivatives `h`.
    pub fn new(v: Interval, d: [Interval; VARS], h: [Interval; PAIRS]) -> Self {
        Dual2 {
            v,
            d,
            h,
            vars: vars_of(&d, &h),
        }
    }

    /// phi(self) with phi' and phi'' enclosed over the values.
    fn chain(self, v: Interval, d1: Interval, d2: Interval) -> Dual2 {
        let vars = self.vars;
        Dual2 {
            v,
            d: first(vars, |k| self.d[k] * d1),
            h: second(vars, |i, k, l| d2 * self.d[k] * self.d[l] + d1 * self.h[i]),
            vars,
        }
    }

    /// Each entry of the quantity by `f`.
    fn map(self, f: impl Fn(Interval) -> Interval) -> Dual2 {
        let vars = self.vars;
        Dual2 {
            v: f(self.v),
            d: first(vars, |k| f(self.d[k])),
            h: second(vars, |i, _, _| f(self.h[i])),
            vars,
        }
    }
}

/// The pair (k, l) of every index of [`Dual2::h`] (a table: the products look it up per entry).
const UNPAIRED: [(usize, usize); PAIRS] = {
    let mut table = [(0, 0); PAIRS];
    let mut i = 0;
    while i < PAIRS {
        table[i] = unpair(i);
        i += 1;
    }
    table
};

/// The pair (k, l) of an index of [`Dual2::h`].
const fn unpair(i: usize) -> (usize, usize) {
    let mut k = 0;
    while k < VARS {
        let mut l = k;
        while l < VARS {
            if pair(k, l) == i {
                return (k, l);
            }
            l += 1;
        }
        k += 1;
    }
    (0, 0)
}

impl Add for Dual2 {
    type Output = Dual2;
    fn add(self, o: Dual2) -> Dual2 {
        let vars = self.vars | o.vars;
        Dual2 {
            v: self.v + o.v,
            d: first(vars, |k| self.d[k] + o.d[k]),
            h: second(vars, |i, _, _| self.h[i] + o.h[i]),
            vars,
        }
    }
}

impl Sub for Dual2 {
    type Output = Dual2;
    fn sub(self, o: Dual2) -> Dual2 {
        let vars = self.vars | o.vars;
        Dual2 {
            v: self.v - o.v,
            d: first(vars, |k| self.d[k] - o.d[k]),
            h: second(vars, |i, _, _| self.h[i] - o.h[i]),
            vars,
        }
    }
}

impl Neg for Dual2 {
    type Output = Dual2;
    fn neg(self) -> Dual2 {
        self.map(|x| -x)
    }
}

impl Mul for Dual2 {
    type Output = Dual2;
    // The product rule, twice.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Dual2) -> Dual2 {
        let vars = self.vars | o.vars;
        Dual2 {
            v: self.v * o.v,
            d: first(vars, |k| self.d[k] * o.v + self.v * o.d[k]),
            h: second(vars, |i, k, l| {
                self.h[i] * o.v + self.d[k] * o.d[l] + self.d[l] * o.d[k] + self.v * o.h[i]
            }),
            vars,
        }
    }
}

impl Div for Dual2 {
    type Output = Dual2;
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Dual2) -> Dual2 {
        // q = f / g from f = q g: q' = (f' - q g') / g, q'' = (f'' - q'_k g'_l - q'_l g'_k - q g'') / g.
        let q = self.v / o.v;
        let vars = self.vars | o.vars;
        let d = first(vars, |k| (self.d[k] - q * o.d[k]) / o.v);
        Dual2 {
            v: q,
            d,
            h: second(vars, |i, k, l| {
                (self.h[i] - d[k] * o.d[l] - d[l] * o.d[k] - q * o.h[i]) / o.v
            }),
            vars,
        }
    }
}

impl Mul<f64> for Dual2 {
    type Output = Dual2;
    fn mul(self, k: f64) -> Dual2 {
        self.map(|x| x * k)
    }
}

impl Scalar for Dual2 {
    fn constant(x: f64) -> Self {
        Dual2 {
            v: Interval::point(x),
            d: [ZERO; VARS],
            h: [ZERO; PAIRS],
            vars: 0,
        }
    }
    fn value(self) -> Interval {
        self.v
    }
    fn sqr(self) -> Self {
        self.chain(self.v.sqr(), self.v * 2.0, Interval::point(2.0))
    }
    fn sqrt(self) -> Option<Self> {
        let r = self.v.sqrt()?;
        // Unbounded where the root reaches 0.
        let half_inv = (r * 2.0).recip();
        let second = -(half_inv.sqr() * half_inv * 2.0);
        Some(self.chain(r, half_inv, second))
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.chain(s, c, -s), self.chain(c, -s, -c))
    }
    fn recip(self) -> Self {
        let r = self.v.recip();
        let r2 = r.sqr();
        self.chain(r, -r2, r2 * r * 2.0)
    }
    fn within(self, bound: Interval) -> Option<Self> {
        Some(Dual2 {
            v: self.v.intersect(bound)?,
            ..self
        })
    }
    fn inflate(self, r: f64) -> Self {
        Dual2 {
            v: self.v.inflate(r),
            ..self
        }
    }
    fn with_value(self, value: Interval) -> Self {
        Dual2 { v: value, ..self }
    }
}

/// The second-order Taylor form of a function over a box, as an affine function plus a constant
/// interval: F(x) in `value` + sum_k `slope[k]` (x_k - x0_k) for every x of the box, with
/// `at_centre` the function and its first derivatives enclosed at the point x0 and `over_box` its
/// second derivatives over the box; `offsets` is the box minus x0. The remainder
/// (x - x0)^T F''(B) (x - x0) / 2 is enclosed over the offsets and added to the value.
pub fn taylor(at_centre: Dual, over_box: &Dual2, offsets: [Interval; VARS]) -> (Interval, [Interval; VARS]) {
    let mut rest = Interval::point(0.0);
    for k in 0..VARS {
        for l in k..VARS {
            let w = if k == l { 0.5 } else { 1.0 };
            let term = if k == l {
                offsets[k].sqr()
            } else {
                offsets[k] * offsets[l]
            };
            rest = rest + over_box.h[pair(k, l)] * term * w;
        }
    }
    (at_centre.v + rest, at_centre.d)
}

/// The centred form of a function over a box: F(x0) (`at_centre`, enclosed at the point) plus
/// its derivatives over the box (`over_box`) times the box's offsets from x0 (`offsets`, the box
/// minus x0), intersected with the plain enclosure (`over_box`'s value). Both hold every value
/// of the box, so their intersection is not empty in exact arithmetic; should rounding make it
/// so, the plain enclosure is returned.
pub fn centred(at_centre: Interval, over_box: Dual, offsets: [Interval; VARS]) -> Interval {
    let f = over_box
        .d
        .iter()
        .zip(offsets)
        .fold(at_centre, |f, (&d, offset)| f + d * offset);
    f.intersect(over_box.v).unwrap_or(over_box.v)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::bound::testing::lcg;

    /// A composite of every operation, as f64 and as Dual.
    fn f_point(x: [f64; 3]) -> f64 {
        let (s, c) = x[1].sin_cos();
        let r = (1.5 + s * x[0]).sqrt();
        (r * c + x[2] * x[2]) / (2.0 + x[0] * x[0]) - 1.0 / (3.0 + c) * x[2]
    }

    fn f_dual<S: Scalar>(x: [S; 3]) -> S {
        let (s, c) = x[1].sin_cos();
        let r = (S::constant(1.5) + s * x[0]).sqrt().unwrap();
        (r * c + x[2].sqr()) / (S::constant(2.0) + x[0].sqr()) - (S::constant(3.0) + c).recip() * x[2]
    }

    /// A quantity that does not depend on a variable has exactly zero derivatives in it, first
    /// and second, through every operation (the operations skip those entries); its other
    /// entries hold those of the same function with the variable present but not acting.
    #[test]
    fn derivatives_in_variables_a_quantity_does_not_depend_on_are_exactly_zero() {
        let zero = |x: Interval| x.lo == 0.0 && x.hi == 0.0;
        let mut st = 3;
        for _ in 0..200 {
            let c: [f64; 3] = std::array::from_fn(|_| -1.0 + 2.0 * lcg(&mut st));
            let boxes: [Interval; 3] =
                std::array::from_fn(|k| Interval::new(c[k], c[k] + 0.05 * lcg(&mut st)));
            let x2: [Dual2; 3] = std::array::from_fn(|k| Dual2::variable(boxes[k], k));
            let x1: [Dual; 3] = std::array::from_fn(|k| Dual::variable(boxes[k], k));
            // f of (x0, x1) alone: x2 enters only through x2 - x2.
            let free2 = f_dual([x2[0], x2[1], x2[2] - x2[2]]);
            let two = f_dual([x2[0], x2[1], Dual2::constant(0.0)]);
            assert!(
                zero(two.d[2]) && (0..3).all(|k| zero(two.h[pair(k, 2)])),
                "{two:?}"
            );
            let one = f_dual([x1[0], x1[1], Dual::constant(0.0)]);
            assert!(zero(one.d[2]), "{one:?}");
            // The entries it does depend on are those of the full evaluation (the subtraction
            // x2 - x2 only widens them).
            for k in 0..2 {
                assert!(free2.d[k].contains(two.d[k].lo) && free2.d[k].contains(two.d[k].hi));
                assert!(!zero(two.d[k]));
            }
            let all = f_dual(x2);
            assert!(!zero(all.d[2]) && !zero(all.h[pair(2, 2)]));
        }
    }

    /// The derivative enclosures hold finite differences of the point function, and the centred
    /// form holds the function at random points of random boxes (and is tighter than the plain
    /// enclosure on small boxes).
    #[test]
    fn derivatives_and_centred_forms_hold_the_function() {
        let mut st = 5;
        let mut tighter = 0;
        for _ in 0..2000 {
            let c: [f64; 3] = std::array::from_fn(|_| -1.0 + 2.0 * lcg(&mut st));
            let w: [f64; 3] = std::array::from_fn(|_| 0.05 * lcg(&mut st));
            let boxes: [Interval; 3] = std::array::from_fn(|k| Interval::new(c[k] - w[k], c[k] + w[k]));
            let over = f_dual(std::array::from_fn(|k| Dual::variable(boxes[k], k)));
            let at = f_dual::<Interval>(c.map(Interval::point));
            let offsets: [Interval; 3] = std::array::from_fn(|k| boxes[k] - c[k]);
            let range = centred(at, over, offsets);
            if range.width() < over.v.width() {
                tighter += 1;
            }
            for _ in 0..20 {
                let x: [f64; 3] = std::array::from_fn(|k| boxes[k].lo + boxes[k].width() * lcg(&mut st));
                assert!(
                    range.contains(f_point(x)),
                    "{x:?}: {} outside {range:?}",
                    f_point(x)
                );
                for k in 0..3 {
                    let hstep = 1e-6;
                    let (mut a, mut b) = (x, x);
                    a[k] -= hstep;
                    b[k] += hstep;
                    if !(boxes[k].contains(a[k]) && boxes[k].contains(b[k])) {
                        continue;
                    }
                    let fd = (f_point(b) - f_point(a)) / (2.0 * hstep);
                    assert!(
                        over.d[k].inflate(1e-6 * (1.0 + fd.abs())).contains(fd),
                        "d{k} at {x:?}: {fd} outside {:?}",
                        over.d[k]
                    );
                }
            }
        }
        println!("the centred form was tighter on {tighter} of 2000 boxes");
        assert!(
            tighter > 1000,
            "the centred form was tighter on only {tighter} of 2000 boxes"
        );
    }

    /// The second-derivative enclosures hold central second differences of the point function,
    /// the first derivatives at a point hold its first differences, and the Taylor form (value
    /// and slope at the centre, remainder over the box) holds the function at random points of
    /// random boxes, and is tighter than the centred form on small boxes.
    #[test]
    fn second_derivatives_and_taylor_forms_hold_the_function() {
        let mut st = 11;
        let mut tighter = 0;
        for _ in 0..2000 {
            let c: [f64; 3] = std::array::from_fn(|_| -1.0 + 2.0 * lcg(&mut st));
            let w: [f64; 3] = std::array::from_fn(|_| 0.02 * lcg(&mut st));
            let boxes: [Interval; 3] = std::array::from_fn(|k| Interval::new(c[k] - w[k], c[k] + w[k]));
            let over = f_dual(std::array::from_fn(|k| Dual2::variable(boxes[k], k)));
            let over1 = f_dual(std::array::from_fn(|k| Dual::variable(boxes[k], k)));
            let at = f_dual(std::array::from_fn(|k| Dual::variable(Interval::point(c[k]), k)));
            let offsets: [Interval; 3] = std::array::from_fn(|k| boxes[k] - c[k]);
            let (value, slope) = taylor(at, &over, offsets);
            let range = slope.iter().zip(offsets).fold(value, |f, (&d, o)| f + d * o);
            if range.width() < centred(at.v, over1, offsets).width() {
                tighter += 1;
            }
            let step = 1e-4;
            for k in 0..3 {
                let (mut a, mut b) = (c, c);
                a[k] -= 1e-6;
                b[k] += 1e-6;
                let fd = (f_point(b) - f_point(a)) / 2e-6;
                assert!(
                    slope[k].inflate(1e-6 * (1.0 + fd.abs())).contains(fd),
                    "d{k}: {fd} outside {:?}",
                    slope[k]
                );
            }
            for _ in 0..10 {
                let x: [f64; 3] = std::array::from_fn(|k| boxes[k].lo + boxes[k].width() * lcg(&mut st));
                // The affine form with its remainder: F(x) in value + slope (x - c).
                let affine = slope
                    .iter()
                    .enumerate()
                    .fold(value, |f, (k, &d)| f + d * (Interval::point(x[k]) - c[k]));
                assert!(
                    affine.contains(f_point(x)),
                    "{x:?}: {} outside {affine:?}",
                    f_point(x)
                );
                for k in 0..3 {
                    for l in k..3 {
                        let shifted = |dk: f64, dl: f64| {
                            let mut y = x;
                            y[k] += dk;
                            y[l] += dl;
                            y
                        };
                        if [
                            shifted(step, step),
                            shifted(-step, -step),
                            shifted(step, -step),
                            shifted(-step, step),
                        ]
                        .iter()
                        .any(|y| (0..3).any(|m| !boxes[m].contains(y[m])))
                        {
                            continue;
                        }
                        let fd = (f_point(shifted(step, step))
                            - f_point(shifted(step, -step))
                            - f_point(shifted(-step, step))
                            + f_point(shifted(-step, -step)))
                            / (4.0 * step * step);
                        assert!(
                            over.h[pair(k, l)].inflate(1e-4 * (1.0 + fd.abs())).contains(fd),
                            "d{k}d{l} at {x:?}: {fd} outside {:?}",
                            over.h[pair(k, l)]
                        );
                    }
                }
            }
        }
        println!("the Taylor form was tighter on {tighter} of 2000 boxes");
        assert!(
            tighter > 1000,
            "the Taylor form was tighter on only {tighter} of 2000 boxes"
        );
    }

    /// A square root whose argument reaches 0 has no derivative bound: the centred form falls back
    /// to the plain enclosure.
    #[test]
    fn a_root_reaching_zero_gives_the_plain_enclosure() {
        let x = Dual::variable(Interval::new(0.0, 0.01), 0);
        let r = x.sqrt().unwrap();
        assert!(!r.d[0].is_bounded());
        let at = Interval::point(0.005).sqrt().unwrap();
        let offsets = [
            Interval::new(-0.005, 0.005),
            Interval::point(0.0),
            Interval::point(0.0),
        ];
        let range = centred(at, r, offsets);
        assert!(range.contains(0.0) && range.contains(0.1));
    }
}
