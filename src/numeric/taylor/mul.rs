//! Products of Taylor models and scalar multiples.

use super::monomial::{self, Mono};
use super::polynomial::{Accumulated, ErrorBound, Polynomial, split};
use super::tape::{NoTape, Record, Rule, noted};
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;
use crate::numeric::rounding::{add_up, mul_up};
use std::cell::RefCell;

/// Empty slot of the product hash table.
const EMPTY: u32 = u32::MAX;

thread_local! {
    /// Reused slot table of [`TaylorModel::mul`] (contents never outlive one call).
    static SLOTS: RefCell<Vec<u32>> = const { RefCell::new(Vec::new()) };
}

/// Slot of `m` in a table of `2^bits` slots (Fibonacci hashing of the folded key).
fn slot(m: Mono, bits: u32) -> usize {
    let x = (m as u64) ^ ((m >> 64) as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    (x.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - bits)) as usize
}

impl TaylorModel {
    /// Models `f * g` for every `f` modelled by `self` and `g` by `other`: terms above
    /// the order and all rounding errors go into the remainder
    /// `B(p) J + B(q) I + I J + high + err`. Sound under rounding.
    pub fn mul(&self, other: &TaylorModel) -> Result<TaylorModel, TmError> {
        Ok(self.mul_ruled(other, false)?.0)
    }

    /// [`TaylorModel::mul`] and its remainder's rule. With `every_bound` the rule holds
    /// for any operand remainders; otherwise a polynomial's bound is left out (as zero)
    /// where the other operand's remainder is zero, as this product does not need it.
    pub(crate) fn mul_ruled(&self, other: &TaylorModel, every_bound: bool) -> Result<(TaylorModel, Rule), TmError> {
        if self.poly.nvars != other.poly.nvars {
            return Err(TmError::VarCountMismatch { left: self.poly.nvars, right: other.poly.nvars });
        }
        let order = self.order.min(other.order);
        let mut err = ErrorBound::default();
        let p = &self.poly.terms;
        let q = &other.poly.terms;
        // suffix_abs[i] >= sum_{k >= i} |c_k| of `other` (rounded up); terms are graded, so
        // for a fixed left term all right terms from some index on exceed the order.
        let mut suffix_abs = vec![0.0f64; q.len() + 1];
        for i in (0..q.len()).rev() {
            suffix_abs[i] = add_up(suffix_abs[i + 1], q[i].1.abs());
        }
        let mut high_mag = 0.0f64;
        let mut cuts = Vec::with_capacity(p.len());
        let mut products = 0usize;
        for &(m1, c1) in p {
            let d1 = monomial::degree(m1);
            let cut = q.partition_point(|t| d1 + monomial::degree(t.0) <= order);
            cuts.push(cut);
            products += cut;
            // |c1 c2 monomial| <= |c1| |c2| on the domain
            high_mag = add_up(high_mag, mul_up(c1.abs(), suffix_abs[cut]));
        }
        // Products with the same monomial are summed in the order of (left, right) term
        // index.
        let distinct = super::monomial_count(self.poly.nvars, order, products);
        let mut terms: Vec<(Mono, f64)> = Vec::with_capacity(distinct);
        // The products' and sums' rounding errors, bounded a priori (the hot loop).
        let mut rounding = Accumulated::default();
        if products > 0 {
            let bits = (2 * distinct).next_power_of_two().trailing_zeros().max(4);
            let mask = (1usize << bits) - 1;
            SLOTS.with(|cell| {
                let mut slots = cell.borrow_mut();
                slots.clear();
                slots.resize(1 << bits, EMPTY);
                for (&(m1, c1), &cut) in p.iter().zip(&cuts) {
                    for &(m2, c2) in &q[..cut] {
                        let prod = rounding.product(c1, c2);
                        let m = m1 + m2;
                        let mut h = slot(m, bits);
                        loop {
                            let s = slots[h];
                            if s == EMPTY {
                                slots[h] = terms.len() as u32;
                                terms.push((m, prod));
                                break;
                            }
                            let t = &mut terms[s as usize];
                            if t.0 == m {
                                t.1 = rounding.sum(t.1, prod);
                                break;
                            }
                            h = (h + 1) & mask;
                        }
                    }
                }
            });
        }
        err.add(rounding.bound());
        // keys are distinct: the unstable sort is deterministic
        terms.sort_unstable_by_key(|t| t.0);
        let poly = Polynomial::from_sorted_unique(self.poly.nvars, terms, &mut err);
        let high = Interval::from_bounds(-high_mag, high_mag);
        // `B(q) I` vanishes for `I = 0` (and `0 * inf` counts as 0): skip the bound then
        let bp = if other.rem == Interval::ZERO && !every_bound { Interval::ZERO } else { self.poly_bound() };
        let bq = if self.rem == Interval::ZERO && !every_bound { Interval::ZERO } else { other.poly_bound() };
        let rule = Rule::Product { bp, bq, fixed: high + err.interval() };
        let rem = rule.apply(self.rem, other.rem)?;
        Ok((TaylorModel { poly, rem, order }, rule))
    }

    /// Models `f * c` for every `c in c`: `p * mid(c)` plus `B(p) (c - mid) + I c`.
    /// Sound under rounding.
    pub fn mul_interval(&self, c: Interval) -> TaylorModel {
        self.mul_interval_ruled(c).0
    }

    /// [`TaylorModel::mul_interval`] and its remainder's rule.
    pub(crate) fn mul_interval_ruled(&self, c: Interval) -> (TaylorModel, Rule) {
        let (m, _) = split(c);
        let mut err = ErrorBound::default();
        let poly = self.poly.scale(m, &mut err);
        let dev = c - Interval::point(m);
        // `B(p) (c - mid)` vanishes for a point `c` (and `0 * inf` counts as 0)
        let bp = if dev == Interval::ZERO { Interval::ZERO } else { self.poly_bound() };
        let rule = Rule::Scale { c, fixed: bp * dev + err.interval() };
        // (only a Lagrange rule can fail)
        let rem = rule.apply(self.rem, Interval::ZERO).unwrap_or(Interval::ENTIRE);
        (TaylorModel { poly, rem, order: self.order }, rule)
    }

    /// Models `f * c` for the real number `c`. Sound under rounding.
    pub fn mul_scalar(&self, c: f64) -> TaylorModel {
        self.mul_interval(Interval::point(c))
    }

    /// Models `f^n`, `n >= 0`, by repeated squaring. Sound under rounding.
    pub fn powi_nonneg(&self, n: u32) -> Result<TaylorModel, TmError> {
        Ok(self.powi_noted(n, (), &mut NoTape)?.0)
    }

    /// [`TaylorModel::powi_nonneg`] of `self` (noted as `id`), its operations noted on
    /// `rec`.
    pub(crate) fn powi_noted<R: Record>(
        &self,
        n: u32,
        id: R::Id,
        rec: &mut R,
    ) -> Result<(TaylorModel, R::Id), TmError> {
        let one = TaylorModel::constant(self.poly.nvars, self.order, Interval::ONE)?;
        let start = rec.fixed(one.rem);
        let mut result = (one, start);
        let mut base = (self.clone(), id);
        let mut e = n;
        while e > 0 {
            if e & 1 == 1 {
                result = noted(rec, result.0.mul_ruled(&base.0, R::REPLAYED)?, result.1, base.1);
            }
            e >>= 1;
            if e > 0 {
                base = noted(rec, base.0.mul_ruled(&base.0, R::REPLAYED)?, base.1, base.1);
            }
        }
        Ok(result)
    }
}
