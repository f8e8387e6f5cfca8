//! Sums, differences, negation and interval offsets of Taylor models.

use super::polynomial::{ErrorBound, Polynomial};
use super::tape::Rule;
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
        Ok(self.add_ruled(other)?.0)
    }

    /// [`TaylorModel::add`] and its remainder's rule (the sum's rounding and the terms
    /// above the order are fixed).
    pub(crate) fn add_ruled(&self, other: &TaylorModel) -> Result<(TaylorModel, Rule), TmError> {
        same_vars(self, other)?;
        let mut err = ErrorBound::default();
        let poly = self.poly.merge_add(&other.poly.terms, &mut err);
        let order = self.order.min(other.order);
        let mut tm = TaylorModel { poly, rem: Interval::ZERO, order };
        let rule = Rule::Sum(err.interval() + tm.split_high());
        tm.rem = rule.apply(self.rem, other.rem)?;
        Ok((tm, rule))
    }

    /// Models `f - g`. Sound under rounding.
    pub fn sub(&self, other: &TaylorModel) -> Result<TaylorModel, TmError> {
        self.add(&other.neg())
    }

    /// Models `-f` (exact; its rule is [`Rule::Neg`]).
    pub fn neg(&self) -> TaylorModel {
        let terms = self.poly.terms.iter().map(|&(m, c)| (m, -c)).collect();
        TaylorModel { poly: Polynomial { nvars: self.poly.nvars, terms }, rem: -self.rem, order: self.order }
    }

    /// Models `f + c` for every `c in c`. Sound under rounding.
    pub fn add_interval(&self, c: Interval) -> TaylorModel {
        self.add_interval_ruled(c).0
    }

    /// [`TaylorModel::add_interval`] and its remainder's rule.
    pub(crate) fn add_interval_ruled(&self, c: Interval) -> (TaylorModel, Rule) {
        let (m, e) = super::polynomial::split(c);
        let mut err = ErrorBound::default();
        err.add(e);
        let poly = self.poly.merge_add(&[(0, m)], &mut err);
        let rule = Rule::Shift(err.interval());
        // (only a Lagrange rule can fail)
        let rem = rule.apply(self.rem, Interval::ZERO).unwrap_or(Interval::ENTIRE);
        (TaylorModel { poly, rem, order: self.order }, rule)
    }

    /// Drops the terms above the order and returns a bound of their sum.
    pub(crate) fn split_high(&mut self) -> Interval {
        if self.poly.degree() <= self.order {
            return Interval::ZERO;
        }
        let high = self.poly.high_part_bound(self.order);
        self.poly.truncate(self.order);
        high
    }

    /// Moves terms above the order into the remainder.
    pub(crate) fn retruncate(mut self) -> TaylorModel {
        let high = self.split_high();
        if high != Interval::ZERO {
            self.rem = self.rem + high;
        }
        self
    }
}
