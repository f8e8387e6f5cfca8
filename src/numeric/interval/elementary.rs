//! Point enclosures of transcendental functions from the pure-Rust `libm` crate.
//!
//! Assumption (documented in `soundness.md`, checked by `tests/libm_ulp.rs` against the
//! `astro-float` arbitrary-precision library): for finite arguments in the ranges used
//! below, the `libm` result is within [`LIBM_CLAIMED_ULPS`] representable steps of the
//! exact value. Enclosures widen by [`LIBM_WIDEN_ULPS`] steps, twice the claim, as margin.
//! Trigonometric functions are only trusted for `|x| <= TRIG_MAX_ARG`; beyond it they
//! return `[-1, 1]`.
//!
//! This file is the only place in the module allowed to call the raw functions.
#![allow(clippy::disallowed_methods)]

use super::Interval;
use crate::numeric::rounding::{down_ulps, up_ulps};

/// The error bound, in representable steps, that the tests assert for exp, ln, sin,
/// cos and tanh.
pub const LIBM_CLAIMED_ULPS: u32 = 2;
/// How many representable steps each `libm` result is widened by on each side.
pub const LIBM_WIDEN_ULPS: u32 = 4;
/// Largest `|x|` for which `sin`/`cos` are evaluated (the argument reduction of larger
/// arguments is not covered by the tests).
pub const TRIG_MAX_ARG: f64 = 1.0e6;

fn widen(v: f64) -> Interval {
    if v.is_nan() {
        return Interval::ENTIRE;
    }
    Interval::from_bounds(down_ulps(v, LIBM_WIDEN_ULPS), up_ulps(v, LIBM_WIDEN_ULPS))
}

fn clamp(iv: Interval, lo: f64, hi: f64) -> Interval {
    iv.intersect(Interval { lo, hi }).unwrap_or(Interval { lo, hi })
}

/// Encloses `exp(x)`. Sound under the `libm` ulp assumption.
pub fn exp_point(x: f64) -> Interval {
    if x.is_nan() {
        return Interval::ENTIRE;
    }
    if x == f64::NEG_INFINITY {
        return Interval::ZERO;
    }
    clamp(widen(libm::exp(x)), 0.0, f64::INFINITY)
}

/// Encloses `ln(x)` for `x > 0`. Sound under the `libm` ulp assumption.
pub fn ln_point(x: f64) -> Interval {
    if x.is_nan() || x <= 0.0 {
        return Interval::ENTIRE;
    }
    if x == f64::INFINITY {
        return Interval { lo: f64::MAX, hi: f64::INFINITY };
    }
    widen(libm::log(x))
}

/// Encloses `sin(x)`. Sound under the `libm` ulp assumption.
pub fn sin_point(x: f64) -> Interval {
    if !x.is_finite() || x.abs() > TRIG_MAX_ARG {
        return Interval::UNIT;
    }
    clamp(widen(libm::sin(x)), -1.0, 1.0)
}

/// Encloses `cos(x)`. Sound under the `libm` ulp assumption.
pub fn cos_point(x: f64) -> Interval {
    if !x.is_finite() || x.abs() > TRIG_MAX_ARG {
        return Interval::UNIT;
    }
    clamp(widen(libm::cos(x)), -1.0, 1.0)
}

/// Encloses `tanh(x)`. Sound under the `libm` ulp assumption.
pub fn tanh_point(x: f64) -> Interval {
    if x.is_nan() {
        return Interval::UNIT;
    }
    if x == f64::INFINITY {
        return Interval::ONE;
    }
    if x == f64::NEG_INFINITY {
        return -Interval::ONE;
    }
    clamp(widen(libm::tanh(x)), -1.0, 1.0)
}

/// Encloses `sqrt(x)` for `x >= 0` (correctly rounded IEEE square root plus directed
/// rounding; no `libm` assumption).
pub fn sqrt_point(x: f64) -> Interval {
    if x.is_nan() || x < 0.0 {
        return Interval::ENTIRE;
    }
    Interval::from_bounds(crate::numeric::rounding::sqrt_down(x), crate::numeric::rounding::sqrt_up(x))
}
