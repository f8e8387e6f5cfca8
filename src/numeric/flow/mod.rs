//! Validated flowpipes of `x' = f(x, u, p)` by Taylor-model Picard iteration with
//! remainder verification (Makino–Berz, Flow*).
//!
//! Architecture Invariant: a returned [`Flowpipe`] encloses every solution that starts
//! in the initial Taylor models, for every input value in the given input models and
//! every parameter in the given intervals, at every time of every segment. When an
//! enclosure cannot be verified the result is a [`FlowError`], never a panic or an
//! unverified answer.

mod expr;
mod picard;
mod pipe;
mod settings;
mod wrapped;

pub use expr::Expr;
pub use pipe::{Flowpipe, Input, Segment, flowpipe, flowpipe_steps, flowpipe_until};
pub use settings::{FlowError, FlowSettings};
pub use wrapped::{Chunking, flowpipe_wrapped, stiffness};
