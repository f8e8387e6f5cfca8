//! Re-boxing in an orthogonal frame (Lohner's QR method): a vector of Taylor models
//! `p(z) + J` over `[-1, 1]^d` is replaced by the linear models `c + Q (m + s y)` over new
//! variables `y in [-1, 1]^d`, with `Q` an orthonormal frame whose first column follows
//! the largest column of `p`'s linear part. Where shrink wrapping inflates much (a linear
//! part with nearly parallel columns has an ill-conditioned inverse, which multiplies the
//! remainders), a remainder here only widens the frame's thin sides by about its own size
//! ([`super::absorb`] chooses). Rows affine in one variable of their own (parameters carried
//! as states) are kept, with their variable.
//!
//! Soundness. With `B = Q^T` (an approximate inverse; nothing assumes it exact) and any
//! point `x` of the set, `x - c = Q (B (x - c)) + (I - Q B)(x - c)` is an identity. The
//! first part: `w = B (x - c)` lies in the range `W` of the Taylor models `B (p + J - c)`
//! (outward-rounded), and `W` lies in `m + [-s, s]`. The second lies in the interval
//! product `(I - Q B) (H - c)` with `H` the models' bounds, which becomes the remainder
//! with every coefficient's rounding. The new models lose the dependence on the old
//! variables: the caller maps them back where it needs it ([`Rebox::frame`]).

use super::TaylorModel;
use crate::numeric::Interval;
use crate::numeric::rounding::add_up;

/// The re-boxed models and the linear map from the old variables to the new ones.
#[derive(Clone, Debug)]
pub struct Rebox {
    /// Linear models over the new variables.
    pub models: Vec<TaylorModel>,
    /// Row-major `d x d`: `frame[j * d + k]` approximates `dy_j / dz_k` (the first-order
    /// sensitivity of a new variable to an old one), for choosing where to split.
    pub frame: Vec<f64>,
}

/// A remainder this small against its coefficient leaves an affine row kept (a parameter
/// carried as a state); kept rows are returned unchanged, so this is not a soundness limit.
const KEPT_REMAINDER: f64 = 1e-9;

/// The models of `x` re-boxed in an orthogonal frame, or `None` when the variable count
/// is not the model count, the orders differ, a bound is not finite, or more rows need
/// re-boxing than variables are left for them.
///
/// A row that is affine in one variable alone with (almost) no remainder, as a parameter
/// carried as a state is, is kept with its variable: the other rows keep their linear
/// terms in it, and only the rest is re-boxed over the remaining variables. Re-boxed with
/// the others, a parameter's range would widen.
pub fn rebox(x: &[TaylorModel]) -> Option<Rebox> {
    let d = x.len();
    let first = x.first()?;
    let order = first.order();
    if x.iter().any(|m| m.nvars() != d || m.order() != order) {
        return None;
    }
    let terms: Vec<Vec<(Vec<u32>, f64)>> = x.iter().map(|m| m.poly().terms().collect()).collect();
    let a = super::shrink::linear_part(&terms, d);
    let kept_var = |i: usize| -> Option<usize> {
        let mut var = None;
        for (exps, c) in &terms[i] {
            match exps.iter().sum::<u32>() {
                0 => {}
                1 if var.is_none() && *c != 0.0 => var = exps.iter().position(|e| *e == 1),
                _ => return None,
            }
        }
        let v = var?;
        (x[i].remainder().mag() <= KEPT_REMAINDER * a[i * d + v].abs()).then_some(v)
    };
    let mut kept: Vec<usize> = Vec::new();
    let mut rows: Vec<usize> = Vec::new();
    for i in 0..d {
        match kept_var(i) {
            Some(v) if !kept.contains(&v) => kept.push(v),
            _ => rows.push(i),
        }
    }
    let free: Vec<usize> = (0..d).filter(|v| !kept.contains(v)).collect();
    let n = rows.len();
    if n == 0 || n > free.len() {
        return None;
    }
    // The re-boxed part of row i: x_i minus its linear terms in the kept variables.
    let unit = |v: usize| (0..d).map(|k| u32::from(k == v)).collect::<Vec<u32>>();
    let kept_terms = |i: usize| -> Vec<(Vec<u32>, f64)> {
        kept.iter().map(|&v| (unit(v), a[i * d + v])).filter(|(_, c)| *c != 0.0).collect()
    };
    let mut rest = Vec::with_capacity(n);
    for &i in &rows {
        let g = TaylorModel::from_terms(d, order, &kept_terms(i)).ok()?;
        rest.push(x[i].sub(&g).ok()?);
    }
    // The frame of the rest's linear part over the free variables.
    let ar: Vec<f64> =
        rows.iter().flat_map(|&i| free.iter().map(move |&k| (i, k))).map(|(i, k)| a[i * d + k]).collect();
    let boxed = parallelotope(&rest, &ar, &free)?;
    let mut models = x.to_vec();
    for (l, &i) in rows.iter().enumerate() {
        let kept = TaylorModel::from_terms(d, order, &kept_terms(i)).ok()?;
        models[i] = boxed.models[l].add(&kept).ok()?;
    }
    // A kept variable is itself; new variable `free[j]` has `dy/dz = (1/s_j) Q^T A_rest`
    // (no sensitivity to the kept variables, whose terms were taken out first); a free
    // variable left over is unused.
    let mut frame = vec![0.0; d * d];
    for &v in &kept {
        frame[v * d + v] = 1.0;
    }
    let (q, rad) = (&boxed.frame, &boxed.radii);
    for (j, &y) in free.iter().enumerate().take(n) {
        for (f, &k) in free.iter().enumerate() {
            let v: f64 = (0..n).map(|l| q[l * n + j] * ar[l * free.len() + f]).sum();
            frame[y * d + k] = if rad[j] > 0.0 { v / rad[j] } else { 0.0 };
        }
    }
    Some(Rebox { models, frame })
}

/// The models of `x` with their remainders and every term in the noise variables `noise`
/// re-boxed over those variables alone: `x_i = P_i(z) + E_i(z, e) + J_i` becomes
/// `P_i(z) + c_i + (Q (m + s e'))_i`, a parallelotope of the noise part `E + J` in the frame
/// of its linear part in `e`, plus `P`, the terms in the other variables, unchanged. So
/// the remainders become variables (a later step carries them with their dependencies,
/// as shrink wrapping does) without inflating the others, and only the noise part, not
/// the set, is wrapped. Rows without noise are returned unchanged. `None` when there is
/// no noise, fewer noise variables than noisy rows, the orders differ or a bound is not
/// finite.
///
/// Soundness: for every point of the domain and of the remainders, the noise part's value
/// is a value of the models `E_i + J_i`, so it lies in the parallelotope
/// ([`parallelotope`]); the point's `P(z)` is unchanged, so the state is a value of the new
/// models at the same `z` and some `e'` in `[-1, 1]`.
pub fn rebox_noise(x: &[TaylorModel], noise: std::ops::Range<usize>) -> Option<Vec<TaylorModel>> {
    let first = x.first()?;
    let (nvars, order) = (first.nvars(), first.order());
    if noise.end > nvars || x.iter().any(|m| m.nvars() != nvars || m.order() != order) {
        return None;
    }
    let in_noise = |exps: &[u32]| noise.clone().any(|v| exps[v] > 0);
    let mut rows = Vec::new();
    let mut kept = Vec::new();
    let mut parts = Vec::new();
    let mut linear = Vec::new();
    for (i, m) in x.iter().enumerate() {
        let terms: Vec<(Vec<u32>, f64)> = m.poly().terms().collect();
        let plain: Vec<(Vec<u32>, f64)> = terms.iter().filter(|(e, _)| !in_noise(e)).cloned().collect();
        if plain.len() == terms.len() && m.remainder() == crate::numeric::Interval::ZERO {
            continue;
        }
        let p = TaylorModel::from_terms(nvars, order, &plain).ok()?;
        rows.push(i);
        parts.push(m.sub(&p).ok()?);
        kept.push(p);
        for v in noise.clone() {
            let unit = |(e, _): &&(Vec<u32>, f64)| e.iter().enumerate().all(|(k, p)| *p == u32::from(k == v));
            linear.push(terms.iter().find(unit).map_or(0.0, |(_, c)| *c));
        }
    }
    if rows.is_empty() {
        return None;
    }
    let vars: Vec<usize> = noise.collect();
    let boxed = parallelotope(&parts, &linear, &vars)?;
    let mut out = x.to_vec();
    for ((&i, p), b) in rows.iter().zip(&kept).zip(&boxed.models) {
        out[i] = p.add(b).ok()?;
    }
    Some(out)
}

/// Models of `n` rows re-boxed over `vars` (at least `n` of them): linear in `vars[..n]`
/// with the rows' frame and the half-widths along it.
struct Parallelotope {
    /// `c + Q (m + s y)` per row, `y_j = vars[j]`, the rest of the identity in the remainder.
    models: Vec<TaylorModel>,
    /// Row-major `n x n` orthonormal `Q`.
    frame: Vec<f64>,
    /// `s`, the half-widths of the box along the frame.
    radii: Vec<f64>,
}

/// The parallelotope `c + Q (m + s y)`, `y in [-1, 1]^n` over the variables `vars[..n]`,
/// that holds every value of the models `rows` (see the module's soundness argument):
/// `Q` follows the columns of `linear` (row-major `n x vars.len()`, the rows' linear
/// part in `vars`) by decreasing norm. `None` when a bound is not finite or fewer
/// variables than rows are given.
fn parallelotope(rows: &[TaylorModel], linear: &[f64], vars: &[usize]) -> Option<Parallelotope> {
    let n = rows.len();
    let first = rows.first()?;
    let (nvars, order) = (first.nvars(), first.order());
    if vars.len() < n || vars.iter().any(|&v| v >= nvars) {
        return None;
    }
    let q = orthonormal_frame(linear, n, vars.len());
    let h: Vec<Interval> = rows.iter().map(TaylorModel::bound).collect();
    if h.iter().any(|b| !b.is_bounded()) {
        return None;
    }
    let c: Vec<f64> = h.iter().map(|b| b.mid()).collect();
    let centred: Vec<TaylorModel> = rows.iter().zip(&c).map(|(m, ci)| m.add_interval(Interval::point(-ci))).collect();
    // W_j: the range of (B (r - c))_j = sum_l Q_lj (r_l - c_l).
    let mut mid = vec![0.0; n];
    let mut rad = vec![0.0; n];
    for j in 0..n {
        let mut w = TaylorModel::constant(nvars, order, Interval::ZERO).ok()?;
        for (l, m) in centred.iter().enumerate() {
            w = w.add(&m.mul_scalar(q[l * n + j])).ok()?;
        }
        let r = w.bound_ldb(3);
        if !r.is_bounded() {
            return None;
        }
        mid[j] = r.mid();
        rad[j] = (r - Interval::point(mid[j])).mag();
    }
    let hc: Vec<Interval> = h.iter().zip(&c).map(|(b, ci)| *b - Interval::point(*ci)).collect();
    let unit = |v: usize| (0..nvars).map(|k| u32::from(k == v)).collect::<Vec<u32>>();
    let mut models = Vec::with_capacity(n);
    for l in 0..n {
        let ql = |k: usize| Interval::point(q[l * n + k]);
        // (I - Q B)_lk (H_k - c_k), summed over k.
        let mut rem = Interval::ZERO;
        for (k, hk) in hc.iter().enumerate() {
            let qb = (0..n).fold(Interval::ZERO, |s, j| s + ql(j) * Interval::point(q[k * n + j]));
            let e = if l == k { Interval::ONE - qb } else { -qb };
            rem = rem + e * *hk;
        }
        let constant = (0..n).fold(Interval::point(c[l]), |s, k| s + ql(k) * Interval::point(mid[k]));
        let mut terms = vec![(vec![0; nvars], constant.mid())];
        let mut err = (constant - Interval::point(constant.mid())).mag();
        for (j, &sj) in rad.iter().enumerate() {
            let v = ql(j) * Interval::point(sj);
            if v == Interval::ZERO {
                continue;
            }
            terms.push((unit(vars[j]), v.mid()));
            err = add_up(err, (v - Interval::point(v.mid())).mag());
        }
        let model = TaylorModel::from_terms(nvars, order, &terms).ok()?;
        let rem = model.remainder() + rem + Interval::from_bounds(-err, err);
        if !rem.is_bounded() {
            return None;
        }
        models.push(model.with_remainder(rem));
    }
    Some(Parallelotope { models, frame: q, radii: rad })
}

/// An orthonormal basis of `R^n`, row-major (`q[i * n + k]` is row `i` of column `k`):
/// the columns of the `n x m` matrix `a` by decreasing norm, orthogonalised twice
/// (modified Gram-Schmidt), then completed with unit vectors where they are dependent.
// The frame is only a guess (soundness takes any invertible one), so plain `f64` square
// roots serve.
#[allow(clippy::disallowed_methods)]
fn orthonormal_frame(a: &[f64], n: usize, m: usize) -> Vec<f64> {
    let column = |k: usize| (0..n).map(|i| a[i * m + k]).collect::<Vec<f64>>();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&x, &y| norm(&column(y)).total_cmp(&norm(&column(x))).then(x.cmp(&y)));
    let scale = order.first().map_or(0.0, |&k| norm(&column(k)));
    let units = (0..n).map(|k| (0..n).map(|i| f64::from(i == k)).collect());
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(n);
    for v in order.into_iter().map(column).chain(units) {
        if basis.len() == n {
            break;
        }
        let before = norm(&v);
        let mut v = v;
        for _ in 0..2 {
            for b in &basis {
                let p: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
                v.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
            }
        }
        let after = norm(&v);
        // A column mostly inside the span so far (or a negligible one) is left to the
        // unit vectors.
        if after.is_finite() && after > 1e-8 * before && after > 1e-300 && before > 1e-12 * scale.min(1.0) {
            basis.push(v.iter().map(|x| x / after).collect());
        }
    }
    let mut q = vec![0.0; n * n];
    for (k, b) in basis.iter().enumerate() {
        for i in 0..n {
            q[i * n + k] = b[i];
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal_and_follows_the_largest_column() {
        let a = [1.0, 1.0, 1e-9, 1.0, 1.0 + 1e-9, 0.0, 0.0, 0.0, 0.0];
        let q = orthonormal_frame(&a, 3, 3);
        for j in 0..3 {
            for k in 0..3 {
                let p: f64 = (0..3).map(|i| q[i * 3 + j] * q[i * 3 + k]).sum();
                assert!((p - f64::from(j == k)).abs() < 1e-12, "{j} {k} {p}");
            }
        }
        let r = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q[0].abs() - r).abs() < 1e-6 && (q[3].abs() - r).abs() < 1e-6);
    }
}
