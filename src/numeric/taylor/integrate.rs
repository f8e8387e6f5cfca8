//! Integration in one variable.

use super::monomial;
use super::polynomial::{ErrorBound, Polynomial, split};
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;

impl TaylorModel {
    /// Models `F(z) = integral from -1 to z_var of f(z_1..s..z_n) ds` for every `f`
    /// modelled by `self`: each term `c z^m z_var^e` becomes
    /// `c/(e+1) (z_var^(e+1) - (-1)^(e+1)) z^m`, and the remainder `I` becomes
    /// `[0, 2] I` (the integration length is `z_var + 1 in [0, 2]`). Terms above the
    /// order move into the remainder. Sound under rounding.
    pub fn integrate(&self, var: usize) -> Result<TaylorModel, TmError> {
        let nvars = self.poly.nvars;
        if var >= nvars {
            return Err(TmError::BadVariable { index: var });
        }
        let mut err = ErrorBound::default();
        let mut raw = Vec::with_capacity(2 * self.poly.terms.len());
        for &(m, c) in &self.poly.terms {
            let e = monomial::exponent(m, var);
            let q = Interval::point(c).checked_div(Interval::point(f64::from(e + 1))).unwrap_or(Interval::ENTIRE);
            let (d, de) = split(q);
            // |z_var^(e+1) - (-1)^(e+1)| <= 2 on the domain
            err.add(de * 2.0);
            raw.push((m + monomial::unit(var), d));
            let base = monomial::without(m, var);
            raw.push((base, if e.is_multiple_of(2) { d } else { -d }));
        }
        let poly = Polynomial::from_unsorted(nvars, raw, &mut err);
        let rem = self.rem * Interval::from_bounds(0.0, 2.0) + err.interval();
        Ok(TaylorModel { poly, rem, order: self.order }.retruncate())
    }
}
