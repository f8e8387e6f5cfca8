//! Taylor models over the normalised domain `[-1, 1]^n`: a sparse multivariate
//! polynomial with `f64` coefficients, truncated at a fixed total order, plus an
//! interval remainder.
//!
//! Architecture Invariant: a [`TaylorModel`] `p + I` claims that the function it models
//! satisfies `f(z) in p(z) + I` for every `z in [-1, 1]^n`, where `p(z)` is the exact
//! real value of the polynomial with the stored (exact) `f64` coefficients. Every
//! operation keeps this claim under rounding: the error of each coefficient computation
//! is bounded (error-free transformations or interval arithmetic) and added to the
//! remainder, using `|monomial| <= 1` on the domain. Nothing here panics on bad input;
//! undefined compositions are [`TmError`] values.

mod absorb;
mod add;
mod affine;
mod bound;
mod compose;
mod integrate;
mod ldb;
mod model;
mod monomial;
mod mul;
mod polynomial;
mod rebox;
mod shrink;
mod substitute;
mod tape;
mod univariate;

pub use absorb::{Absorbed, absorb};
pub use affine::{AffineRow, affine_image};
pub use model::TaylorModel;
pub use monomial::{MAX_VARS, monomial_count};
pub use polynomial::Polynomial;
pub use rebox::{Rebox, rebox, rebox_noise};
pub use shrink::shrink_wrap;
pub(crate) use tape::{NoTape, Record, Rule, Tape, noted};
pub use univariate::Univariate;

use crate::numeric::interval::{DivByZero, DomainError};
use std::fmt;

/// Why a Taylor-model operation has no result.
#[derive(Clone, Debug, PartialEq)]
pub enum TmError {
    /// The operands have different variable counts.
    VarCountMismatch {
        /// Left operand.
        left: usize,
        /// Right operand.
        right: usize,
    },
    /// More variables than [`MAX_VARS`], or a variable index out of range.
    BadVariable {
        /// The index or count.
        index: usize,
    },
    /// A function was applied to a model whose range leaves the function's domain.
    Domain(DomainError),
    /// Reciprocal of a model whose range contains zero.
    DivByZero,
    /// A substituted value lies outside `[-1, 1]`.
    OutsideDomain,
}

impl fmt::Display for TmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TmError::VarCountMismatch { left, right } => write!(f, "variable counts differ: {left} vs {right}"),
            TmError::BadVariable { index } => write!(f, "bad variable index or count {index}"),
            TmError::Domain(e) => write!(f, "{e}"),
            TmError::DivByZero => write!(f, "reciprocal of a range containing zero"),
            TmError::OutsideDomain => write!(f, "substituted value outside [-1, 1]"),
        }
    }
}

impl std::error::Error for TmError {}

impl From<DomainError> for TmError {
    fn from(e: DomainError) -> Self {
        TmError::Domain(e)
    }
}

impl From<DivByZero> for TmError {
    fn from(_: DivByZero) -> Self {
        TmError::DivByZero
    }
}
