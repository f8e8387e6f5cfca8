//! Range bounds of Taylor models over the domain.

use super::TaylorModel;
use super::monomial;
use super::polynomial::Polynomial;
use crate::numeric::interval::Interval;

/// Encloses `{a z + b z^2 : z in [-1, 1]}` exactly up to rounding.
fn quadratic_range(a: f64, b: f64) -> Interval {
    let (ai, bi) = (Interval::point(a), Interval::point(b));
    let mut r = (bi - ai).hull(bi + ai);
    // The vertex -a/(2b) lies in [-1, 1] iff |a| <= 2|b|; including it when in doubt is
    // sound (the vertex value is the parabola's extremum).
    if b != 0.0 && a.abs() <= 2.0 * b.abs() * (1.0 + 1e-12) {
        let four_b = bi * 4.0;
        if let Ok(v) = ai.sqr().checked_div(four_b) {
            r = r.hull(-v);
        }
    }
    r
}

impl Polynomial {
    /// Encloses the polynomial's range over `[-1, 1]^n`: the univariate part
    /// `a_i z_i + b_i z_i^2` of each variable is bounded exactly (vertex included), all
    /// other terms by their monomial ranges. Sound under rounding.
    pub fn bound(&self) -> Interval {
        // monomials only hold variables `< MAX_VARS`
        let n = self.nvars.min(monomial::MAX_VARS);
        let mut lin = [0.0f64; monomial::MAX_VARS];
        let mut quad = [0.0f64; monomial::MAX_VARS];
        let mut acc = Interval::ZERO;
        for &(m, c) in &self.terms {
            let d = monomial::degree(m);
            let single = if d == 1 || d == 2 { monomial::single_var(m).filter(|&v| v < n) } else { None };
            match (d, single) {
                (0, _) => acc = acc + Interval::point(c),
                (1, Some(v)) => lin[v] = c,
                (2, Some(v)) => quad[v] = c,
                _ => acc = acc + monomial::term_range(c, m),
            }
        }
        for v in 0..n {
            if lin[v] != 0.0 || quad[v] != 0.0 {
                acc = acc + quadratic_range(lin[v], quad[v]);
            }
        }
        acc
    }

    /// Naive interval evaluation over `[-1, 1]^n` (each monomial bounded by its range).
    pub fn bound_naive(&self) -> Interval {
        let mut acc = Interval::ZERO;
        for &(m, c) in &self.terms {
            acc = acc + monomial::term_range(c, m);
        }
        acc
    }
}

impl TaylorModel {
    /// Encloses the polynomial part's range over the domain.
    pub fn poly_bound(&self) -> Interval {
        self.poly.bound()
    }

    /// Encloses the range of every function modelled, over the whole domain. Sound
    /// under rounding.
    pub fn bound(&self) -> Interval {
        self.poly.bound() + self.rem
    }

    /// Encloses the range over the domain, by splitting every variable's domain into
    /// `pieces` parts and interval-evaluating the polynomial on each sub-box (falls
    /// back to [`TaylorModel::bound`] beyond 65536 sub-boxes). Sound under rounding.
    pub fn bound_split(&self, pieces: usize) -> Interval {
        let n = self.poly.nvars;
        let pieces = pieces.max(1);
        let total = match pieces.checked_pow(n as u32) {
            Some(t) if t <= (1 << 16) => t,
            _ => return self.bound(),
        };
        let width = 2.0 / pieces as f64;
        let mut acc: Option<Interval> = None;
        let mut idx = vec![0usize; n];
        for _ in 0..total {
            let zbox: Vec<Interval> = idx
                .iter()
                .map(|&k| {
                    let lo = -1.0 + width * k as f64;
                    let hi = if k + 1 == pieces { 1.0 } else { -1.0 + width * (k + 1) as f64 };
                    Interval::from_bounds(lo, hi)
                })
                .collect();
            let v = self.poly.eval_interval(&zbox);
            acc = Some(acc.map_or(v, |a| a.hull(v)));
            for slot in idx.iter_mut() {
                *slot += 1;
                if *slot < pieces {
                    break;
                }
                *slot = 0;
            }
        }
        acc.unwrap_or(Interval::ZERO).intersect(self.poly.bound()).unwrap_or_else(|| self.poly.bound()) + self.rem
    }
}
