//! Sparse polynomials with exact `f64` coefficients, and the error bookkeeping of
//! coefficient arithmetic.

use super::monomial::{self, Mono};
use crate::numeric::interval::Interval;
use crate::numeric::rounding::{add_up, mul_up, sub_up};

/// A sparse polynomial in `nvars` variables: terms sorted by packed monomial, no two
/// with the same monomial, no zero coefficients, all coefficients finite.
#[derive(Clone, Debug, PartialEq)]
pub struct Polynomial {
    pub(crate) nvars: usize,
    pub(crate) terms: Vec<(Mono, f64)>,
}

/// Accumulates an upper bound on the absolute rounding error of coefficient
/// computations (each error multiplies a monomial of magnitude at most 1).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ErrorBound(pub(crate) f64);

impl ErrorBound {
    /// Adds `e >= 0`, rounding up.
    pub(crate) fn add(&mut self, e: f64) {
        // adding an exact zero leaves the bound unchanged (also when it is infinite)
        if e != 0.0 {
            self.0 = add_up(self.0, e.abs());
        }
    }

    /// `a + b` rounded to nearest with its exact error added; a sum that overflows is an
    /// infinite error and the value 0.
    pub(crate) fn sum(&mut self, a: f64, b: f64) -> f64 {
        let (s, e) = crate::numeric::rounding::two_sum(a, b);
        if s.is_finite() {
            self.add(e);
            s
        } else {
            self.add(f64::INFINITY);
            0.0
        }
    }

    /// The symmetric interval `[-E, E]`.
    pub(crate) fn interval(self) -> Interval {
        Interval::from_bounds(-self.0, self.0)
    }
}

/// An a-priori bound on the rounding errors of many round-to-nearest products and sums,
/// cheaper than the exact error of each: `|fl(x) - x| <= u |fl(x)|` for a sum and
/// `<= u |fl(x)| + 2^-1074` for a product (`u = 2^-53`; the second term covers underflow).
/// The results' magnitudes are summed in plain `f64`; [`Accumulated::bound`] bounds the
/// rounding of that sum too. A non-finite result makes the bound infinite.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Accumulated {
    magnitude: f64,
    ops: u64,
}

impl Accumulated {
    /// `fl(a * b)`, its error accounted.
    #[inline]
    pub(crate) fn product(&mut self, a: f64, b: f64) -> f64 {
        let p = a * b;
        self.magnitude += p.abs();
        self.ops += 1;
        p
    }

    /// `fl(a + b)`, its error accounted (a sum never underflows: it is exact there).
    #[inline]
    pub(crate) fn sum(&mut self, a: f64, b: f64) -> f64 {
        let s = a + b;
        self.magnitude += s.abs();
        self.ops += 1;
        s
    }

    /// An upper bound of the absolute errors of every accounted operation: with `M` the
    /// exact sum of the magnitudes and `n` operations, `u M + n 2^-1074`; the computed
    /// sum `S` of `n` terms has `M <= S (1 + 4 n u)` (Higham, Lemma 3.1; `n u < 1/4`).
    pub(crate) fn bound(self) -> f64 {
        const U: f64 = f64::EPSILON / 2.0;
        const TINY: f64 = f64::MIN_POSITIVE * f64::EPSILON; // 2^-1074
        let n = self.ops as f64;
        if !self.magnitude.is_finite() || n * U >= 0.25 {
            return f64::INFINITY;
        }
        let growth = add_up(1.0, mul_up(4.0 * n, U));
        let m = mul_up(self.magnitude, growth);
        add_up(mul_up(m, U), mul_up(n, TINY))
    }
}

/// Splits an interval into a finite coefficient and an error bound `|x - c| <= err`
/// for all `x` in it.
pub(crate) fn split(iv: Interval) -> (f64, f64) {
    let c = iv.mid();
    let err = sub_up(iv.hi(), c).max(sub_up(c, iv.lo()));
    if c.is_finite() { (c, err) } else { (0.0, f64::INFINITY) }
}

/// `fl(a * b)` and a bound on its absolute error (exact products have none).
pub(crate) fn mul_err(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (lo, hi) = (1.0e-270, 1.0e270);
    let safe = |x: f64| (lo..=hi).contains(&x.abs());
    if safe(a) && safe(b) && safe(p) {
        // the FMA residual is exact in this range
        (p, a.mul_add(b, -p).abs())
    } else {
        split(Interval::point(a) * Interval::point(b))
    }
}

impl Polynomial {
    /// The zero polynomial in `nvars` variables.
    pub fn zero(nvars: usize) -> Polynomial {
        Polynomial { nvars, terms: Vec::new() }
    }

    /// Number of variables.
    pub fn nvars(&self) -> usize {
        self.nvars
    }

    /// Number of non-zero terms.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// `true` for the zero polynomial.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Highest total degree (0 for the zero polynomial).
    pub fn degree(&self) -> u32 {
        self.terms.last().map_or(0, |t| monomial::degree(t.0))
    }

    /// The constant coefficient.
    pub fn constant(&self) -> f64 {
        match self.terms.first() {
            Some(&(0, c)) => c,
            _ => 0.0,
        }
    }

    /// Coefficient of the monomial with the given exponents (missing exponents are 0).
    pub fn coefficient(&self, exponents: &[u32]) -> f64 {
        if exponents.len() > self.nvars || exponents.iter().sum::<u32>() > super::monomial::MAX_ORDER {
            return 0.0;
        }
        let mut m: Mono = 0;
        for (v, &e) in exponents.iter().enumerate() {
            for _ in 0..e {
                m += monomial::unit(v);
            }
        }
        self.terms.binary_search_by_key(&m, |t| t.0).map_or(0.0, |i| self.terms[i].1)
    }

    /// Iterates `(exponents, coefficient)` over the terms.
    pub fn terms(&self) -> impl Iterator<Item = (Vec<u32>, f64)> + '_ {
        self.terms.iter().map(|&(m, c)| ((0..self.nvars).map(|v| monomial::exponent(m, v)).collect(), c))
    }

    /// Encloses the exact value of the polynomial at the box `z` (one interval per
    /// variable; missing trailing variables range over `[-1, 1]`). Sound under rounding.
    pub fn eval_interval(&self, z: &[Interval]) -> Interval {
        let max_e = self.degree() as usize;
        // powers[v][e] encloses z_v^e; variables missing from `z` range over [-1, 1]
        let powers: Vec<Vec<Interval>> = (0..self.nvars)
            .map(|v| {
                let zv = z.get(v).copied().unwrap_or(Interval::UNIT);
                (0..=max_e).map(|e| zv.powi_nonneg(e as u32)).collect()
            })
            .collect();
        let mut acc = Interval::ZERO;
        for &(m, c) in &self.terms {
            let mut t = Interval::point(c);
            for (v, pw) in powers.iter().enumerate() {
                let e = monomial::exponent(m, v) as usize;
                if e > 0 {
                    t = t * pw[e];
                }
            }
            acc = acc + t;
        }
        acc
    }

    /// Approximate `f64` value at `z` (not rigorous; for plotting and sampling).
    pub fn eval_approx(&self, z: &[f64]) -> f64 {
        self.terms
            .iter()
            .map(|&(m, c)| {
                let mut t = c;
                for (v, &zv) in z.iter().enumerate().take(self.nvars) {
                    for _ in 0..monomial::exponent(m, v) {
                        t *= zv;
                    }
                }
                t
            })
            .sum()
    }

    /// Builds a polynomial from unsorted terms whose coefficients may repeat monomials;
    /// sums them, adding every summation error to `err`. Non-finite coefficients are
    /// dropped and accounted as an infinite error.
    pub(crate) fn from_unsorted(nvars: usize, mut raw: Vec<(Mono, f64)>, err: &mut ErrorBound) -> Polynomial {
        raw.sort_by_key(|t| t.0);
        let mut terms: Vec<(Mono, f64)> = Vec::with_capacity(raw.len());
        for (m, c) in raw {
            match terms.last_mut() {
                Some(last) if last.0 == m => last.1 = err.sum(last.1, c),
                _ => terms.push((m, c)),
            }
        }
        Polynomial::from_sorted_unique(nvars, terms, err)
    }

    /// Builds a polynomial from terms sorted by strictly increasing monomial; drops zero
    /// coefficients, and non-finite ones accounted as an infinite error in `err`.
    pub(crate) fn from_sorted_unique(nvars: usize, mut terms: Vec<(Mono, f64)>, err: &mut ErrorBound) -> Polynomial {
        debug_assert!(terms.windows(2).all(|w| w[0].0 < w[1].0));
        terms.retain(|t| {
            if !t.1.is_finite() {
                err.add(f64::INFINITY);
                return false;
            }
            t.1 != 0.0
        });
        Polynomial { nvars, terms }
    }

    /// `self + other` by a linear merge of the sorted term lists; coefficients of equal
    /// monomials are summed with their rounding errors in `err` (as in
    /// [`Polynomial::from_unsorted`]).
    pub(crate) fn merge_add(&self, other: &[(Mono, f64)], err: &mut ErrorBound) -> Polynomial {
        let (a, b) = (&self.terms, other);
        let mut terms: Vec<(Mono, f64)> = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            let (ma, ca) = a[i];
            let (mb, cb) = b[j];
            if ma < mb {
                terms.push((ma, ca));
                i += 1;
            } else if mb < ma {
                terms.push((mb, cb));
                j += 1;
            } else {
                terms.push((ma, err.sum(ca, cb)));
                i += 1;
                j += 1;
            }
        }
        terms.extend_from_slice(&a[i..]);
        terms.extend_from_slice(&b[j..]);
        Polynomial::from_sorted_unique(self.nvars, terms, err)
    }

    /// Encloses the sum of the terms of degree `> order` over the domain.
    pub(crate) fn high_part_bound(&self, order: u32) -> Interval {
        let mut acc = Interval::ZERO;
        for &(m, c) in self.terms.iter().filter(|t| monomial::degree(t.0) > order) {
            acc = acc + monomial::term_range(c, m);
        }
        acc
    }

    /// Drops the terms of degree `> order` (the caller accounts for them).
    pub(crate) fn truncate(&mut self, order: u32) {
        self.terms.retain(|t| monomial::degree(t.0) <= order);
    }

    /// Product of each coefficient with `c`; rounding errors go to `err`.
    pub(crate) fn scale(&self, c: f64, err: &mut ErrorBound) -> Polynomial {
        let mut terms = Vec::with_capacity(self.terms.len());
        for &(m, a) in &self.terms {
            let (p, e) = mul_err(a, c);
            err.add(e);
            if p != 0.0 {
                terms.push((m, p));
            }
        }
        Polynomial { nvars: self.nvars, terms }
    }
}
