//! Integration in one variable.

use super::monomial;
use super::polynomial::{ErrorBound, Polynomial};
use super::tape::Rule;
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;

/// The least positive subnormal, `2^-1074`.
const TINY: f64 = f64::MIN_POSITIVE * f64::EPSILON;

impl TaylorModel {
    /// Models `F(z) = integral from -1 to z_var of f(z_1..s..z_n) ds` for every `f`
    /// modelled by `self`: each term `c z^m z_var^e` becomes
    /// `c/(e+1) (z_var^(e+1) - (-1)^(e+1)) z^m`, and the remainder `I` becomes
    /// `[0, 2] I` (the integration length is `z_var + 1 in [0, 2]`). Terms above the
    /// order move into the remainder. Sound under rounding.
    pub fn integrate(&self, var: usize) -> Result<TaylorModel, TmError> {
        Ok(self.integrate_ruled(var)?.0)
    }

    /// [`TaylorModel::integrate`] and its remainder's rule.
    pub(crate) fn integrate_ruled(&self, var: usize) -> Result<(TaylorModel, Rule), TmError> {
        let nvars = self.poly.nvars;
        if var >= nvars {
            return Err(TmError::BadVariable { index: var });
        }
        let mut err = ErrorBound::default();
        let mut raw = Vec::with_capacity(2 * self.poly.terms.len());
        for &(m, c) in &self.poly.terms {
            let e = monomial::exponent(m, var);
            let d = c / f64::from(e + 1);
            if e > 0 {
                // |c/(e+1) - d| <= u |c/(e+1)| <= 2u |d| for a normal quotient and <= 2^-1075
                // below (u = 2^-53), times |z_var^(e+1) - (-1)^(e+1)| <= 2 on the domain:
                // a bound without a directed-rounding division per term.
                err.add(d.abs() * (2.0 * f64::EPSILON));
                err.add(4.0 * TINY);
            }
            raw.push((m + monomial::unit(var), d));
            let base = monomial::without(m, var);
            raw.push((base, if e.is_multiple_of(2) { d } else { -d }));
        }
        let poly = Polynomial::from_unsorted(nvars, raw, &mut err);
        let mut tm = TaylorModel { poly, rem: Interval::ZERO, order: self.order };
        let rule = Rule::Scale { c: Interval::from_bounds(0.0, 2.0), fixed: err.interval() + tm.split_high() };
        tm.rem = rule.apply(self.rem, Interval::ZERO)?;
        Ok((tm, rule))
    }
}
