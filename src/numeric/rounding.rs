//! Directed rounding of single IEEE operations.
//!
//! Each `*_down` returns an `f64` that is `<=` the exact real result, each `*_up` one
//! that is `>=` it. The round-to-nearest result is computed first; an error-free
//! transformation (two-sum for `+`/`-`, an FMA residual for `*`, `/` and `sqrt`) then
//! tells whether it was exact and on which side the exact value lies, so exact results
//! are not widened. Whenever the transformation's exactness preconditions do not hold
//! (overflow, operands or results near the subnormal range), the result is widened
//! unconditionally by one ulp with `f64::next_down` / `f64::next_up`, which is sound
//! because round-to-nearest is within half an ulp.
//!
//! Inputs are assumed not NaN; a NaN input yields a NaN output, which callers map to the
//! entire line ([`crate::numeric::Interval`] never stores NaN).

/// Magnitudes inside `[SAFE_MIN, SAFE_MAX]` keep FMA residuals exactly representable.
const SAFE_MIN: f64 = 1.0e-270; // far above 2^-969, where product residuals could underflow
const SAFE_MAX: f64 = 1.0e270;

fn in_safe_range(x: f64) -> bool {
    let a = x.abs();
    (SAFE_MIN..=SAFE_MAX).contains(&a)
}

/// Exact error of `a + b` (Knuth's two-sum): returns `(s, e)` with `s = fl(a + b)` and,
/// when `s` is finite, `a + b = s + e` exactly.
pub fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s, e)
}

/// Rounds `s` (the nearest value) down, given the sign of `exact - s`.
fn adjust_down(s: f64, residual_sign_positive: bool, exact: bool) -> f64 {
    if exact || residual_sign_positive { s } else { s.next_down() }
}

fn adjust_up(s: f64, residual_sign_positive: bool, exact: bool) -> f64 {
    if exact || !residual_sign_positive { s } else { s.next_up() }
}

/// Lower bound of `a + b`.
pub fn add_down(a: f64, b: f64) -> f64 {
    let (s, e) = two_sum(a, b);
    if !s.is_finite() {
        return if s == f64::INFINITY && a.is_finite() && b.is_finite() { f64::MAX } else { s };
    }
    adjust_down(s, e > 0.0, e == 0.0)
}

/// Upper bound of `a + b`.
pub fn add_up(a: f64, b: f64) -> f64 {
    let (s, e) = two_sum(a, b);
    if !s.is_finite() {
        return if s == f64::NEG_INFINITY && a.is_finite() && b.is_finite() { f64::MIN } else { s };
    }
    adjust_up(s, e > 0.0, e == 0.0)
}

/// Lower bound of `a - b`.
pub fn sub_down(a: f64, b: f64) -> f64 {
    add_down(a, -b)
}

/// Upper bound of `a - b`.
pub fn sub_up(a: f64, b: f64) -> f64 {
    add_up(a, -b)
}

/// Residual information of `a * b`: `Some((p, sign_positive, exact))` when provably exact.
fn mul_residual(a: f64, b: f64) -> (f64, Option<(bool, bool)>) {
    let p = a * b;
    if a == 0.0 || b == 0.0 {
        return (p, Some((false, true)));
    }
    if p.is_finite() && in_safe_range(p) && in_safe_range(a) && in_safe_range(b) {
        let e = a.mul_add(b, -p);
        return (p, Some((e > 0.0, e == 0.0)));
    }
    (p, None)
}

/// Lower bound of `a * b` (`0 * inf` is taken as 0).
pub fn mul_down(a: f64, b: f64) -> f64 {
    match mul_residual(a, b) {
        (p, Some((pos, exact))) => {
            if a == 0.0 || b == 0.0 {
                0.0
            } else {
                adjust_down(p, pos, exact)
            }
        }
        (p, None) => {
            if p == f64::INFINITY && a.is_finite() && b.is_finite() {
                f64::MAX
            } else if p.is_infinite() {
                p
            } else {
                p.next_down()
            }
        }
    }
}

/// Upper bound of `a * b` (`0 * inf` is taken as 0).
pub fn mul_up(a: f64, b: f64) -> f64 {
    match mul_residual(a, b) {
        (p, Some((pos, exact))) => {
            if a == 0.0 || b == 0.0 {
                0.0
            } else {
                adjust_up(p, pos, exact)
            }
        }
        (p, None) => {
            if p == f64::NEG_INFINITY && a.is_finite() && b.is_finite() {
                f64::MIN
            } else if p.is_infinite() {
                p
            } else {
                p.next_up()
            }
        }
    }
}

/// Residual of `a / b`: `a - q b`, exact in the safe range; its sign relative to `b`
/// gives the side of the exact quotient.
fn div_residual(a: f64, b: f64) -> (f64, Option<(bool, bool)>) {
    let q = a / b;
    if a == 0.0 && b != 0.0 {
        return (q, Some((false, true)));
    }
    if q.is_finite() && in_safe_range(q) && in_safe_range(a) && in_safe_range(b) {
        let r = (-q).mul_add(b, a);
        // exact quotient = q + r / b
        let pos = (r > 0.0) == (b > 0.0);
        return (q, Some((pos && r != 0.0, r == 0.0)));
    }
    (q, None)
}

/// Lower bound of `a / b` for `b != 0`.
pub fn div_down(a: f64, b: f64) -> f64 {
    match div_residual(a, b) {
        (q, Some((pos, exact))) => adjust_down(q, pos, exact),
        (q, None) => {
            if q == f64::INFINITY && a.is_finite() {
                f64::MAX
            } else if q.is_infinite() || q.is_nan() {
                q
            } else {
                q.next_down()
            }
        }
    }
}

/// Upper bound of `a / b` for `b != 0`.
pub fn div_up(a: f64, b: f64) -> f64 {
    match div_residual(a, b) {
        (q, Some((pos, exact))) => adjust_up(q, pos, exact),
        (q, None) => {
            if q == f64::NEG_INFINITY && a.is_finite() {
                f64::MIN
            } else if q.is_infinite() || q.is_nan() {
                q
            } else {
                q.next_up()
            }
        }
    }
}

#[allow(clippy::disallowed_methods)] // IEEE sqrt is correctly rounded; this is the wrapper
fn sqrt_residual(x: f64) -> (f64, Option<(bool, bool)>) {
    let s = x.sqrt();
    if x == 0.0 || x == f64::INFINITY {
        return (s, Some((false, true)));
    }
    if in_safe_range(x) {
        let r = (-s).mul_add(s, x);
        return (s, Some((r > 0.0, r == 0.0)));
    }
    (s, None)
}

/// Lower bound of `sqrt(x)` for `x >= 0`.
pub fn sqrt_down(x: f64) -> f64 {
    match sqrt_residual(x) {
        (s, Some((pos, exact))) => adjust_down(s, pos, exact),
        (s, None) => s.next_down().max(0.0),
    }
}

/// Upper bound of `sqrt(x)` for `x >= 0`.
pub fn sqrt_up(x: f64) -> f64 {
    match sqrt_residual(x) {
        (s, Some((pos, exact))) => adjust_up(s, pos, exact),
        (s, None) => s.next_up(),
    }
}

/// `x` moved down by `n` ulps (saturating at `-inf`).
pub fn down_ulps(mut x: f64, n: u32) -> f64 {
    for _ in 0..n {
        x = x.next_down();
    }
    x
}

/// `x` moved up by `n` ulps (saturating at `+inf`).
pub fn up_ulps(mut x: f64, n: u32) -> f64 {
    for _ in 0..n {
        x = x.next_up();
    }
    x
}
