//! Monotone elementary functions over intervals: the image of `[lo, hi]` is bounded by
//! the enclosures at the endpoints.

use super::elementary::{exp_point, ln_point, sqrt_point, tanh_point};
use super::{DomainError, Interval};

impl Interval {
    /// Encloses `exp(x)` for every `x in self`. Sound under rounding.
    pub fn exp(self) -> Interval {
        Interval::from_bounds(exp_point(self.lo).lo, exp_point(self.hi).hi)
    }

    /// Encloses `ln(x)` for every `x in self`; [`DomainError`] unless `self > 0`.
    /// Sound under rounding.
    pub fn ln(self) -> Result<Interval, DomainError> {
        if self.lo <= 0.0 {
            return Err(DomainError { function: "ln" });
        }
        Ok(Interval::from_bounds(ln_point(self.lo).lo, ln_point(self.hi).hi))
    }

    /// Encloses `sqrt(x)` for every `x in self`; [`DomainError`] unless `self >= 0`.
    /// Sound under rounding.
    pub fn sqrt(self) -> Result<Interval, DomainError> {
        if self.lo < 0.0 {
            return Err(DomainError { function: "sqrt" });
        }
        Ok(Interval::from_bounds(sqrt_point(self.lo).lo, sqrt_point(self.hi).hi))
    }

    /// Encloses `tanh(x)` for every `x in self`. Sound under rounding.
    pub fn tanh(self) -> Interval {
        Interval::from_bounds(tanh_point(self.lo).lo, tanh_point(self.hi).hi)
    }

    /// Encloses `1 / (1 + exp(-x))` for every `x in self`. Sound under rounding.
    pub fn sigmoid(self) -> Interval {
        let at = |x: f64| -> Interval {
            let d = Interval::ONE + exp_point(-x);
            // 1 + exp(-x) >= 1 > 0, so the division cannot fail.
            Interval::ONE.checked_div(d).unwrap_or(Interval { lo: 0.0, hi: 1.0 })
        };
        let lo = at(self.lo).lo.max(0.0);
        let hi = at(self.hi).hi.min(1.0);
        Interval::from_bounds(lo, hi)
    }
}
