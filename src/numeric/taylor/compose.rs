//! Composition `f(g)` of a univariate function with a Taylor model.

use super::univariate::Univariate;
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;

impl TaylorModel {
    /// Models `f(g)` for every `g` modelled by `self`.
    ///
    /// With `c` the constant coefficient and `h = g - c` (a model with zero constant
    /// term), `f(c + h) = sum_{k <= K} f^(k)(c)/k! h^k + f^(K+1)(xi)/(K+1)! h^(K+1)` with
    /// `xi` between `c` and `c + h`, hence in the range `B = c + B(h)`. The first sum is
    /// evaluated in Taylor-model arithmetic with interval coefficients, the Lagrange term
    /// is bounded by interval arithmetic over `B`. `K` is the model's order. Sound under
    /// rounding. [`TmError::Domain`] / [`TmError::DivByZero`] when `B` leaves the domain of
    /// `f`.
    pub fn compose(&self, f: Univariate) -> Result<TaylorModel, TmError> {
        let k_max = self.order as usize;
        let c = self.poly.constant();
        let h = self.add_interval(-Interval::point(c));
        let hb = h.bound();
        let range = Interval::point(c) + hb;
        let lagrange = f.coefficients(range, k_max + 1).map_err(|e| match f {
            Univariate::Recip => TmError::DivByZero,
            _ => TmError::Domain(e),
        })?;
        let at_c = f.coefficients(Interval::point(c), k_max)?;
        let nvars = self.poly.nvars;
        let mut result = TaylorModel::constant(nvars, self.order, at_c[0])?;
        let mut hk = TaylorModel::constant(nvars, self.order, Interval::ONE)?;
        for a_k in at_c.iter().skip(1) {
            hk = hk.mul(&h)?;
            result = result.add(&hk.mul_interval(*a_k))?;
        }
        let tail = lagrange[k_max + 1] * hb.powi_nonneg(self.order + 1);
        Ok(result.add_interval(tail))
    }

    /// Models `1 / g`; [`TmError::DivByZero`] when the range of `g` contains zero.
    pub fn recip(&self) -> Result<TaylorModel, TmError> {
        self.compose(Univariate::Recip)
    }

    /// Models `f / g`. Sound under rounding.
    pub fn div(&self, other: &TaylorModel) -> Result<TaylorModel, TmError> {
        self.mul(&other.recip()?)
    }
}
