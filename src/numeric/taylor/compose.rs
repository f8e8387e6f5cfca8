//! Composition `f(g)` of a univariate function with a Taylor model.

use super::tape::{NoTape, Record, Rule, lagrange_tail, noted};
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
    /// is bounded by interval arithmetic over `B` and joins the remainder (so the
    /// polynomial does not depend on `g`'s remainder, see `tape`). `K` is the model's
    /// order. Sound under rounding. [`TmError::Domain`] / [`TmError::DivByZero`] when `B`
    /// leaves the domain of `f`.
    pub fn compose(&self, f: Univariate) -> Result<TaylorModel, TmError> {
        Ok(self.compose_noted(f, (), &mut NoTape)?.0)
    }

    /// [`TaylorModel::compose`] of `self` (noted as `id`), its operations noted on `rec`.
    pub(crate) fn compose_noted<R: Record>(
        &self,
        f: Univariate,
        id: R::Id,
        rec: &mut R,
    ) -> Result<(TaylorModel, R::Id), TmError> {
        let order = self.order;
        let c = self.poly.constant();
        let h = noted(rec, self.add_interval_ruled(-Interval::point(c)), id, id);
        let bh = h.0.poly_bound();
        // the Lagrange term first: it fails where `f` is undefined on the range
        let tail = lagrange_tail(f, c, bh + h.0.rem, order)?;
        let at_c = f.coefficients(Interval::point(c), order as usize)?;
        let nvars = self.poly.nvars;
        let first = TaylorModel::constant(nvars, order, at_c[0])?;
        let one = TaylorModel::constant(nvars, order, Interval::ONE)?;
        let (i_first, i_one) = (rec.fixed(first.rem), rec.fixed(one.rem));
        let mut result = (first, i_first);
        let mut hk = (one, i_one);
        for a_k in at_c.iter().skip(1) {
            hk = noted(rec, hk.0.mul_ruled(&h.0, R::REPLAYED)?, hk.1, h.1);
            let term = noted(rec, hk.0.mul_interval_ruled(*a_k), hk.1, hk.1);
            result = noted(rec, result.0.add_ruled(&term.0)?, result.1, term.1);
        }
        let rule = Rule::Lagrange { f, c, bh, order };
        let (mut model, i_result) = result;
        // `rule.apply(model.rem, h.rem)`, with the tail computed once
        model.rem = model.rem + tail;
        Ok((model, rec.op(rule, i_result, h.1)))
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
