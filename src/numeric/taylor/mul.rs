//! Products of Taylor models and scalar multiples.

use super::monomial::{self, Mono};
use super::polynomial::{ErrorBound, Polynomial, mul_err, split};
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;
use crate::numeric::rounding::{add_up, mul_up};

impl TaylorModel {
    /// Models `f * g` for every `f` modelled by `self` and `g` by `other`: terms above
    /// the order and all rounding errors go into the remainder
    /// `B(p) J + B(q) I + I J + high + err`. Sound under rounding.
    pub fn mul(&self, other: &TaylorModel) -> Result<TaylorModel, TmError> {
        if self.poly.nvars != other.poly.nvars {
            return Err(TmError::VarCountMismatch { left: self.poly.nvars, right: other.poly.nvars });
        }
        let order = self.order.min(other.order);
        let mut err = ErrorBound::default();
        let q = &other.poly.terms;
        // suffix_abs[i] >= sum_{k >= i} |c_k| of `other` (rounded up); terms are graded, so
        // for a fixed left term all right terms from some index on exceed the order.
        let mut suffix_abs = vec![0.0f64; q.len() + 1];
        for i in (0..q.len()).rev() {
            suffix_abs[i] = add_up(suffix_abs[i + 1], q[i].1.abs());
        }
        let mut high_mag = 0.0f64;
        let mut raw: Vec<(Mono, f64)> = Vec::with_capacity(self.poly.terms.len() * q.len());
        for &(m1, c1) in &self.poly.terms {
            let d1 = monomial::degree(m1);
            let cut = q.partition_point(|t| d1 + monomial::degree(t.0) <= order);
            for &(m2, c2) in &q[..cut] {
                let (p, e) = mul_err(c1, c2);
                err.add(e);
                raw.push((m1 + m2, p));
            }
            // |c1 c2 monomial| <= |c1| |c2| on the domain
            high_mag = add_up(high_mag, mul_up(c1.abs(), suffix_abs[cut]));
        }
        let high = Interval::from_bounds(-high_mag, high_mag);
        let poly = Polynomial::from_unsorted(self.poly.nvars, raw, &mut err);
        let bp = self.poly_bound();
        let bq = other.poly_bound();
        let rem = bp * other.rem + bq * self.rem + self.rem * other.rem + high + err.interval();
        Ok(TaylorModel { poly, rem, order })
    }

    /// Models `f * c` for every `c in c`: `p * mid(c)` plus `B(p) (c - mid) + I c`.
    /// Sound under rounding.
    pub fn mul_interval(&self, c: Interval) -> TaylorModel {
        let (m, _) = split(c);
        let mut err = ErrorBound::default();
        let poly = self.poly.scale(m, &mut err);
        let dev = c - Interval::point(m);
        let rem = self.poly_bound() * dev + self.rem * c + err.interval();
        TaylorModel { poly, rem, order: self.order }
    }

    /// Models `f * c` for the real number `c`. Sound under rounding.
    pub fn mul_scalar(&self, c: f64) -> TaylorModel {
        self.mul_interval(Interval::point(c))
    }

    /// Models `f^n`, `n >= 0`, by repeated squaring. Sound under rounding.
    pub fn powi_nonneg(&self, n: u32) -> Result<TaylorModel, TmError> {
        let mut result = TaylorModel::constant(self.poly.nvars, self.order, Interval::ONE)?;
        let mut base = self.clone();
        let mut e = n;
        while e > 0 {
            if e & 1 == 1 {
                result = result.mul(&base)?;
            }
            e >>= 1;
            if e > 0 {
                base = base.mul(&base)?;
            }
        }
        Ok(result)
    }
}
