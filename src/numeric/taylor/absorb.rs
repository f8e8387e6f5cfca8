//! Where a control step ends, its interval remainders are absorbed into the polynomials,
//! so the next steps carry them with their dependencies instead of as intervals that only
//! grow. Two ways, each sound on its own: shrink wrapping ([`shrink_wrap`]) keeps the
//! variables and the non-linear terms but inflates the domain, which multiplies every
//! term of an inflated variable at every later step; re-boxing ([`rebox`]) keeps only a
//! parallelotope, to which a remainder adds about its own size. Shrink wrapping is taken
//! while it inflates little, re-boxing where it would inflate more; where shrink wrapping
//! is declined, the interval remainders stay.
//!
//! Measured on ACC with the ReLU controller, whose output remainder is most of the ego
//! acceleration's width: shrink wrapping inflated by 0.3 to 1.2 at every step and the ego
//! car's position range grew 15 times in 15 steps; re-boxed, 1.8 times, and the benchmark
//! is proved with one cell. Re-boxing where the wrap is declined too lost the highway
//! merging's certified window and the left turn's hierarchical proof (their loops need the
//! non-linear terms that the kept remainders carry), so it is not done there.

use super::shrink::shrink_wrap_up_to;
use super::{Rebox, TaylorModel, rebox};

/// The largest domain inflation (`q - 1` of a variable) a shrink wrap may take before
/// re-boxing is preferred.
pub const MAX_WRAP_INFLATION: f64 = 0.1;

/// How far the wrap's search goes here (a proved wrap that inflates much is re-boxed; one
/// that is not proved keeps the interval remainders). A variable whose linear column the
/// dynamics have nearly flattened needs a large inflation for a small remainder: the
/// unicycle's controller contracts one direction 100-fold in 3 steps and its wraps need up
/// to 96. Measured: at 4 (the chunked flowpipe's bound, [`super::shrink::MAX_INFLATION`])
/// the unicycle's remainders grew 7 times per step; 30 still leaves it UNKNOWN; 1e6
/// re-boxes the highway merging's sets where wraps need 1e3 to 5e5 (remainders nearly the
/// whole width), which loses its certified window; 100 keeps both.
pub const REBOX_SEARCH: f64 = 100.0;

/// The models with their remainders absorbed.
#[derive(Clone, Debug)]
pub enum Absorbed {
    /// Shrink wrapped: the same variables over a larger domain.
    Inflated(Vec<TaylorModel>),
    /// Re-boxed: new variables (see [`Rebox::frame`]).
    Reboxed(Rebox),
}

impl Absorbed {
    /// The models.
    pub fn models(&self) -> &[TaylorModel] {
        match self {
            Absorbed::Inflated(m) => m,
            Absorbed::Reboxed(r) => &r.models,
        }
    }
}

/// The remainders of `x` absorbed, or `None` when there is no remainder or shrink wrapping
/// declines (the caller keeps the interval remainders then).
pub fn absorb(x: &[TaylorModel]) -> Option<Absorbed> {
    // `shrink_wrap` declines models without a remainder.
    match shrink_wrap_up_to(x, REBOX_SEARCH) {
        Some(w) if inflation(x, &w) <= MAX_WRAP_INFLATION => Some(Absorbed::Inflated(w)),
        Some(w) => rebox(x).map(Absorbed::Reboxed).or(Some(Absorbed::Inflated(w))),
        None => None,
    }
}

/// The largest relative growth of a variable's linear column (`q - 1` for a wrap that
/// scaled variable `k` by `q`); a column that was zero (a free variable taking remainders)
/// does not count.
fn inflation(x: &[TaylorModel], wrapped: &[TaylorModel]) -> f64 {
    let d = x.len();
    let linear = |m: &[TaylorModel]| {
        let terms: Vec<Vec<(Vec<u32>, f64)>> = m.iter().map(|m| m.poly().terms().collect()).collect();
        super::shrink::linear_part(&terms, d)
    };
    let (a, b) = (linear(x), linear(wrapped));
    let norm = |m: &[f64], k: usize| (0..d).map(|i| m[i * d + k].abs()).sum::<f64>();
    (0..d).filter(|&k| norm(&a, k) > 0.0).map(|k| norm(&b, k) / norm(&a, k) - 1.0).fold(0.0, f64::max)
}
