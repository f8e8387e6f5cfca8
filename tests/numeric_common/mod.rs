//! Shared helpers: a high-precision reference (astro-float) and membership checks.
#![allow(dead_code)]

use astro_float::{BigFloat, Consts, RoundingMode};
use hnnc::numeric::Interval;

/// Working precision of the reference, in bits.
pub const P: usize = 320;
pub const RM: RoundingMode = RoundingMode::ToEven;

/// Exact conversion. (astro-float 0.9.6's `from_f64` is off by a factor 2 on subnormals,
/// so those are scaled into the normal range first and scaled back exactly.)
pub fn big(x: f64) -> BigFloat {
    if x != 0.0 && x.abs() < f64::MIN_POSITIVE {
        let scale = f64::from_bits((1023 + 600) << 52); // 2^600
        BigFloat::from_f64(x * scale, P).div(&BigFloat::from_f64(scale, P), P, RM)
    } else {
        BigFloat::from_f64(x, P)
    }
}

pub fn consts() -> Consts {
    Consts::new().unwrap()
}

/// `a <= b` for finite or infinite f64 `a` and a finite reference `b`.
fn le(a: f64, b: &BigFloat) -> bool {
    if a == f64::NEG_INFINITY {
        return true;
    }
    if a == f64::INFINITY {
        return false;
    }
    matches!(big(a).cmp(b), Some(c) if c <= 0)
}

fn ge(a: f64, b: &BigFloat) -> bool {
    if a == f64::INFINITY {
        return true;
    }
    if a == f64::NEG_INFINITY {
        return false;
    }
    matches!(big(a).cmp(b), Some(c) if c >= 0)
}

/// `true` iff the exact reference value lies in `iv`.
pub fn contains_big(iv: Interval, exact: &BigFloat) -> bool {
    assert!(!exact.is_nan(), "reference is NaN");
    le(iv.lo(), exact) && ge(iv.hi(), exact)
}

/// Number of representable steps from `v` to the exact value (capped at 1000).
pub fn ulps_from(v: f64, exact: &BigFloat) -> u32 {
    let mut lo = v;
    let mut hi = v;
    for k in 0..1000 {
        if le(lo, exact) && ge(hi, exact) {
            return k;
        }
        lo = lo.next_down();
        hi = hi.next_up();
    }
    1000
}

/// A point of `[lo, hi]` at relative position `t in [0, 1]`.
pub fn point_in(iv: Interval, t: f64) -> f64 {
    let (lo, hi) = (iv.lo(), iv.hi());
    let x = lo + (hi - lo) * t;
    if x.is_finite() { x.clamp(lo, hi) } else { lo }
}

/// Reference Taylor-free ODE integrator: classic RK4 with `n` steps of size `h/n`.
pub fn rk4(f: &dyn Fn(&[f64]) -> Vec<f64>, x0: &[f64], t: f64, n: usize) -> Vec<f64> {
    let h = t / n as f64;
    let mut x = x0.to_vec();
    for _ in 0..n {
        let k1 = f(&x);
        let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, k)| a + 0.5 * h * k).collect();
        let k2 = f(&x2);
        let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, k)| a + 0.5 * h * k).collect();
        let k3 = f(&x3);
        let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, k)| a + h * k).collect();
        let k4 = f(&x4);
        for i in 0..x.len() {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    x
}

/// Solves the augmented system `[A | b]` (one row per equation) by Gaussian elimination
/// with partial pivoting, in plain `f64`; `None` when it is singular.
#[allow(clippy::needless_range_loop)] // small dense matrices indexed by row and column
pub fn solve_augmented(mut m: Vec<Vec<f64>>) -> Option<Vec<f64>> {
    let d = m.len();
    for c in 0..d {
        let p = (c..d).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
        m.swap(c, p);
        if m[c][c].abs() < 1e-300 {
            return None;
        }
        for r in c + 1..d {
            let f = m[r][c] / m[c][c];
            for k in c..=d {
                m[r][k] -= f * m[c][k];
            }
        }
    }
    let mut x = vec![0.0; d];
    for r in (0..d).rev() {
        let s: f64 = (r + 1..d).map(|k| m[r][k] * x[k]).sum();
        x[r] = (m[r][d] - s) / m[r][r];
    }
    Some(x)
}
