//! Packed monomial exponents: byte `i` (for `i < 15`) holds the exponent of variable
//! `i`, the top byte holds the total degree. Adding two keys multiplies the monomials
//! (no carry while degrees stay below 128, guaranteed by orders `<= MAX_ORDER`). Key
//! order is graded (total degree first).

use crate::numeric::interval::Interval;

/// Packed exponents of one monomial.
pub(crate) type Mono = u128;

/// Largest number of variables of a Taylor model.
pub const MAX_VARS: usize = 15;
/// Largest truncation order.
pub(crate) const MAX_ORDER: u32 = 100;

const DEGREE_SHIFT: u32 = 120;

/// Total degree of `m`.
pub(crate) fn degree(m: Mono) -> u32 {
    (m >> DEGREE_SHIFT) as u32
}

/// Exponent of variable `var` in `m`.
pub(crate) fn exponent(m: Mono, var: usize) -> u32 {
    ((m >> (8 * var)) & 0xff) as u32
}

/// The monomial `z_var` (degree one).
pub(crate) fn unit(var: usize) -> Mono {
    (1u128 << (8 * var)) | (1u128 << DEGREE_SHIFT)
}

/// `m` with the exponent of `var` set to zero.
pub(crate) fn without(m: Mono, var: usize) -> Mono {
    let e = exponent(m, var) as u128;
    m - (e << (8 * var)) - (e << DEGREE_SHIFT)
}

/// `binom(n + k, k)` (the number of monomials of degree `<= k` in `n` variables), or
/// `cap` if that is smaller.
pub fn monomial_count(n: usize, k: u32, cap: usize) -> usize {
    let mut c: u128 = 1;
    for i in 1..=k as u128 {
        c = c * (n as u128 + i) / i;
        if c >= cap as u128 {
            return cap;
        }
    }
    c as usize
}

/// `m z_var^e` (the exponent of `var` in `m` plus `e`).
pub(crate) fn times_power(m: Mono, var: usize, e: u32) -> Mono {
    let e = e as u128;
    m + (e << (8 * var)) + (e << DEGREE_SHIFT)
}

/// The variable `v` if `m` is a positive power of `z_v` alone.
pub(crate) fn single_var(m: Mono) -> Option<usize> {
    let exps = m & ((1u128 << DEGREE_SHIFT) - 1);
    if exps == 0 {
        return None;
    }
    let v = (exps.trailing_zeros() / 8) as usize;
    (exps >> (8 * v) == degree(m) as u128).then_some(v)
}

/// Exact range of the monomial over `[-1, 1]^n`.
pub(crate) fn range(m: Mono) -> Interval {
    if m == 0 {
        return Interval::ONE;
    }
    let exps = m & ((1u128 << DEGREE_SHIFT) - 1);
    // the lowest bit of every exponent byte
    let odd_bits = (0..MAX_VARS).fold(0u128, |acc, v| acc | (1u128 << (8 * v)));
    let all_even = exps & odd_bits == 0;
    if all_even { Interval::from_bounds(0.0, 1.0) } else { Interval::UNIT }
}

/// Encloses `c * m(z)` over `[-1, 1]^n`: exactly `Interval::point(c) * range(m)` (the
/// products with `0` and `+-1` are exact).
pub(crate) fn term_range(c: f64, m: Mono) -> Interval {
    if !c.is_finite() {
        return Interval::point(c) * range(m);
    }
    if m == 0 {
        return Interval::point(c);
    }
    let exps = m & ((1u128 << DEGREE_SHIFT) - 1);
    let odd_bits = (0..MAX_VARS).fold(0u128, |acc, v| acc | (1u128 << (8 * v)));
    if exps & odd_bits == 0 {
        // range [0, 1]
        if c >= 0.0 { Interval::from_bounds(0.0, c) } else { Interval::from_bounds(c, 0.0) }
    } else {
        Interval::from_bounds(-c.abs(), c.abs())
    }
}
