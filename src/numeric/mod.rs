//! Sound numerics: outward-rounded intervals, Taylor models and validated flowpipes.
//!
//! Architecture Invariant: every value produced here that claims to enclose a real
//! quantity does so under IEEE-754 round-to-nearest arithmetic; no function in this
//! module compares with a tolerance when a verdict depends on it, panics on bad input,
//! or returns NaN as an answer. Raw `f64` transcendentals are never called directly:
//! they go through [`interval::elementary`], which widens `libm` results by a tested
//! ulp bound.

#![deny(clippy::unwrap_used, clippy::expect_used)]

pub mod flow;
pub mod interval;
pub mod rounding;
pub mod show;
pub mod taylor;

pub use flow::{
    Chunking, Expr, FlowError, FlowSettings, Flowpipe, Input, Segment, flowpipe, flowpipe_steps, flowpipe_until,
    flowpipe_wrapped, stiffness,
};
pub use interval::{DivByZero, DomainError, Interval, IntervalError};
pub use taylor::{Polynomial, TaylorModel, TmError, Univariate};
