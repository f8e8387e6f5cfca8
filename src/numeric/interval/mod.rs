//! Closed real intervals `[lo, hi]` over `f64` with outward rounding on every operation.
//!
//! Architecture Invariant: an [`Interval`] is never empty and never holds NaN
//! (`lo <= hi`, `lo < +inf`, `hi > -inf`); every operation returns an interval that
//! contains the exact real result for every choice of real operands in the inputs
//! ("sound under rounding"). Undefined results are typed errors ([`DivByZero`],
//! [`DomainError`]), never NaN. An operation whose IEEE evaluation would yield NaN
//! (e.g. `inf - inf`) returns [`Interval::ENTIRE`], which is sound.

mod arith;
pub mod elementary;
mod lattice;
mod monotone;
mod power;
mod trig;

use std::fmt;

/// A non-empty closed interval of reals with `f64` endpoints (possibly infinite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    lo: f64,
    hi: f64,
}

/// Constructing an interval from invalid bounds (NaN, or `lo > hi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntervalError {
    /// Offending lower bound.
    pub lo: f64,
    /// Offending upper bound.
    pub hi: f64,
}

/// Division by an interval that contains zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DivByZero;

/// A function applied to an interval not inside its domain (e.g. `sqrt` of `[-1, 1]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DomainError {
    /// Name of the function.
    pub function: &'static str,
}

impl fmt::Display for IntervalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid interval bounds [{}, {}]", self.lo, self.hi)
    }
}
impl fmt::Display for DivByZero {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "division by an interval containing zero")
    }
}
impl fmt::Display for DomainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "argument outside the domain of {}", self.function)
    }
}
impl std::error::Error for IntervalError {}
impl std::error::Error for DivByZero {}
impl std::error::Error for DomainError {}

impl Interval {
    /// The whole real line.
    pub const ENTIRE: Interval = Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
    /// `[0, 0]`.
    pub const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };
    /// `[1, 1]`.
    pub const ONE: Interval = Interval { lo: 1.0, hi: 1.0 };
    /// `[-1, 1]`, the normalised domain of one Taylor-model variable.
    pub const UNIT: Interval = Interval { lo: -1.0, hi: 1.0 };

    /// `[lo, hi]`; rejects NaN bounds, `lo > hi`, `lo = +inf` and `hi = -inf`.
    pub fn new(lo: f64, hi: f64) -> Result<Interval, IntervalError> {
        if lo.is_nan() || hi.is_nan() || lo > hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
            Err(IntervalError { lo, hi })
        } else {
            Ok(Interval { lo, hi })
        }
    }

    /// The degenerate interval `[x, x]`. A NaN or infinite `x` yields [`Interval::ENTIRE`]
    /// (sound: nothing is claimed about an unknown value).
    pub fn point(x: f64) -> Interval {
        if x.is_finite() { Interval { lo: x, hi: x } } else { Interval::ENTIRE }
    }

    /// `[mid - rad, mid + rad]`, rounded outward; `rad` must be `>= 0` (its absolute value
    /// is used). NaN inputs yield [`Interval::ENTIRE`].
    pub fn centered(mid: f64, rad: f64) -> Interval {
        let r = rad.abs();
        Interval::from_bounds(crate::numeric::rounding::sub_down(mid, r), crate::numeric::rounding::add_up(mid, r))
    }

    /// Internal constructor from computed bounds: any NaN or inverted result is mapped to
    /// [`Interval::ENTIRE`] (sound), an infinite wrong-side bound is clamped.
    pub(crate) fn from_bounds(lo: f64, hi: f64) -> Interval {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Interval::ENTIRE;
        }
        let lo = if lo == f64::INFINITY { f64::MAX } else { lo };
        let hi = if hi == f64::NEG_INFINITY { f64::MIN } else { hi };
        Interval { lo, hi }
    }

    /// Lower bound.
    pub fn lo(self) -> f64 {
        self.lo
    }

    /// Upper bound.
    pub fn hi(self) -> f64 {
        self.hi
    }

    /// The upper bound, or with `upper` false the lower one (for code that treats the
    /// two ends alike).
    pub fn end(self, upper: bool) -> f64 {
        if upper { self.hi } else { self.lo }
    }

    /// A point of the interval near its middle (finite whenever possible; `0` for ENTIRE).
    pub fn mid(self) -> f64 {
        if self.lo == f64::NEG_INFINITY && self.hi == f64::INFINITY {
            0.0
        } else if self.lo == f64::NEG_INFINITY {
            f64::MIN
        } else if self.hi == f64::INFINITY {
            f64::MAX
        } else {
            let m = 0.5 * self.lo + 0.5 * self.hi;
            m.clamp(self.lo, self.hi)
        }
    }

    /// An upper bound of `hi - lo`. Rounded up.
    pub fn width_up(self) -> f64 {
        crate::numeric::rounding::sub_up(self.hi, self.lo)
    }

    /// An upper bound of `max(|lo|, |hi|)` (exact).
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// `true` iff `x` lies in the interval.
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// `true` iff `0` lies in the interval.
    pub fn contains_zero(self) -> bool {
        self.contains(0.0)
    }

    /// `true` iff `other` is a subset of `self`.
    pub fn encloses(self, other: Interval) -> bool {
        self.lo <= other.lo && other.hi <= self.hi
    }

    /// `true` iff `other` lies in the interior of `self` (both bounds strictly inside).
    pub fn interior_contains(self, other: Interval) -> bool {
        self.lo < other.lo && other.hi < self.hi
    }

    /// `true` iff both bounds are finite.
    pub fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{:e}, {:e}]", self.lo, self.hi)
    }
}
