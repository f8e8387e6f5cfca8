//! Exact rational values of constants, kept alongside their outward-rounded intervals.
//!
//! Why: a decision that must be exact (is a horizon a whole number of periods, is an
//! interval's lower end above its upper end) cannot be taken on intervals of doubles when
//! the ends of those intervals meet: `1.00000000000000001 / 0.1` and `1 / 0.1` have the
//! same enclosure. Decimals and their arithmetic (`+ - * /`, whole powers, `abs`, `min`,
//! `max`, `clamp`) are rationals, so they are decided here exactly; `sin`, `cos`, `exp`,
//! `tanh` and `sqrt` have no exact value (except where their interval is a single double).
//!
//! Invariant: hostile input cannot build a huge number. A literal has at most
//! [`MAX_DIGITS`] significant digits and a magnitude within `10^±`[`MAX_EXPONENT`];
//! every result's numerator and denominator have at most [`MAX_BITS`] bits. Beyond these
//! a value simply has no exact value (the caller then treats it as inexact).

use super::model::Bounds;
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{Signed, ToPrimitive, Zero};
use std::cmp::Ordering;

/// Significant digits a literal may have and still be kept exactly.
pub const MAX_DIGITS: usize = 800;
/// The largest `|e|` of a literal kept exactly, written as `0.d... * 10^e` with a
/// non-zero first digit `d`; doubles reach about `10^308` and `10^-324`.
pub const MAX_EXPONENT: i64 = 400;
/// The most bits of a numerator or a denominator.
pub const MAX_BITS: u64 = 8192;

/// An exact rational number.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Exact(BigRational);

/// A constant as the checker knows it: the interval that holds its exact value, and that
/// value itself when it has one.
#[derive(Debug, Clone, PartialEq)]
pub struct Value {
    pub bounds: Bounds,
    pub exact: Option<Exact>,
}

impl Value {
    /// A value from its interval and (maybe) exact value: the exact value is dropped when
    /// it lies outside the interval (it would contradict the enclosure, so one of the two
    /// is wrong and neither can be trusted alone), and taken from the interval when that
    /// is a single double.
    pub fn new(bounds: Bounds, exact: Option<Exact>) -> Value {
        let exact = match exact {
            Some(q) if q.within(bounds) => Some(q),
            _ if bounds.is_point() => Exact::from_f64(bounds.lo),
            _ => None,
        };
        Value { bounds, exact }
    }

    pub fn point(v: f64) -> Value {
        Value::new(Bounds::point(v), None)
    }

    /// Whether `self > other`: decided exactly when both are exact, else from the
    /// intervals; `None` when the intervals meet and cannot tell.
    pub fn above(&self, other: &Value) -> Option<bool> {
        match (&self.exact, &other.exact) {
            (Some(a), Some(b)) => Some(a > b),
            _ if self.bounds.lo > other.bounds.hi => Some(true),
            _ if self.bounds.hi <= other.bounds.lo => Some(false),
            _ => None,
        }
    }
}

impl Exact {
    fn checked(q: BigRational) -> Option<Exact> {
        (q.numer().bits() <= MAX_BITS && q.denom().bits() <= MAX_BITS).then_some(Exact(q))
    }

    pub fn zero() -> Exact {
        Exact(BigRational::zero())
    }

    /// The exact value of a double (every finite double is a rational).
    pub fn from_f64(v: f64) -> Option<Exact> {
        BigRational::from_float(v).and_then(Exact::checked)
    }

    /// The exact value of an unsigned decimal literal as the grammar reads it (`12`,
    /// `0.1`, `.5`, `2.5E+2`); `None` when it is malformed or beyond the limits above.
    pub fn decimal(text: &str) -> Option<Exact> {
        let (mantissa, exp) = match text.find(['e', 'E']) {
            Some(i) => (&text[..i], text[i + 1..].parse::<i64>().ok()?),
            None => (text, 0),
        };
        let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
        if !int.bytes().chain(frac.bytes()).all(|b| b.is_ascii_digit()) || int.len() + frac.len() == 0 {
            return None;
        }
        let digits = format!("{int}{frac}");
        let significant = digits.trim_start_matches('0');
        let trimmed = significant.trim_end_matches('0');
        if trimmed.is_empty() {
            return Some(Exact::zero());
        }
        // value = trimmed * 10^scale = 0.trimmed * 10^first
        let scale = exp
            .checked_sub(i64::try_from(frac.len()).ok()?)?
            .checked_add(i64::try_from(significant.len() - trimmed.len()).ok()?)?;
        let first = scale.checked_add(i64::try_from(trimmed.len()).ok()?)?;
        if trimmed.len() > MAX_DIGITS || first.abs() > MAX_EXPONENT {
            return None;
        }
        let n: BigInt = trimmed.parse().ok()?;
        let ten = BigInt::from(10u32);
        let p = num_traits::pow(ten, usize::try_from(scale.unsigned_abs()).ok()?);
        let q = if scale >= 0 { BigRational::from_integer(n * p) } else { BigRational::new(n, p) };
        Exact::checked(q)
    }

    pub fn neg(&self) -> Exact {
        Exact(-&self.0)
    }

    pub fn add(&self, b: &Exact) -> Option<Exact> {
        Exact::checked(&self.0 + &b.0)
    }

    pub fn sub(&self, b: &Exact) -> Option<Exact> {
        Exact::checked(&self.0 - &b.0)
    }

    pub fn mul(&self, b: &Exact) -> Option<Exact> {
        Exact::checked(&self.0 * &b.0)
    }

    /// `None` for a division by zero.
    pub fn div(&self, b: &Exact) -> Option<Exact> {
        if b.0.is_zero() {
            return None;
        }
        Exact::checked(&self.0 / &b.0)
    }

    /// `self / b` without the [`MAX_BITS`] limit on the result (its operands are within
    /// it, so the result has at most twice as many bits): for a decision taken on it at
    /// once, such as whether it is whole. `None` for a division by zero.
    pub fn ratio(&self, b: &Exact) -> Option<Exact> {
        (!b.0.is_zero()).then(|| Exact(&self.0 / &b.0))
    }

    /// `self ^ k`; `None` for a negative power of zero or a result beyond [`MAX_BITS`]
    /// (refused before it is computed).
    pub fn powi(&self, k: i32) -> Option<Exact> {
        let n = u64::from(k.unsigned_abs());
        if self.0.numer().bits().saturating_mul(n) > MAX_BITS || self.0.denom().bits().saturating_mul(n) > MAX_BITS {
            return None;
        }
        if k < 0 && self.0.is_zero() {
            return None;
        }
        Exact::checked(self.0.pow(k))
    }

    pub fn abs(&self) -> Exact {
        Exact(self.0.abs())
    }

    /// `min(max(self, lo), hi)` (for any `lo`, `hi`; unlike `Ord::clamp` it never panics), as the engine and the simulator define `clamp`.
    pub fn clamp_to(&self, lo: &Exact, hi: &Exact) -> Exact {
        self.clone().max(lo.clone()).min(hi.clone())
    }

    pub fn is_positive(&self) -> bool {
        self.0.is_positive()
    }

    /// Whether `bounds` holds this value.
    pub fn within(&self, bounds: Bounds) -> bool {
        let cmp = |v: f64| Exact::from_f64(v).map(|b| self.cmp(&b));
        matches!(cmp(bounds.lo), Some(Ordering::Greater | Ordering::Equal))
            && matches!(cmp(bounds.hi), Some(Ordering::Less | Ordering::Equal))
    }

    /// The value as a whole number, when it is one: `Some(k)` saturated at `usize::MAX`
    /// for `k >= 0`; `None` for a fraction or a negative number.
    pub fn whole(&self) -> Option<usize> {
        (self.0.is_integer() && !self.0.is_negative()).then(|| self.0.to_integer().to_usize().unwrap_or(usize::MAX))
    }

    /// The value as a whole number of either sign, when it is one and fits an `i64`.
    pub fn integer(&self) -> Option<i64> {
        self.0.is_integer().then(|| self.0.to_integer().to_i64()).flatten()
    }

    /// The value as a decimal of at most `max_places` places after the point, when it has
    /// one (its denominator has no prime factors but 2 and 5).
    pub fn to_decimal(&self, max_places: u32) -> Option<String> {
        let scale = num_traits::pow(BigInt::from(10u32), usize::try_from(max_places).ok()?);
        let scaled = &self.0 * BigRational::from_integer(scale);
        if !scaled.is_integer() {
            return None;
        }
        let n = scaled.to_integer();
        let digits = n.abs().to_string();
        let places = usize::try_from(max_places).ok()?;
        let padded = format!("{digits:0>width$}", width = places + 1);
        let (int, frac) = padded.split_at(padded.len() - places);
        let frac = frac.trim_end_matches('0');
        let sign = if n.is_negative() { "-" } else { "" };
        Some(if frac.is_empty() { format!("{sign}{int}") } else { format!("{sign}{int}.{frac}") })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(text: &str) -> Exact {
        Exact::decimal(text).unwrap_or_else(|| panic!("{text} has an exact value"))
    }

    #[test]
    fn literals_are_read_exactly() {
        assert_eq!(q("2.5E+2"), q("250"));
        assert_eq!(q(".5"), q("0.50"));
        assert_eq!(q("1e-3"), q("0.001"));
        assert_eq!(q("0.000"), Exact::zero());
        assert_ne!(q("1.00000000000000001"), q("1"));
        assert_eq!(q("12").div(&q("0.1")), Some(q("120")));
        assert_eq!(q("1.2").div(&q("0.1")).and_then(|r| r.whole()), Some(12));
        assert_eq!(q("1.00000000000000001").div(&q("0.1")).and_then(|r| r.whole()), None);
        assert_eq!(Exact::decimal("1e"), None);
        assert_eq!(Exact::decimal("1.2.3"), None);
    }

    #[test]
    fn hostile_literals_have_no_exact_value() {
        assert_eq!(Exact::decimal("1e-99999999"), None);
        assert_eq!(Exact::decimal("1e99999999999999999999999"), None);
        assert_eq!(Exact::decimal(&"7".repeat(MAX_DIGITS + 1)), None);
        // 1e-401 lies in [1e-401, 1e-400): its first digit is at 10^-401, within the limit.
        assert!(Exact::decimal(&format!("0.{}1", "0".repeat(400))).is_some());
        assert_eq!(Exact::decimal(&format!("0.{}1", "0".repeat(401))), None);
        assert!(Exact::decimal("9e399").is_some());
        assert_eq!(Exact::decimal("1e400"), None);
        // Powers refuse before they compute.
        let big = q("123456789e300");
        assert_eq!(big.powi(64), None);
        assert_eq!(Exact::zero().powi(-1), None);
    }

    #[test]
    fn doubles_and_decimals_meet_exactly() {
        let tenth = q("0.1");
        assert!(!tenth.within(Bounds::point(0.1)));
        assert!(tenth.within(Bounds { lo: 0.1f64.next_down(), hi: 0.1 }));
        assert_eq!(Value::new(Bounds::point(0.5), None).exact, Some(q("0.5")));
        // An exact value outside its interval is not trusted.
        assert_eq!(Value::new(Bounds { lo: 1.0, hi: 2.0 }, Some(q("3"))).exact, None);
    }

    #[test]
    fn decimals_are_shown() {
        assert_eq!(q("1.00000000000000001").to_decimal(30).as_deref(), Some("1.00000000000000001"));
        assert_eq!(q("0.25").neg().to_decimal(30).as_deref(), Some("-0.25"));
        assert_eq!(q("0.25").neg().neg().to_decimal(30).as_deref(), Some("0.25"));
        assert_eq!(q("12").to_decimal(30).as_deref(), Some("12"));
        assert_eq!(q("1").div(&q("3")).and_then(|t| t.to_decimal(30)), None);
        assert_eq!(q("5").clamp_to(&q("0"), &q("0.1")), q("0.1"));
    }
}
