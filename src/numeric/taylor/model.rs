//! The Taylor-model type, constructors and accessors.

use super::TmError;
use super::monomial::{self, MAX_ORDER, MAX_VARS};
use super::polynomial::{ErrorBound, Polynomial, split};
use super::tape::Rule;
use crate::numeric::interval::Interval;
use crate::numeric::rounding::{add_up, sub_up};

/// `p + I` over `[-1, 1]^n`: models every function `f` with `f(z) in p(z) + I` for all
/// `z` in the domain. `order` is the truncation order of all products.
#[derive(Clone, Debug, PartialEq)]
pub struct TaylorModel {
    pub(crate) poly: Polynomial,
    pub(crate) rem: Interval,
    pub(crate) order: u32,
}

impl TaylorModel {
    fn check(nvars: usize, order: u32) -> Result<(), TmError> {
        if nvars > MAX_VARS {
            return Err(TmError::BadVariable { index: nvars });
        }
        if order > MAX_ORDER {
            return Err(TmError::BadVariable { index: order as usize });
        }
        Ok(())
    }

    /// The constant model with value in `c` (midpoint as coefficient, the rest as
    /// remainder).
    pub fn constant(nvars: usize, order: u32, c: Interval) -> Result<TaylorModel, TmError> {
        Self::check(nvars, order)?;
        let (m, err) = split(c);
        let poly = if m == 0.0 { Polynomial::zero(nvars) } else { Polynomial { nvars, terms: vec![(0, m)] } };
        Ok(TaylorModel { poly, rem: Interval::from_bounds(-err, err), order })
    }

    /// The model of the variable `z_var` itself.
    pub fn variable(nvars: usize, order: u32, var: usize) -> Result<TaylorModel, TmError> {
        Self::check(nvars, order)?;
        if var >= nvars {
            return Err(TmError::BadVariable { index: var });
        }
        let poly = Polynomial { nvars, terms: vec![(monomial::unit(var), 1.0)] };
        Ok(TaylorModel { poly, rem: Interval::ZERO, order })
    }

    /// Models of the affine map `x_i = mid_i + rad_i * z_i` of `[-1, 1]^n` onto a
    /// superset of the box (one model per box dimension, `n = bounds.len()`); `mid` and
    /// `rad` are chosen so that the image contains the box exactly.
    pub fn from_box(bounds: &[Interval], order: u32) -> Result<Vec<TaylorModel>, TmError> {
        let n = bounds.len();
        Self::check(n, order)?;
        let mut out = Vec::with_capacity(n);
        for (i, b) in bounds.iter().enumerate() {
            let mid = b.mid();
            let rad = sub_up(b.hi(), mid).max(sub_up(mid, b.lo()));
            let mut terms = Vec::new();
            if mid != 0.0 {
                terms.push((0, mid));
            }
            if rad != 0.0 && rad.is_finite() {
                terms.push((monomial::unit(i), rad));
            }
            let rem = if rad.is_finite() && mid.is_finite() { Interval::ZERO } else { Interval::ENTIRE };
            out.push(TaylorModel { poly: Polynomial { nvars: n, terms }, rem, order });
        }
        Ok(out)
    }

    /// A model from a polynomial and a remainder; terms above `order` move into the
    /// remainder.
    pub fn from_parts(poly: Polynomial, rem: Interval, order: u32) -> Result<TaylorModel, TmError> {
        Self::check(poly.nvars, order)?;
        let high = poly.high_part_bound(order);
        let mut p = poly;
        p.truncate(order);
        Ok(TaylorModel { poly: p, rem: rem + high, order })
    }

    /// Builds a model from `(exponents, coefficient)` pairs (exponents per variable;
    /// repeated monomials are summed with their rounding error in the remainder; terms
    /// above `order` go into the remainder). [`TmError::BadVariable`] for more exponents
    /// than variables or an exponent above 100.
    pub fn from_terms(nvars: usize, order: u32, terms: &[(Vec<u32>, f64)]) -> Result<TaylorModel, TmError> {
        Self::check(nvars, order)?;
        let mut raw = Vec::with_capacity(terms.len());
        let mut high = Interval::ZERO;
        for (exps, c) in terms {
            if exps.len() > nvars || exps.iter().any(|&e| e > MAX_ORDER) {
                return Err(TmError::BadVariable { index: exps.len() });
            }
            if exps.iter().sum::<u32>() > order {
                // above the order: straight into the remainder (|monomial| <= 1)
                high = high + Interval::point(*c) * Interval::UNIT;
                continue;
            }
            let mut m = 0;
            for (v, &e) in exps.iter().enumerate() {
                for _ in 0..e {
                    m += monomial::unit(v);
                }
            }
            raw.push((m, *c));
        }
        let mut err = ErrorBound::default();
        let poly = Polynomial::from_unsorted(nvars, raw, &mut err);
        Self::from_parts(poly, err.interval() + high, order)
    }

    /// The polynomial part.
    pub fn poly(&self) -> &Polynomial {
        &self.poly
    }

    /// The remainder interval.
    pub fn remainder(&self) -> Interval {
        self.rem
    }

    /// The truncation order.
    pub fn order(&self) -> u32 {
        self.order
    }

    /// Number of variables.
    pub fn nvars(&self) -> usize {
        self.poly.nvars
    }

    /// Encloses the modelled function's value at the point `z` (or box of points) of the
    /// domain: `p(z) + I`. Sound under rounding.
    pub fn eval(&self, z: &[Interval]) -> Interval {
        self.poly.eval_interval(z) + self.rem
    }

    /// Encloses the value at a point `z` given as `f64` coordinates.
    pub fn eval_point(&self, z: &[f64]) -> Interval {
        let zi: Vec<Interval> = z.iter().map(|&x| Interval::point(x)).collect();
        self.eval(&zi)
    }

    /// The same model over `new_nvars >= nvars` variables (it does not depend on the new
    /// trailing ones).
    pub fn extend_vars(&self, new_nvars: usize) -> Result<TaylorModel, TmError> {
        if new_nvars < self.poly.nvars || new_nvars > MAX_VARS {
            return Err(TmError::BadVariable { index: new_nvars });
        }
        let mut tm = self.clone();
        tm.poly.nvars = new_nvars;
        Ok(tm)
    }

    /// The same model with the trailing variables `new_nvars..` removed; they must not
    /// occur in the polynomial (substitute them first).
    pub fn drop_trailing_vars(&self, new_nvars: usize) -> Result<TaylorModel, TmError> {
        if new_nvars > self.poly.nvars {
            return Err(TmError::BadVariable { index: new_nvars });
        }
        let used =
            self.poly.terms.iter().any(|&(m, _)| (new_nvars..self.poly.nvars).any(|v| monomial::exponent(m, v) > 0));
        if used {
            return Err(TmError::BadVariable { index: new_nvars });
        }
        let mut tm = self.clone();
        tm.poly.nvars = new_nvars;
        Ok(tm)
    }

    /// The model with its remainder widened by `[-e, e]`.
    pub fn widen_remainder(&self, e: f64) -> TaylorModel {
        let mut tm = self.clone();
        let e = add_up(0.0, e.abs());
        tm.rem = tm.rem + Interval::from_bounds(-e, e);
        tm
    }

    /// The model with the given remainder.
    pub fn with_remainder(&self, rem: Interval) -> TaylorModel {
        TaylorModel { poly: self.poly.clone(), rem, order: self.order }
    }
}

impl TaylorModel {
    /// The same model at another order (terms above a lower order move into the
    /// remainder).
    pub fn with_order(&self, order: u32) -> TaylorModel {
        let mut tm = self.clone();
        tm.order = order.min(MAX_ORDER);
        tm.retruncate()
    }

    /// Moves every term with `|coefficient| <= cutoff` (other than the constant) into the
    /// remainder (Flow*'s cutoff; keeps polynomials small). Sound under rounding.
    pub fn sweep(&self, cutoff: f64) -> TaylorModel {
        self.sweep_ruled(cutoff).0
    }

    /// [`TaylorModel::sweep`] and its remainder's rule.
    pub(crate) fn sweep_ruled(&self, cutoff: f64) -> (TaylorModel, Rule) {
        let mut swept = Interval::ZERO;
        let mut terms = Vec::with_capacity(self.poly.terms.len());
        for &(m, c) in &self.poly.terms {
            if m != 0 && c.abs() <= cutoff {
                swept = swept + monomial::term_range(c, m);
            } else {
                terms.push((m, c));
            }
        }
        let rule = Rule::Shift(swept);
        // (only a Lagrange rule can fail)
        let rem = rule.apply(self.rem, Interval::ZERO).unwrap_or(Interval::ENTIRE);
        (TaylorModel { poly: Polynomial { nvars: self.poly.nvars, terms }, rem, order: self.order }, rule)
    }
}
