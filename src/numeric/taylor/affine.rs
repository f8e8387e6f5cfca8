//! Affine images `y = W x + b` of Taylor models under an `f64` matrix, as dense dot
//! products over the union of the models' monomials: a wide network layer is `10^4`
//! weight-times-model products, which one sparse model sum per weight makes the
//! dominant cost of a closed-loop step.
//!
//! Each `x_j` may also carry coefficients on shared unknowns `e_s in [-1, 1]` (the
//! relaxation symbols of a network bound); they are combined by the same dot products.
//!
//! Soundness: every output coefficient is a round-to-nearest dot product of `n <= cols + 1`
//! terms (the bias included), whose error is at most `g T + 2 n 2^-1074` with
//! `g = 2 n u >= n u / (1 - n u)` and `T` the exact sum of the terms' magnitudes (Higham,
//! *Accuracy and Stability*, eq. 3.5, plus the underflow of each product). `T` is bounded
//! by the computed sum of the rounded magnitudes, `T <= T^ (1 + 2 g) (1 + 2 u)`. Each
//! coefficient multiplies a monomial or an unknown of magnitude at most 1, so the errors
//! of a row, summed with upward rounding, bound its error and join its remainder. The
//! remainders combine in interval arithmetic.

use super::TmError;
use super::model::TaylorModel;
use super::monomial::Mono;
use super::polynomial::Polynomial;
use crate::numeric::Interval;
use crate::numeric::rounding::{add_up, mul_up};

/// One output of [`affine_image`]: `y_i = model(z) + sum_s shared[s] e_s`.
#[derive(Clone, Debug)]
pub struct AffineRow {
    /// The Taylor model in the domain variables.
    pub model: TaylorModel,
    /// The coefficients on the shared unknowns.
    pub shared: Vec<f64>,
}

/// The rows `y_i = bias[i] + sum_j weights[i * cols + j] x_j`, where `x_j` is
/// `xs[j] + sum_s shared[j][s] e_s` (`shared` empty: no shared unknowns; shorter rows are
/// padded with zeros). Every model must have `nvars` variables; the results have order
/// `order` (higher terms of the inputs are bounded into the remainder).
pub fn affine_image(
    nvars: usize,
    order: u32,
    weights: &[f64],
    bias: &[f64],
    xs: &[TaylorModel],
    shared: &[Vec<f64>],
) -> Result<Vec<AffineRow>, TmError> {
    let cols = xs.len();
    if weights.len() != bias.len() * cols || !(shared.is_empty() || shared.len() == cols) {
        return Err(TmError::BadVariable { index: weights.len() });
    }
    if let Some(x) = xs.iter().find(|x| x.nvars() != nvars) {
        return Err(TmError::VarCountMismatch { left: nvars, right: x.nvars() });
    }
    let mut monos: Vec<Mono> = xs.iter().flat_map(|x| x.poly.terms.iter().map(|t| t.0)).collect();
    monos.push(0);
    monos.sort_unstable();
    monos.dedup();
    let nshared = shared.iter().map(Vec::len).max().unwrap_or(0);
    let width = monos.len() + nshared;
    // Row j of the dense matrix: x_j's coefficients over `monos`, then over the unknowns.
    let mut dense = vec![0.0; cols * width];
    for (j, x) in xs.iter().enumerate() {
        let row = &mut dense[j * width..(j + 1) * width];
        for &(m, c) in &x.poly.terms {
            // `monos` holds every monomial of every model
            if let Ok(k) = monos.binary_search(&m) {
                row[k] = c;
            }
        }
        if let Some(g) = shared.get(j) {
            row[monos.len()..monos.len() + g.len()].copy_from_slice(g);
        }
    }
    let growth = error_growth(cols + 1);
    let mut out = Vec::with_capacity(bias.len());
    let (mut acc, mut mag) = (vec![0.0; width], vec![0.0; width]);
    for (i, &b) in bias.iter().enumerate() {
        acc.fill(0.0);
        mag.fill(0.0);
        // monos[0] is the constant monomial
        acc[0] = b;
        mag[0] = b.abs();
        let mut rem = Interval::ZERO;
        for (j, &w) in weights[i * cols..(i + 1) * cols].iter().enumerate() {
            if w == 0.0 {
                continue;
            }
            for ((a, m), &c) in acc.iter_mut().zip(mag.iter_mut()).zip(&dense[j * width..(j + 1) * width]) {
                let p = w * c;
                *a += p;
                *m += p.abs();
            }
            rem = rem + Interval::point(w) * xs[j].rem;
        }
        let mut total = 0.0;
        for (a, m) in acc.iter_mut().zip(&mag) {
            if !a.is_finite() || !m.is_finite() {
                *a = 0.0;
                total = f64::INFINITY;
            } else {
                total = add_up(total, *m);
            }
        }
        let err = growth.map_or(f64::INFINITY, |(g, tiny)| add_up(mul_up(total, g), mul_up(width as f64, tiny)));
        let terms = monos.iter().zip(&acc[..monos.len()]).filter(|t| *t.1 != 0.0).map(|(m, c)| (*m, *c)).collect();
        let model =
            TaylorModel { poly: Polynomial { nvars, terms }, rem: rem + Interval::from_bounds(-err, err), order };
        out.push(AffineRow { model: model.retruncate(), shared: acc[monos.len()..].to_vec() });
    }
    Ok(out)
}

/// For dot products of `n` terms: the factor `G` with error `<= G T^ + tiny` for the
/// computed magnitude sum `T^` of one coefficient, and that `tiny` (see the module
/// documentation); `None` when `n u` is too large for the bound.
fn error_growth(n: usize) -> Option<(f64, f64)> {
    const U: f64 = f64::EPSILON / 2.0;
    const TINY: f64 = f64::MIN_POSITIVE * f64::EPSILON; // 2^-1074
    let n = n as f64;
    if n * U >= 0.25 {
        return None;
    }
    let g = mul_up(2.0 * n, U);
    let t = mul_up(add_up(1.0, 2.0 * g), add_up(1.0, 2.0 * U));
    Some((mul_up(g, t), mul_up(2.0 * n, TINY)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(nvars: usize, terms: Vec<(Mono, f64)>, rem: Interval) -> TaylorModel {
        TaylorModel { poly: Polynomial { nvars, terms }, rem, order: 3 }
    }

    #[test]
    fn matches_the_sparse_sum_and_encloses_exact_values() {
        // x0 = 0.1 + 0.3 z0 + [-1e-3, 1e-3], x1 = -0.7 z0 + 0.2 z1^2 (mono encoding from the
        // models' own constructors)
        let z =
            TaylorModel::from_box(&[Interval::from_bounds(-1.0, 1.0), Interval::from_bounds(-1.0, 1.0)], 3).unwrap();
        let x0 = z[0].mul_scalar(0.3).add_interval(Interval::from_bounds(0.1 - 1e-3, 0.1 + 1e-3));
        let x1 = z[0].mul_scalar(-0.7).add(&z[1].mul(&z[1]).unwrap().mul_scalar(0.2)).unwrap();
        let w = [0.1, 3.0, -2.5, 1e-3];
        let b = [0.5, -1.0 / 3.0];
        let rows = affine_image(2, 3, &w, &b, &[x0.clone(), x1.clone()], &[vec![0.25], vec![]]).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].shared, vec![0.025]);
        assert_eq!(rows[1].shared, vec![-0.625]);
        for (i, row) in rows.iter().enumerate() {
            let sparse =
                x0.mul_scalar(w[2 * i]).add(&x1.mul_scalar(w[2 * i + 1])).unwrap().add_interval(Interval::point(b[i]));
            // same polynomial up to rounding, remainder at least the input's share
            for (p, q) in row.model.poly.terms.iter().zip(&sparse.poly.terms) {
                assert_eq!(p.0, q.0);
                assert!((p.1 - q.1).abs() <= 1e-15);
            }
            assert!(row.model.rem.width_up() >= 2e-3 * w[2 * i].abs());
            // every point of the domain: the exact value lies in the model
            for k in 0..=20 {
                let z0 = -1.0 + 0.1 * k as f64;
                let z1 = 0.3 - 0.05 * k as f64;
                let v0 = 0.1 + 0.3 * z0;
                let v1 = -0.7 * z0 + 0.2 * z1 * z1;
                let y = b[i] + w[2 * i] * v0 + w[2 * i + 1] * v1;
                let e = row.model.eval(&[Interval::point(z0), Interval::point(z1)]);
                assert!(e.lo() - 1e-12 <= y && y <= e.hi() + 1e-12, "{y} not in {e:?}");
            }
        }
    }

    #[test]
    fn rounding_of_cancelling_terms_is_in_the_remainder() {
        // 1e16 + 1 - 1e16 is 0 in f64 but 1 exactly: the error bound must cover it
        let one = model(1, vec![(0, 1.0)], Interval::ZERO);
        let rows = affine_image(1, 3, &[1e16, 1.0, -1e16], &[0.0], &[one.clone(), one.clone(), one], &[]).unwrap();
        let m = &rows[0].model;
        assert!(m.eval(&[Interval::ZERO]).encloses(Interval::point(1.0)), "{m:?}");
    }

    #[test]
    fn overflow_gives_an_infinite_remainder_not_a_wrong_model() {
        let big = model(1, vec![(0, f64::MAX)], Interval::ZERO);
        let rows = affine_image(1, 3, &[2.0, 2.0], &[0.0], &[big.clone(), big], &[]).unwrap();
        assert!(rows[0].model.rem.width_up().is_infinite());
    }

    #[test]
    fn shape_errors_are_values() {
        let one = model(1, vec![(0, 1.0)], Interval::ZERO);
        assert!(affine_image(1, 3, &[1.0, 2.0], &[0.0], std::slice::from_ref(&one), &[]).is_err());
        assert!(affine_image(2, 3, &[1.0], &[0.0], std::slice::from_ref(&one), &[]).is_err());
    }
}
