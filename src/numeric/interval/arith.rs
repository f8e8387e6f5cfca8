//! Field operations on intervals. Each result encloses `{x op y : x in a, y in b}`.
//! Sound under rounding (see [`crate::numeric::rounding`]).

use super::{DivByZero, Interval};
use crate::numeric::rounding::{add_down, add_up, div_down, div_up, mul_down, mul_up, sub_down, sub_up};
use std::ops::{Add, Mul, Neg, Sub};

impl Add for Interval {
    type Output = Interval;
    /// Encloses `x + y` for all `x in self`, `y in rhs`. Sound under rounding.
    fn add(self, rhs: Interval) -> Interval {
        Interval::from_bounds(add_down(self.lo, rhs.lo), add_up(self.hi, rhs.hi))
    }
}

impl Sub for Interval {
    type Output = Interval;
    /// Encloses `x - y` for all `x in self`, `y in rhs`. Sound under rounding.
    fn sub(self, rhs: Interval) -> Interval {
        Interval::from_bounds(sub_down(self.lo, rhs.hi), sub_up(self.hi, rhs.lo))
    }
}

impl Neg for Interval {
    type Output = Interval;
    /// Exactly `{-x : x in self}`.
    fn neg(self) -> Interval {
        Interval { lo: -self.hi, hi: -self.lo }
    }
}

impl Mul for Interval {
    type Output = Interval;
    /// Encloses `x * y` for all `x in self`, `y in rhs` (`0 * inf` counts as 0). Sound
    /// under rounding.
    fn mul(self, rhs: Interval) -> Interval {
        let (a, b, c, d) = (self.lo, self.hi, rhs.lo, rhs.hi);
        // fast paths (same result as the general case, fewer directed products)
        if a == b && a.is_finite() {
            return if a >= 0.0 {
                Interval::from_bounds(mul_down(a, c), mul_up(a, d))
            } else {
                Interval::from_bounds(mul_down(a, d), mul_up(a, c))
            };
        }
        if c == d && c.is_finite() {
            return rhs * self;
        }
        if a >= 0.0 && c >= 0.0 {
            return Interval::from_bounds(mul_down(a, c), mul_up(b, d));
        }
        let lo = mul_down(a, c).min(mul_down(a, d)).min(mul_down(b, c)).min(mul_down(b, d));
        let hi = mul_up(a, c).max(mul_up(a, d)).max(mul_up(b, c)).max(mul_up(b, d));
        Interval::from_bounds(lo, hi)
    }
}

impl Add<f64> for Interval {
    type Output = Interval;
    /// Encloses `x + c` for `x in self`. Sound under rounding.
    fn add(self, c: f64) -> Interval {
        self + Interval::point(c)
    }
}

impl Mul<f64> for Interval {
    type Output = Interval;
    /// Encloses `x * c` for `x in self`. Sound under rounding.
    fn mul(self, c: f64) -> Interval {
        self * Interval::point(c)
    }
}

impl Interval {
    /// Encloses `x / y` for all `x in self`, `y in rhs`; [`DivByZero`] when `0 in rhs`.
    /// Sound under rounding.
    pub fn checked_div(self, rhs: Interval) -> Result<Interval, DivByZero> {
        if rhs.contains_zero() {
            return Err(DivByZero);
        }
        let (a, b, c, d) = (self.lo, self.hi, rhs.lo, rhs.hi);
        let lo = div_down(a, c).min(div_down(a, d)).min(div_down(b, c)).min(div_down(b, d));
        let hi = div_up(a, c).max(div_up(a, d)).max(div_up(b, c)).max(div_up(b, d));
        Ok(Interval::from_bounds(lo, hi))
    }

    /// Encloses `1 / y` for `y in self`; [`DivByZero`] when `0 in self`. Sound under
    /// rounding.
    pub fn recip(self) -> Result<Interval, DivByZero> {
        Interval::ONE.checked_div(self)
    }

    /// Encloses `x * x` for `x in self` (tighter than `self * self` when `0 in self`).
    /// Sound under rounding.
    pub fn sqr(self) -> Interval {
        let m = self.abs();
        Interval::from_bounds(mul_down(m.lo, m.lo), mul_up(m.hi, m.hi))
    }
}
