//! Shrink wrapping (Berz and Makino): a vector of Taylor models `p(z) + J` over
//! `[-1, 1]^d` is replaced by `p(q z)` with no remainder but rounding, for a domain
//! inflation `q >= 1` (one factor per variable) such that every point of `p(z) + J` is a
//! value of `p` on the inflated domain. The interval remainder stops wrapping: the next
//! steps carry it through the dynamics with its dependencies, so contracting dynamics
//! contract it (interval remainders only grow).
//!
//! Soundness. Write `p(y) = c + A y + N(y)` (`N` the terms of degree >= 2) and let `B` be a
//! computed inverse of `A`. For `z` in the domain and `j` in `J`, a point `y = z + delta`
//! with `p(y) = p(z) + j` is a fixed point of
//! `G(delta) = B j - B (N(z + delta) - N(z)) + (I - B A) delta`
//! (when `B` is invertible, which `|I - B A| < 1` guarantees). With `D = [-r, r]` and
//! `E = [-(1 + r), 1 + r]` (which holds `z + s delta`), the mean value theorem gives
//! `N(z + delta) - N(z) in DN(E) D`, so `G` maps `D` into the interval enclosure
//! `B J - B (DN(E) D) + (I - B A) D`; when that lies in `D`, Brouwer's theorem gives the
//! fixed point, and `y` lies in `[-q, q]` with `q = 1 + r`. Every product is computed in
//! outward-rounded interval arithmetic; the scaled coefficients' rounding goes into the
//! new remainder.

use super::TaylorModel;
use crate::numeric::Interval;
use crate::numeric::rounding::add_up;

/// Largest domain inflation `r` (of `q = 1 + r`) [`shrink_wrap`] tries: the proof itself
/// rejects an inflation too large for the polynomials' curvature, so this only bounds the
/// search (measured: 0.25 declined the ACC and unicycle loops' wraps after a few steps,
/// and their remainders then grew 3-7 times per step). [`super::absorb`] searches further
/// ([`shrink_wrap_up_to`]).
pub const MAX_INFLATION: f64 = 4.0;
/// Attempts at a radius that the enclosure maps into itself.
const ATTEMPTS: usize = 8;

/// The models of `x` with their remainders absorbed by inflating the domain, or `None`
/// when that is not possible: a remainder is already zero everywhere, the variable count
/// is not the model count, the linear part is singular or ill-conditioned, or the
/// inflation would exceed [`MAX_INFLATION`] (`max_inflation` for [`shrink_wrap_up_to`]).
pub fn shrink_wrap(x: &[TaylorModel]) -> Option<Vec<TaylorModel>> {
    shrink_wrap_up_to(x, MAX_INFLATION)
}

/// [`shrink_wrap`] with the search bounded by `max_inflation` instead.
pub fn shrink_wrap_up_to(x: &[TaylorModel], max_inflation: f64) -> Option<Vec<TaylorModel>> {
    let d = x.len();
    let first = x.first()?;
    if first.nvars() != d || x.iter().any(|m| m.nvars() != d || m.order() != first.order()) {
        return None;
    }
    if x.iter().all(|m| m.remainder() == Interval::ZERO) {
        return None;
    }
    match with_free_variables(x) {
        Some(y) => Some(inflate(&y, max_inflation).unwrap_or(y)),
        None => inflate(x, max_inflation),
    }
}

/// Variables that no model uses (the cell's point states) carry remainders: each row
/// whose linear part depends on the others (no pivot in Gaussian elimination) gets one
/// free variable `u`, and `p + J` becomes `p + mid(J) + rad(J) u` (the set is the same or
/// larger; the models are then set-valued over the domain, as the engine reads them).
/// `None` when no variable is free or the rank is too low for them.
fn with_free_variables(x: &[TaylorModel]) -> Option<Vec<TaylorModel>> {
    let d = x.len();
    let terms: Vec<Vec<(Vec<u32>, f64)>> = x.iter().map(|m| m.poly().terms().collect()).collect();
    let used: Vec<bool> =
        (0..d).map(|k| terms.iter().flatten().any(|(e, _)| e.get(k).is_some_and(|p| *p > 0))).collect();
    let free: Vec<usize> = (0..d).filter(|&k| !used[k]).collect();
    if free.is_empty() {
        return None;
    }
    // Pivot rows of the used columns (partial pivoting); the others get the free variables.
    let a = linear_part(&terms, d);
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut pivots: Vec<usize> = Vec::new();
    let mut reduced = a.clone();
    for col in (0..d).filter(|&k| used[k]) {
        let best = (0..d)
            .filter(|r| !pivots.contains(r))
            .max_by(|&p, &q| reduced[p * d + col].abs().total_cmp(&reduced[q * d + col].abs()));
        let Some(row) = best.filter(|&r| reduced[r * d + col].abs() > 1e-12 * scale) else { continue };
        pivots.push(row);
        for r in (0..d).filter(|r| !pivots.contains(r)) {
            let f = reduced[r * d + col] / reduced[row * d + col];
            for k in 0..d {
                reduced[r * d + k] -= f * reduced[row * d + k];
            }
        }
    }
    let others: Vec<usize> = (0..d).filter(|r| !pivots.contains(r)).collect();
    if others.len() > free.len() {
        return None;
    }
    // A row `r` without a pivot has a linear part `L_r A_S` of the pivot rows' `A_S`, so
    // the pivot rows' remainders reach it through `L_r`: its free variable needs the
    // radius `|J_r| + |L_r| |J_S|` for the wrap to absorb both.
    let cols: Vec<usize> = (0..d).filter(|&k| used[k]).collect();
    let m = pivots.len();
    let a_s: Vec<f64> =
        pivots.iter().flat_map(|&p| cols.iter().map(move |&c| (p, c))).map(|(p, c)| a[p * d + c]).collect();
    let inv = if m == 0 { Vec::new() } else { inverse(&a_s, m)? };
    let mut out = x.to_vec();
    for (&r, &u) in others.iter().zip(&free) {
        let j = x[r].remainder();
        let mid = j.mid();
        let mut rad = (j - Interval::point(mid)).mag();
        for (pi, &p) in pivots.iter().enumerate() {
            let l: f64 = (0..m).map(|k| a[r * d + cols[k]] * inv[k * m + pi]).sum();
            rad = add_up(rad, l.abs() * x[p].remainder().mag() * 1.01);
        }
        let row_scale = terms[r].iter().fold(1.0f64, |acc, (_, c)| acc.max(c.abs()));
        // A positive radius keeps the linear part invertible when the remainders are exact.
        let rad = rad.max(1e-12 * row_scale);
        let mut e = vec![0; d];
        e[u] = 1;
        let shift = TaylorModel::from_terms(d, x[r].order(), &[(vec![0; d], mid), (e, rad)]).ok()?;
        out[r] = x[r].with_remainder(Interval::ZERO).add(&shift).ok()?;
    }
    Some(out)
}

/// The square case of [`shrink_wrap`]: every variable used, the linear part invertible.
fn inflate(x: &[TaylorModel], max_inflation: f64) -> Option<Vec<TaylorModel>> {
    let d = x.len();
    if x.iter().all(|m| m.remainder() == Interval::ZERO) {
        return Some(x.to_vec());
    }
    let terms: Vec<Vec<(Vec<u32>, f64)>> = x.iter().map(|m| m.poly().terms().collect()).collect();
    let a = linear_part(&terms, d);
    let bi: Vec<Interval> = inverse(&a, d)?.into_iter().map(Interval::point).collect();
    let ai: Vec<Interval> = a.iter().map(|v| Interval::point(*v)).collect();
    // C = I - B A
    let mut c = vec![Interval::ZERO; d * d];
    for i in 0..d {
        for k in 0..d {
            let mut s = if i == k { Interval::ONE } else { Interval::ZERO };
            for m in 0..d {
                s = s - bi[i * d + m] * ai[m * d + k];
            }
            c[i * d + k] = s;
        }
    }
    // `B` is invertible when every row of `|C|` sums to less than 1.
    if (0..d).any(|i| (0..d).fold(0.0, |acc, k| add_up(acc, c[i * d + k].mag())) >= 1.0) {
        return None;
    }
    let rem: Vec<Interval> = x.iter().map(TaylorModel::remainder).collect();
    let bj = mat_vec(&bi, &rem, d);
    let mut r: Vec<f64> = bj.iter().map(|v| add_up(v.mag() * 1.01, f64::MIN_POSITIVE)).collect();
    let mut accepted = false;
    for _ in 0..ATTEMPTS {
        if r.iter().any(|v| !(v.is_finite() && *v <= max_inflation)) {
            return None;
        }
        let e: Vec<Interval> = r.iter().map(|v| Interval::from_bounds(-add_up(1.0, *v), add_up(1.0, *v))).collect();
        let dv: Vec<Interval> = r.iter().map(|v| Interval::from_bounds(-*v, *v)).collect();
        let dn = nonlinear_jacobian(&terms, &e, d);
        let g: Vec<Interval> = {
            let dnd = mat_vec(&dn, &dv, d);
            let b_dnd = mat_vec(&bi, &dnd, d);
            let cd = mat_vec(&c, &dv, d);
            (0..d).map(|i| bj[i] - b_dnd[i] + cd[i]).collect()
        };
        if g.iter().zip(&r).all(|(gi, ri)| gi.lo() >= -ri && gi.hi() <= *ri) {
            accepted = true;
            break;
        }
        r = g.iter().zip(&r).map(|(gi, ri)| (gi.mag() * 1.5).max(*ri * 1.5)).collect();
    }
    if !accepted {
        return None;
    }
    let q: Vec<Interval> = r.iter().map(|v| Interval::point(add_up(1.0, *v))).collect();
    x.iter().zip(&terms).map(|(m, t)| scaled(m, t, &q)).collect()
}

/// An approximate inverse of the row-major `d x d` matrix `a` (Gauss-Jordan with partial
/// pivoting); only a guess, checked by the caller through `|I - B A| < 1`.
fn inverse(a: &[f64], d: usize) -> Option<Vec<f64>> {
    let w = 2 * d;
    let mut m = vec![0.0; d * w];
    for i in 0..d {
        m[i * w..i * w + d].copy_from_slice(&a[i * d..i * d + d]);
        m[i * w + d + i] = 1.0;
    }
    for col in 0..d {
        let pivot = (col..d).max_by(|&x, &y| m[x * w + col].abs().total_cmp(&m[y * w + col].abs()))?;
        let big = m[pivot * w + col].abs();
        if big.is_nan() || big <= 1e-300 {
            return None;
        }
        for k in 0..w {
            m.swap(col * w + k, pivot * w + k);
        }
        let p = m[col * w + col];
        for k in 0..w {
            m[col * w + k] /= p;
        }
        for r in (0..d).filter(|&r| r != col) {
            let f = m[r * w + col];
            if f != 0.0 {
                for k in 0..w {
                    m[r * w + k] -= f * m[col * w + k];
                }
            }
        }
    }
    let inv: Vec<f64> = (0..d).flat_map(|i| m[i * w + d..i * w + w].to_vec()).collect();
    inv.iter().all(|v| v.is_finite()).then_some(inv)
}

/// The degree-1 coefficients, row-major: `a[i * d + k]` is that of `z_k` in model `i`.
pub(super) fn linear_part(terms: &[Vec<(Vec<u32>, f64)>], d: usize) -> Vec<f64> {
    let mut a = vec![0.0; d * d];
    for (i, t) in terms.iter().enumerate() {
        for (exps, coef) in t {
            if exps.iter().sum::<u32>() == 1
                && let Some(k) = exps.iter().position(|e| *e == 1)
                && k < d
            {
                a[i * d + k] = *coef;
            }
        }
    }
    a
}

/// Encloses the Jacobian of the degree >= 2 part over the box `e`, row-major.
fn nonlinear_jacobian(terms: &[Vec<(Vec<u32>, f64)>], e: &[Interval], d: usize) -> Vec<Interval> {
    let mut j = vec![Interval::ZERO; d * d];
    for (i, t) in terms.iter().enumerate() {
        for (exps, coef) in t.iter().filter(|(exps, _)| exps.iter().sum::<u32>() >= 2) {
            for k in (0..d.min(exps.len())).filter(|&k| exps[k] > 0) {
                let mut v = Interval::point(*coef) * Interval::point(f64::from(exps[k]));
                for (m, &p) in exps.iter().enumerate().take(d) {
                    let p = if m == k { p - 1 } else { p };
                    v = v * e[m].powi_nonneg(p);
                }
                j[i * d + k] = j[i * d + k] + v;
            }
        }
    }
    j
}

fn mat_vec(m: &[Interval], v: &[Interval], d: usize) -> Vec<Interval> {
    (0..d).map(|i| (0..d).fold(Interval::ZERO, |acc, k| acc + m[i * d + k] * v[k])).collect()
}

/// `p(q z)`: every coefficient times `q^exps`, its rounding error in the remainder.
fn scaled(m: &TaylorModel, terms: &[(Vec<u32>, f64)], q: &[Interval]) -> Option<TaylorModel> {
    let mut err = 0.0f64;
    let mut out = Vec::with_capacity(terms.len());
    for (exps, coef) in terms {
        let mut v = Interval::point(*coef);
        for (k, &p) in exps.iter().enumerate() {
            v = v * q.get(k)?.powi_nonneg(p);
        }
        if !v.is_bounded() {
            return None;
        }
        let mid = v.mid();
        err = add_up(err, (v - Interval::point(mid)).mag());
        out.push((exps.clone(), mid));
    }
    let wrapped = TaylorModel::from_terms(m.nvars(), m.order(), &out).ok()?;
    let rem = wrapped.remainder() + Interval::from_bounds(-err, err);
    Some(wrapped.with_remainder(rem))
}
