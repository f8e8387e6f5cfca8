//! Sums, differences, negation and interval offsets of Taylor models.

use super::polynomial::{ErrorBound, Polynomial};
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;

fn same_vars(a: &TaylorModel, b: &TaylorModel) -> Result<(), TmError> {
    if a.poly.nvars == b.poly.nvars {
        Ok(())
    } else {
        Err(TmError::VarCountMismatch { left: a.poly.nvars, right: b.poly.nvars })
    }
}

impl TaylorModel {
    /// Models `f + g` for every `f` modelled by `self` and `g` by `other`. Sound under
    /// rounding. The order is the smaller of the two.
    pub fn add(&self, other: &TaylorModel) -> Result<TaylorModel, TmError> {
        same_vars(self, other)?;
        let mut err = ErrorBound::default();
        let poly = self.poly.merge_add(&other.poly.terms, &mut err);
        let order = self.order.min(other.order);
        let tm = TaylorModel { poly, rem: self.rem + other.rem + err.interval(), order };
        Ok(tm.retruncate())
    }

    /// Models `f - g`. Sound under rounding.
    pub fn sub(&self, other: &TaylorModel) -> Result<TaylorModel, TmError> {
        self.add(&other.neg())
    }

    /// Models `-f` (exact).
    pub fn neg(&self) -> TaylorModel {
        let terms = self.poly.terms.iter().map(|&(m, c)| (m, -c)).collect();
        TaylorModel { poly: Polynomial { nvars: self.poly.nvars, terms }, rem: -self.rem, order: self.order }
    }

    /// Models `f + c` for every `c in c`. Sound under rounding.
    pub fn add_interval(&self, c: Interval) -> TaylorModel {
        let (m, e) = super::polynomial::split(c);
        let mut err = ErrorBound::default();
        err.add(e);
        let poly = self.poly.merge_add(&[(0, m)], &mut err);
        TaylorModel { poly, rem: self.rem + err.interval(), order: self.order }
    }

    /// Moves terms above the order into the remainder.
    pub(crate) fn retruncate(mut self) -> TaylorModel {
        if self.poly.degree() > self.order {
            let high = self.poly.high_part_bound(self.order);
            self.poly.truncate(self.order);
            self.rem = self.rem + high;
        }
        self
    }
}
