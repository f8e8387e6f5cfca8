//! Integer powers.

use super::{DivByZero, Interval};
use crate::numeric::rounding::{mul_down, mul_up};

/// Bounds of `a^n` for `a >= 0` by repeated squaring with directed rounding (monotone
/// in each factor for non-negative factors, so rounding each product in one direction
/// bounds the exact power).
fn pow_nonneg(a: f64, n: u32, up: bool) -> f64 {
    let mut result = 1.0;
    let mut base = a;
    let mut e = n;
    while e > 0 {
        if e & 1 == 1 {
            result = if up { mul_up(result, base) } else { mul_down(result, base) };
        }
        e >>= 1;
        if e > 0 {
            base = if up { mul_up(base, base) } else { mul_down(base, base) };
        }
    }
    result
}

impl Interval {
    /// Encloses `x^n` for `x in self`, `n >= 0` (`x^0 = 1`). Sound under rounding.
    pub fn powi_nonneg(self, n: u32) -> Interval {
        if n == 0 {
            return Interval::ONE;
        }
        if n.is_multiple_of(2) {
            let m = self.abs();
            Interval::from_bounds(pow_nonneg(m.lo, n, false), pow_nonneg(m.hi, n, true))
        } else {
            let lo = if self.lo >= 0.0 { pow_nonneg(self.lo, n, false) } else { -pow_nonneg(-self.lo, n, true) };
            let hi = if self.hi >= 0.0 { pow_nonneg(self.hi, n, true) } else { -pow_nonneg(-self.hi, n, false) };
            Interval::from_bounds(lo, hi)
        }
    }

    /// Encloses `x^n` for `x in self`; [`DivByZero`] for `n < 0` when `0 in self`.
    /// Sound under rounding.
    pub fn powi(self, n: i32) -> Result<Interval, DivByZero> {
        if n >= 0 { Ok(self.powi_nonneg(n.unsigned_abs())) } else { self.powi_nonneg(n.unsigned_abs()).recip() }
    }
}
