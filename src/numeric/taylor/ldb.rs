//! Linear dominated bounder (Makino & Berz): shrinks the domain towards the minimiser
//! of the linear part and bounds there.
//!
//! Argument (lower bound; the upper bound is the lower bound of `-p`): let `z*` be a
//! global minimiser of `p` over `[-1, 1]^n` and suppose `z*` lies in the current box
//! `D = c + r [-1, 1]^n`. Re-expanded on `D`, `p(c + r w) in q(w) + E` with
//! `q = q0 + sum a_i w_i + H(w)`. For any point `v` of `D`, `min p <= u := p(v)`. At the
//! minimiser, `u >= q0 - sum |a_j| + sum |a_j| d_j + lo(H) + lo(E)`, where `d_j >= 0` is
//! the distance of `w*_j` from the endpoint minimising `a_j w_j`. Hence
//! `d_i <= slack / |a_i|` with `slack = u - (q0 - sum |a_j|) - lo(H) - lo(E)`, and `z*`
//! stays in the shrunk box. Every box's lower bound `q0 - sum |a_j| + lo(H) + lo(E)` is a
//! lower bound of `min p`. All quantities are computed with outward rounding.

use super::monomial::{self, Mono};
use super::polynomial::{ErrorBound, Polynomial, split};
use super::{TaylorModel, TmError};
use crate::numeric::interval::Interval;
use crate::numeric::rounding::{add_up, div_up, sub_up};

impl Polynomial {
    /// `p(c + r w)` for the box `dom` (`c`, `r` per variable), as a Taylor model in `w`:
    /// every term's powers `(c_v + r_v w_v)^e` expanded binomially, with coefficients
    /// enclosed in interval arithmetic and their radii (times `|w^k| <= 1`) in the
    /// remainder.
    fn shifted(&self, dom: &[Interval]) -> Result<TaylorModel, TmError> {
        let n = self.nvars;
        let order = self.degree().max(1);
        // binomial[v][e][k] encloses the coefficient of w_v^k in (c_v + r_v w_v)^e, by
        // Pascal's rule on the enclosures: (c + r w)^e = (c + r w)^(e-1) (c + r w).
        let mut binomial: Vec<Vec<Vec<Interval>>> = Vec::with_capacity(n);
        for (v, d) in dom.iter().enumerate() {
            let max_e = self.terms.iter().map(|&(m, _)| monomial::exponent(m, v) as usize).max().unwrap_or(0);
            let c = d.mid();
            let (c, r) = (Interval::point(c), Interval::point(sub_up(d.hi(), c).max(sub_up(c, d.lo()))));
            let mut rows = vec![vec![Interval::ONE]];
            for e in 1..=max_e {
                let prev = &rows[e - 1];
                let row = (0..=e)
                    .map(|k| {
                        let keep = if k < e { prev[k] * c } else { Interval::ZERO };
                        let raise = if k > 0 { prev[k - 1] * r } else { Interval::ZERO };
                        keep + raise
                    })
                    .collect();
                rows.push(row);
            }
            binomial.push(rows);
        }
        let mut err = ErrorBound::default();
        let mut raw = Vec::new();
        // one term's expansion so far, and the next variable's
        let mut acc: Vec<(Mono, Interval)> = Vec::new();
        let mut next: Vec<(Mono, Interval)> = Vec::new();
        for &(m, coef) in &self.terms {
            acc.clear();
            acc.push((0, Interval::point(coef)));
            for (v, rows) in binomial.iter().enumerate() {
                let e = monomial::exponent(m, v) as usize;
                if e == 0 {
                    continue;
                }
                next.clear();
                for &(mono, value) in &acc {
                    for (k, a) in rows[e].iter().enumerate() {
                        next.push((mono + monomial::unit(v) * k as u128, value * *a));
                    }
                }
                std::mem::swap(&mut acc, &mut next);
            }
            for &(mono, value) in &acc {
                let (c, e) = split(value);
                err.add(e);
                raw.push((mono, c));
            }
        }
        let poly = Polynomial::from_unsorted(n, raw, &mut err);
        Ok(TaylorModel { poly, rem: err.interval(), order }.retruncate())
    }

    /// A lower bound of the polynomial's minimum over `[-1, 1]^n` (see module docs).
    /// `init` is a lower bound already known (e.g. `self.bound().lo()`).
    fn ldb_lower(&self, iterations: usize, init: f64) -> f64 {
        let n = self.nvars;
        let mut best = init;
        let mut dom = vec![Interval::UNIT; n];
        for it in 0..iterations {
            // on the whole domain (c = 0, r = 1) the re-expansion is `self` exactly
            let shifted;
            let (q_terms, q_rem) = if it == 0 {
                (&self.terms, Interval::ZERO)
            } else {
                let Ok(q) = self.shifted(&dom) else { return best };
                shifted = q;
                (&shifted.poly.terms, shifted.rem)
            };
            let mut lin = vec![0.0f64; n];
            let mut rest = Vec::with_capacity(q_terms.len());
            let mut q0 = Interval::ZERO;
            for &(m, c) in q_terms {
                match monomial::degree(m) {
                    0 => q0 = Interval::point(c),
                    1 => {
                        if let Some(v) = (0..n).find(|&v| monomial::exponent(m, v) == 1) {
                            lin[v] = c;
                        }
                    }
                    _ => rest.push((m, c)),
                }
            }
            let h = Polynomial { nvars: n, terms: rest }.bound();
            let abs_sum = lin.iter().fold(Interval::ZERO, |acc, a| acc + Interval::point(a.abs()));
            let lmin = q0 - abs_sum;
            let lower = lmin + Interval::point(h.lo()) + Interval::point(q_rem.lo());
            best = best.max(lower.lo());
            // u: value of p at the vertex of `dom` minimising the linear part
            let vertex: Vec<Interval> =
                dom.iter().zip(&lin).map(|(d, a)| Interval::point(if *a > 0.0 { d.lo() } else { d.hi() })).collect();
            let u = self.eval_interval(&vertex).hi();
            let slack = sub_up(sub_up(sub_up(u, lmin.lo()), h.lo()), q_rem.lo());
            if !slack.is_finite() || slack < 0.0 {
                return best;
            }
            let mut shrunk = false;
            for v in 0..n {
                let a = lin[v].abs();
                if a == 0.0 {
                    continue;
                }
                let w = div_up(slack, a); // width in w-coordinates
                if w.is_nan() || w >= 2.0 {
                    continue;
                }
                let d = dom[v];
                let c = d.mid();
                let r = sub_up(d.hi(), c).max(sub_up(c, d.lo()));
                let reach = crate::numeric::rounding::mul_up(w, r);
                let new = if lin[v] > 0.0 {
                    Interval::from_bounds(d.lo(), add_up(d.lo(), reach))
                } else {
                    Interval::from_bounds(crate::numeric::rounding::sub_down(d.hi(), reach), d.hi())
                };
                if let Some(x) = new.intersect(d) {
                    shrunk |= x != d;
                    dom[v] = x;
                }
            }
            if !shrunk {
                break;
            }
        }
        best
    }

    /// Encloses the range over `[-1, 1]^n` by the linear dominated bounder with up to
    /// `iterations` domain reductions per side, intersected with [`Polynomial::bound`].
    /// Sound under rounding.
    pub fn bound_ldb(&self, iterations: usize) -> Interval {
        if self.degree() <= 1 || iterations == 0 {
            return self.bound(); // exact up to rounding for affine polynomials
        }
        let b = self.bound();
        let (lo, hi) = (self.ldb_end(iterations, false, b), self.ldb_end(iterations, true, b));
        Interval::from_bounds(lo, hi).intersect(b).unwrap_or(b)
    }

    /// One end of [`Polynomial::bound_ldb`]'s enclosure before the intersection with the
    /// term-wise bound `b` (`self.bound()`): the lower end, or with `upper` the upper end
    /// (as the lower end of `-p`). Half the work where one end is needed.
    fn ldb_end(&self, iterations: usize, upper: bool, b: Interval) -> f64 {
        if !upper {
            return self.ldb_lower(iterations, b.lo());
        }
        let neg = Polynomial { nvars: self.nvars, terms: self.terms.iter().map(|&(m, c)| (m, -c)).collect() };
        -neg.ldb_lower(iterations, neg.bound().lo())
    }
}

impl TaylorModel {
    /// Encloses the range of every modelled function over the domain, with the linear
    /// dominated bounder on the polynomial part. Sound under rounding.
    pub fn bound_ldb(&self, iterations: usize) -> Interval {
        self.poly.bound_ldb(iterations) + self.rem
    }

    /// The lower end of [`TaylorModel::bound_ldb`], or with `upper` its upper end,
    /// computed alone (the same number: half the work where one end is needed). Sound
    /// under rounding.
    pub fn bound_ldb_end(&self, iterations: usize, upper: bool) -> f64 {
        let p = &self.poly;
        let b = p.bound();
        // both enclosures hold the range, so they meet and their intersection's end is
        // the nearer of the two ends
        let end = if p.degree() <= 1 || iterations == 0 {
            b.end(upper)
        } else {
            let e = p.ldb_end(iterations, upper, b);
            if upper { e.min(b.hi()) } else { e.max(b.lo()) }
        };
        (Interval::point(end) + self.rem).end(upper)
    }
}
