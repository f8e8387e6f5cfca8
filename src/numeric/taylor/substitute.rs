//! Substitution of a value or an interval for one variable.

use super::monomial;
use super::polynomial::{ErrorBound, Polynomial, split};
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;

impl TaylorModel {
    /// Models `f` restricted to `z_var in v` (for a sub-interval `v` of `[-1, 1]`): each
    /// term `c z^m z_var^e` becomes `mid(c v^e) z^m` and the deviation goes into the
    /// remainder. The result does not depend on `z_var` any more (it keeps the variable
    /// count). For a point `v` this is evaluation at `z_var = v`. Sound under rounding.
    /// [`TmError::OutsideDomain`] unless `v` is inside `[-1, 1]` (the remainder is only
    /// valid there).
    pub fn substitute(&self, var: usize, v: Interval) -> Result<TaylorModel, TmError> {
        let nvars = self.poly.nvars;
        if var >= nvars {
            return Err(TmError::BadVariable { index: var });
        }
        if !Interval::UNIT.encloses(v) {
            return Err(TmError::OutsideDomain);
        }
        let mut err = ErrorBound::default();
        let mut dev = Interval::ZERO;
        let mut raw = Vec::with_capacity(self.poly.terms.len());
        for &(m, c) in &self.poly.terms {
            let e = monomial::exponent(m, var);
            let base = monomial::without(m, var);
            if e == 0 {
                raw.push((m, c));
                continue;
            }
            let val = Interval::point(c) * v.powi_nonneg(e);
            let (d, de) = split(val);
            // deviation of c v^e from d times the monomial's range
            dev = dev + Interval::from_bounds(-de, de) * monomial::range(base);
            raw.push((base, d));
        }
        let poly = Polynomial::from_unsorted(nvars, raw, &mut err);
        Ok(TaylorModel { poly, rem: self.rem + dev + err.interval(), order: self.order })
    }
}

impl TaylorModel {
    /// Models `f` on one half of its domain along `var`, re-parametrised over the whole
    /// of it: `f(.., (z_var + 1) / 2, ..)` for the upper half (`z_var` in `[0, 1]`),
    /// `f(.., (z_var - 1) / 2, ..)` for the lower. Each term `c z^m z_var^e` expands to
    /// `c 2^-e sum_j C(e, j) (+-1)^(e - j) z^m z_var^j` (no degree grows, so nothing is
    /// truncated); the remainder, valid on the whole domain, is valid on the half, and
    /// the products' and sums' rounding joins it. Sound under rounding.
    pub fn halve(&self, var: usize, upper: bool) -> Result<TaylorModel, TmError> {
        let nvars = self.poly.nvars;
        if var >= nvars {
            return Err(TmError::BadVariable { index: var });
        }
        let mut err = ErrorBound::default();
        let mut raw = Vec::with_capacity(self.poly.terms.len());
        for &(m, c) in &self.poly.terms {
            let e = monomial::exponent(m, var);
            if e == 0 {
                raw.push((m, c));
                continue;
            }
            let base = monomial::without(m, var);
            // 2^-e, exactly (halving is exact far above the subnormals)
            let scale = (0..e).fold(1.0f64, |s, _| s * 0.5);
            let mut binom: u128 = 1;
            for j in 0..=e {
                if j > 0 {
                    // exact: C(e, j - 1) (e - j + 1) = C(e, j) j, below 2^127 for e <= 100
                    binom = binom * u128::from(e - j + 1) / u128::from(j);
                }
                let sign = if upper || (e - j).is_multiple_of(2) { 1.0 } else { -1.0 };
                let w = binom as f64;
                let (d, de) = if w as u128 == binom {
                    super::polynomial::mul_err(c, sign * w * scale)
                } else {
                    let wi = Interval::from_bounds(w.next_down(), w.next_up()) * Interval::point(sign * scale);
                    split(Interval::point(c) * wi)
                };
                err.add(de);
                raw.push((monomial::times_power(base, var, j), d));
            }
        }
        let poly = Polynomial::from_unsorted(nvars, raw, &mut err);
        Ok(TaylorModel { poly, rem: self.rem + err.interval(), order: self.order })
    }
}
