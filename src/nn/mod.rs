//! Networks for the engine and the simulator: a dense, cache-friendly form of a checked
//! network file, plain `f64` evaluation (one point or a batch), and a sound Lipschitz
//! bound.
//!
//! Invariant: built from a validated [`NetFile`](crate::check::netfile::NetFile), so
//! dimensions are never re-checked in the inner loops. Plain evaluation is for simulation
//! and inspection, never for a verdict: sound bounds go through `crate::numeric`.

pub mod bounds;
mod dense;
mod lipschitz;

pub use bounds::{BoundError, Method, enclose, output_ranges};
pub use dense::{Dense, Network};
pub use lipschitz::lipschitz_bound;
