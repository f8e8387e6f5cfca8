//! Bernstein approximation with a sound error bound (the ReachNN method).
//!
//! 1. Box: each input model `g_j` has a range inside `mid_j + rad_j [-1, 1]` (when `g_j`
//!    is exactly `c0 + c1 z_k`, `mid_j = c0`, `rad_j = |c1|`; otherwise from its bound).
//!    The network is approximated as a function of `u in [-1, 1]^n`, `x = mid + rad u`.
//! 2. Polynomial: the tensor Bernstein polynomial of degree `d` per input (degree 0 for
//!    inputs with `rad_j = 0`), node values `N(x(u_k))` at `u_k = -1 + 2k/d` evaluated in
//!    plain `f64`, converted to monomials in `u` in plain `f64`. Nothing is claimed about
//!    this step: the stored polynomial `p` (exact `f64` coefficients) is whatever it is,
//!    and its distance to the network is measured soundly next, so coefficient rounding
//!    of the conversion is accounted for automatically.
//! 3. Error: on a grid of sample points `s` (cell centres, covering radius `r_j` per
//!    input computed with upward rounding from the actual `f64` grid),
//!    `|N(x(u)) - p(u)| <= max_s |N(x(s)) - p(s)| + sum_j L_j r_j`, where `N(x(s))` is
//!    interval-evaluated (IBP of the point, input transform included) and `p(s)`
//!    interval-evaluated. `L_j` bounds `|d(N - p)/du_j|` over the box (mean-value
//!    inequality along the segment from `s` to `u`; `N` is Lipschitz, so differentiable
//!    almost everywhere on it): the smaller of `mag(J_j - P_j)` with `J_j` the interval
//!    Jacobian of the network over the box and `P_j` the range of `dp/du_j` over
//!    `[-1, 1]^n`, and `Lf_j + mag(P_j)` with `Lf_j` the smaller of `mag(J_j)` and the
//!    weight-norm bound [`lipschitz_bound`] (in the infinity norm, times `max_j rad_j r_j`
//!    for all inputs together). The model in `u` is `p + [-e, e]`.
//! 4. Composition: `u_j = (g_j - mid_j) / rad_j` as a Taylor model in the cell variables
//!    (its real values lie in `[-1, 1]`, where the bound holds), substituted into `p` in
//!    Taylor-model arithmetic; the error interval is added at the end.

use super::interval::interval_eval;
use super::interval::interval_jacobian_u;
use super::{BoundError, check_inputs};
use crate::nn::{Network, lipschitz_bound};
use crate::numeric::rounding::{add_up, mul_up, sub_up};
use crate::numeric::{Interval, Polynomial, TaylorModel};

/// Largest number of sample points of the error bound (the grid has `s` points per
/// varying input, `s^n <= budget`, `s >= 2`).
pub const BERNSTEIN_SAMPLE_BUDGET: usize = 1024;
/// Largest number of Bernstein coefficients.
const MAX_COEFFICIENTS: usize = 1 << 16;
/// Largest total degree (the Taylor-model order limit).
const MAX_TOTAL_DEGREE: u32 = 100;

/// See the module documentation and [`super::enclose`]. Result order:
/// `max(inputs' order, total degree)`.
pub fn bernstein_enclose(net: &Network, inputs: &[TaylorModel], degree: u32) -> Result<Vec<TaylorModel>, BoundError> {
    let nvars = check_inputs(net, inputs)?;
    let n = net.inputs;
    let (mid, rad, subst) = input_box(inputs, nvars)?;
    let degs: Vec<usize> = rad.iter().map(|&r| if r > 0.0 { degree as usize } else { 0 }).collect();
    let total: u32 = degs.iter().map(|&d| d as u32).sum();
    let count = degs.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d + 1).filter(|&c| c <= MAX_COEFFICIENTS));
    let Some(count) = count else { return Err(BoundError::TooLarge) };
    if total > MAX_TOTAL_DEGREE {
        return Err(BoundError::TooLarge);
    }
    let outs = net.outputs();
    // 2. node values, then monomial coefficients per output
    let mut values = vec![vec![0.0; count]; outs];
    let mut x = vec![0.0; n];
    for (flat, _) in (0..count).enumerate() {
        let mut rest = flat;
        for j in 0..n {
            let k = rest % (degs[j] + 1);
            rest /= degs[j] + 1;
            let u = if degs[j] == 0 { 0.0 } else { -1.0 + 2.0 * k as f64 / degs[j] as f64 };
            x[j] = mid[j] + rad[j] * u;
        }
        for (o, y) in net.eval(&x).into_iter().enumerate() {
            values[o][flat] = y;
        }
    }
    let bases: Vec<Vec<Vec<f64>>> = degs.iter().map(|&d| basis_in_u(d)).collect();
    let mut polys = Vec::with_capacity(outs);
    for v in values {
        let coeffs = to_monomials(v, &degs, &bases);
        let mut terms = Vec::with_capacity(count);
        for (flat, &c) in coeffs.iter().enumerate() {
            if c == 0.0 || !c.is_finite() {
                continue;
            }
            let mut rest = flat;
            let exps: Vec<u32> = degs
                .iter()
                .map(|&d| {
                    let e = rest % (d + 1);
                    rest /= d + 1;
                    e as u32
                })
                .collect();
            terms.push((exps, c));
        }
        // Only the polynomial is kept: the error below is measured against it.
        polys.push(TaylorModel::from_terms(n, total, &terms)?.with_remainder(Interval::ZERO));
    }
    // 3. error bound
    let errors = error_bounds(net, &polys, &mid, &rad, &degs);
    // 4. composition
    let order = inputs.iter().map(TaylorModel::order).fold(total, u32::max);
    let subst: Vec<TaylorModel> = subst.into_iter().map(|t| t.with_order(order)).collect();
    let mut powers: Vec<Vec<TaylorModel>> = Vec::with_capacity(n);
    for (j, u) in subst.iter().enumerate() {
        let mut pw = vec![TaylorModel::constant(nvars, order, Interval::ONE)?];
        for e in 1..=degs[j] {
            let next = pw[e - 1].mul(u)?;
            pw.push(next);
        }
        powers.push(pw);
    }
    let mut out = Vec::with_capacity(outs);
    for (p, e) in polys.iter().zip(errors) {
        let mut acc = TaylorModel::constant(nvars, order, Interval::ZERO)?;
        for (exps, c) in p.poly().terms() {
            let mut term: Option<TaylorModel> = None;
            for (j, &ej) in exps.iter().enumerate() {
                if ej == 0 {
                    continue;
                }
                let f = &powers[j][ej as usize];
                term = Some(match term {
                    None => f.clone(),
                    Some(t) => t.mul(f)?,
                });
            }
            acc = match term {
                None => acc.add_interval(Interval::point(c)),
                Some(t) => acc.add(&t.mul_scalar(c))?,
            };
        }
        out.push(acc.add_interval(Interval::from_bounds(-e, e)));
    }
    Ok(out)
}

/// Per input: `mid_j`, `rad_j` and the model of `u_j = (g_j - mid_j) / rad_j`.
type InputBox = (Vec<f64>, Vec<f64>, Vec<TaylorModel>);

/// Per input: `mid_j`, `rad_j` and the model of `u_j = (g_j - mid_j) / rad_j` in the cell
/// variables (the constant 0 when `rad_j = 0`).
fn input_box(inputs: &[TaylorModel], nvars: usize) -> Result<InputBox, BoundError> {
    let (mut mid, mut rad, mut subst) = (Vec::new(), Vec::new(), Vec::new());
    for g in inputs {
        let order = g.order();
        let terms: Vec<(Vec<u32>, f64)> = g.poly().terms().collect();
        let c0 = g.poly().constant();
        let linear: Vec<&(Vec<u32>, f64)> = terms.iter().filter(|(e, _)| e.iter().any(|&x| x > 0)).collect();
        // exactly c0 + c1 z_k: u = sign(c1) z_k, no rounding
        if g.remainder() == Interval::ZERO && linear.len() == 1 && linear[0].0.iter().sum::<u32>() == 1 {
            let (exps, c1) = linear[0];
            if let Some(k) = exps.iter().position(|&x| x == 1) {
                let v = TaylorModel::variable(nvars, order, k)?;
                mid.push(c0);
                rad.push(c1.abs());
                subst.push(if *c1 < 0.0 { v.neg() } else { v });
                continue;
            }
        }
        let b = g.bound();
        let m = b.mid();
        let r = sub_up(b.hi(), m).max(sub_up(m, b.lo()));
        mid.push(m);
        rad.push(r);
        if r > 0.0 {
            let inv = Interval::point(r).recip().map_err(|_| BoundError::Unbounded { input: mid.len() - 1 })?;
            subst.push(g.add_interval(-Interval::point(m)).mul_interval(inv));
        } else {
            subst.push(TaylorModel::constant(nvars, order, Interval::ZERO)?);
        }
    }
    Ok((mid, rad, subst))
}

/// Row `k` holds the monomial coefficients (in `u`, degree `e` at index `e`) of
/// `C(d, k) ((1 + u)/2)^k ((1 - u)/2)^(d - k)`. Plain `f64` (no claim).
fn basis_in_u(d: usize) -> Vec<Vec<f64>> {
    let mut binom = vec![1.0f64; d + 1];
    for k in 1..=d {
        binom[k] = binom[k - 1] * (d + 1 - k) as f64 / k as f64;
    }
    (0..=d)
        .map(|k| {
            let mut p = vec![binom[k]];
            for step in 0..d {
                let sign = if step < k { 1.0 } else { -1.0 };
                let mut q = vec![0.0; p.len() + 1];
                for (e, &c) in p.iter().enumerate() {
                    q[e] += 0.5 * c;
                    q[e + 1] += sign * 0.5 * c;
                }
                p = q;
            }
            p
        })
        .collect()
}

/// Contracts the Bernstein values (tensor index `k`) with the per-dimension basis matrices
/// into monomial coefficients (tensor index `e`), one dimension at a time. Plain `f64`.
fn to_monomials(mut t: Vec<f64>, degs: &[usize], bases: &[Vec<Vec<f64>>]) -> Vec<f64> {
    let mut stride = 1;
    for (j, &d) in degs.iter().enumerate() {
        let len = d + 1;
        if d > 0 {
            let mut next = vec![0.0; t.len()];
            for (flat, slot) in next.iter_mut().enumerate() {
                let e = (flat / stride) % len;
                let base = flat - e * stride;
                *slot = (0..len).map(|k| bases[j][k][e] * t[base + k * stride]).sum();
            }
            t = next;
        }
        stride *= len;
    }
    t
}

/// The sound error bound `e_i` with `|N_i(x(u)) - p_i(u)| <= e_i` on `[-1, 1]^n`.
fn error_bounds(net: &Network, polys: &[TaylorModel], mid: &[f64], rad: &[f64], degs: &[usize]) -> Vec<f64> {
    let n = mid.len();
    let active = degs.iter().filter(|&&d| d > 0).count();
    let mut s = 2usize;
    // With no active input (a point cell) one sample is the whole grid: (s + 1)^0 = 1 would
    // never exceed the budget.
    while active > 0 && (s + 1).checked_pow(active as u32).is_some_and(|t| t <= BERNSTEIN_SAMPLE_BUDGET) {
        s += 1;
    }
    let grid: Vec<f64> = (0..s).map(|q| -1.0 + (2 * q + 1) as f64 / s as f64).collect();
    // covering radius of the actual f64 grid in [-1, 1]
    let mut cover = sub_up(grid[0], -1.0).max(sub_up(1.0, grid[s - 1]));
    for w in grid.windows(2) {
        cover = cover.max(mul_up(sub_up(w[1], w[0]), 0.5));
    }
    let per_dim: Vec<usize> = degs.iter().map(|&d| if d > 0 { s } else { 1 }).collect();
    let r: Vec<f64> = degs.iter().map(|&d| if d > 0 { cover } else { 0.0 }).collect();
    let total: usize = per_dim.iter().product();
    let outs = polys.len();
    let mut sampled = vec![0.0f64; outs];
    let mut u = vec![0.0; n];
    let mut ui = vec![Interval::ZERO; n];
    let mut x = vec![Interval::ZERO; n];
    for flat in 0..total {
        let mut rest = flat;
        for j in 0..n {
            let q = rest % per_dim[j];
            rest /= per_dim[j];
            u[j] = if per_dim[j] == 1 { 0.0 } else { grid[q] };
            ui[j] = Interval::point(u[j]);
            x[j] = Interval::point(mid[j]) + Interval::point(rad[j]) * ui[j];
        }
        let f = interval_eval(net, &x);
        for (o, p) in polys.iter().enumerate() {
            let d = (f[o] - p.poly().eval_interval(&ui)).mag();
            sampled[o] = sampled[o].max(d);
        }
    }
    // Lipschitz parts
    let boxed: Vec<Interval> = mid.iter().zip(rad).map(|(&m, &r)| Interval::centered(m, r)).collect();
    let jac = interval_jacobian_u(net, &boxed, rad);
    let global = {
        let step = rad.iter().zip(&r).fold(0.0f64, |acc, (&ra, &rj)| acc.max(mul_up(ra, rj)));
        mul_up(lipschitz_bound(net), step)
    };
    (0..outs)
        .map(|o| {
            let dp: Vec<Interval> = (0..n).map(|j| derivative_range(polys[o].poly(), j)).collect();
            // mean value form of f - p: its derivative lies in J_f(box) - J_p(box)
            let diff = (0..n).fold(0.0, |acc, j| add_up(acc, mul_up((jac[o][j] - dp[j]).mag(), r[j])));
            // separate Lipschitz bounds of f (interval Jacobian or weight norms) and p
            let local = jac[o].iter().zip(&r).fold(0.0, |acc, (d, &rj)| add_up(acc, mul_up(d.mag(), rj)));
            let lf = if local.is_nan() { global } else { local.min(global) };
            let lp = (0..n).fold(0.0, |acc, j| add_up(acc, mul_up(dp[j].mag(), r[j])));
            let separate = add_up(lf, lp);
            let lip = if diff.is_nan() { separate } else { diff.min(separate) };
            let e = add_up(sampled[o], lip);
            if e.is_nan() { f64::INFINITY } else { e }
        })
        .collect()
}

/// Encloses `dp/du_j` over `[-1, 1]^n`. Sound under rounding.
fn derivative_range(p: &Polynomial, j: usize) -> Interval {
    let mut terms = Vec::new();
    let mut err = 0.0f64;
    for (mut exps, c) in p.terms() {
        let e = exps[j];
        if e == 0 {
            continue;
        }
        let v = Interval::point(c) * Interval::point(e as f64);
        let m = v.mid();
        err = add_up(err, sub_up(v.hi(), m).max(sub_up(m, v.lo())));
        exps[j] = e - 1;
        terms.push((exps, m));
    }
    if terms.is_empty() {
        return Interval::ZERO;
    }
    match TaylorModel::from_terms(p.nvars(), MAX_TOTAL_DEGREE, &terms) {
        Ok(d) => d.widen_remainder(err).bound(),
        Err(_) => Interval::ENTIRE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_a_partition_of_unity_and_contraction_reproduces_linear_functions() {
        for d in 1..6 {
            let b = basis_in_u(d);
            let mut sum = vec![0.0; d + 1];
            for row in &b {
                for (s, c) in sum.iter_mut().zip(row) {
                    *s += c;
                }
            }
            assert!((sum[0] - 1.0).abs() < 1e-12 && sum[1..].iter().all(|c| c.abs() < 1e-12), "{d}: {sum:?}");
        }
        // f(u0, u1) = 2 + 3 u0 - u1 at the nodes of degree (2, 3): Bernstein reproduces it.
        let degs = [2usize, 3];
        let mut vals = Vec::new();
        for k1 in 0..4 {
            for k0 in 0..3 {
                let (u0, u1) = (-1.0 + k0 as f64, -1.0 + 2.0 * k1 as f64 / 3.0);
                vals.push(2.0 + 3.0 * u0 - u1);
            }
        }
        let bases: Vec<_> = degs.iter().map(|&d| basis_in_u(d)).collect();
        let c = to_monomials(vals, &degs, &bases);
        let want = |flat: usize| match flat {
            0 => 2.0,
            1 => 3.0,
            3 => -1.0,
            _ => 0.0,
        };
        for (flat, v) in c.iter().enumerate() {
            assert!((v - want(flat)).abs() < 1e-12, "coefficient {flat}: {v}");
        }
    }

    #[test]
    fn derivative_range_encloses_the_derivative() {
        let p = TaylorModel::from_terms(2, 6, &[(vec![2, 1], 0.3), (vec![1, 0], -0.7), (vec![0, 3], 0.1)]).unwrap();
        // dp/du0 = 0.6 u0 u1 - 0.7 in [-1.3, -0.1]
        let d = derivative_range(p.poly(), 0);
        assert!(d.lo() <= -1.3 && d.hi() >= -0.1 && d.width_up() < 1.3, "{d}");
        let d1 = derivative_range(p.poly(), 1);
        // 0.3 u0^2 + 0.3 u1^2 in [0, 0.6]
        assert!(d1.lo() <= 0.0 && d1.hi() >= 0.6, "{d1}");
    }
}
