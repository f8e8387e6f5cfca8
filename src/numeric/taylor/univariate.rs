//! Univariate functions for Taylor-model composition and their Taylor coefficients.

use crate::numeric::interval::{DomainError, Interval};

/// A univariate function that Taylor models can be composed with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Univariate {
    /// `exp(x)`.
    Exp,
    /// `sin(x)`.
    Sin,
    /// `cos(x)`.
    Cos,
    /// `tanh(x)`.
    Tanh,
    /// `1 / (1 + exp(-x))`.
    Sigmoid,
    /// `sqrt(x)`, `x > 0`.
    Sqrt,
    /// `1 / x`, `x != 0`.
    Recip,
}

impl Univariate {
    /// Encloses `f(x)` for every `x in x`.
    pub fn eval(self, x: Interval) -> Result<Interval, DomainError> {
        Ok(self.coefficients(x, 0)?.first().copied().unwrap_or(Interval::ENTIRE))
    }

    /// Encloses the Taylor coefficients `f^(k)(xi) / k!`, `k = 0..=n`, for every `xi in
    /// x` (the `k`-th entry holds for all `xi` simultaneously). Sound under rounding.
    /// [`DomainError`] when `x` leaves the function's domain (`sqrt` needs `x > 0`,
    /// `recip` needs `0 not in x`).
    pub fn coefficients(self, x: Interval, n: usize) -> Result<Vec<Interval>, DomainError> {
        let mut a: Vec<Interval> = Vec::with_capacity(n + 1);
        match self {
            Univariate::Exp => {
                let e = x.exp();
                a.push(e);
                for k in 1..=n {
                    a.push(divide_by_count(a[k - 1], k));
                }
            }
            Univariate::Sin | Univariate::Cos => {
                let (s, c) = (x.sin(), x.cos());
                let cycle = if self == Univariate::Sin { [s, c, -s, -c] } else { [c, -s, -c, s] };
                let mut fact = Interval::ONE;
                for k in 0..=n {
                    if k > 0 {
                        fact = fact * Interval::point(k as f64);
                    }
                    a.push(cycle[k % 4].checked_div(fact).unwrap_or(Interval::ENTIRE));
                }
            }
            Univariate::Tanh | Univariate::Sigmoid => {
                // y' = 1 - y^2 (tanh) or y' = y - y^2 (sigmoid): (k+1) a_{k+1} = [lin] - sum a_i a_{k-i}
                let y0 = if self == Univariate::Tanh { x.tanh() } else { x.sigmoid() };
                a.push(y0);
                for k in 0..n {
                    let mut conv = Interval::ZERO;
                    for i in 0..=k {
                        conv = conv + if i == k - i { a[i].sqr() } else { a[i] * a[k - i] };
                    }
                    let lin = match self {
                        Univariate::Tanh if k == 0 => Interval::ONE,
                        Univariate::Tanh => Interval::ZERO,
                        _ => a[k],
                    };
                    a.push(divide_by_count(lin - conv, k + 1));
                }
            }
            Univariate::Sqrt => {
                if x.lo() <= 0.0 {
                    return Err(DomainError { function: "sqrt" });
                }
                let r = x.recip().map_err(|_| DomainError { function: "sqrt" })?;
                a.push(x.sqrt()?);
                for k in 1..=n {
                    // binom(1/2, k) / binom(1/2, k-1) = (1/2 - (k-1)) / k
                    let ratio = divide_by_count(Interval::point(0.5) - Interval::point((k - 1) as f64), k);
                    a.push(a[k - 1] * ratio * r);
                }
            }
            Univariate::Recip => {
                let r = x.recip().map_err(|_| DomainError { function: "recip" })?;
                a.push(r);
                for k in 1..=n {
                    a.push(-(a[k - 1] * r));
                }
            }
        }
        Ok(a)
    }
}

fn divide_by_count(x: Interval, k: usize) -> Interval {
    x.checked_div(Interval::point(k as f64)).unwrap_or(Interval::ENTIRE)
}
