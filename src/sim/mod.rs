//! Simulation and falsification of a reachability plan's closed loop (`docs/simulation.md`).
//!
//! - [`Loop`]: a plan compiled once (expressions to flat programs over a
//!   structure-of-arrays register file, networks in batched form, the flow classified as
//!   polynomial in time or integrated by RK4).
//! - [`sample_block`] / [`simulate_command`]: deterministic sampling of a verify block
//!   across rayon's threads; the `simulate` command; the trajectory file.
//! - [`falsify`] / [`falsify_loop`]: sampling plus local search for the engine, confirmed
//!   by plain re-simulation.
//!
//! Plain `f64` simulation: evidence (counterexamples), never a proof.

mod closed;
mod falsify;
mod prog;
mod run;
mod sample;
mod sets;
#[cfg(test)]
mod tests;

pub use closed::{Batch, DEFAULT_SUBSTEPS, DONE, Kind, Loop, OFF, RUNNING, Record, VIOLATED, Violation};
pub use falsify::{Budget, Counterexample, MAX_VALIDATIONS, Proof, Search, Validator, falsify, falsify_loop};
pub use prog::{CompileError, LANES, mid};
pub use run::{BlockStats, Found, MAX_WRITTEN, Sampled, load_networks, replay, sample_block, simulate_command};
pub use sample::{MAX_CORNER_AXES, Sampler, splitmix64, uniform};
pub use sets::{Set, poly_times, roots_in};
