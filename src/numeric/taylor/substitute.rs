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
