//! Simulation and falsification of a reachability plan's closed loop (`docs/simulation.md`).
//!
//! - [`Loop`]: a plan compiled once (expressions to flat programs over a
//!   structure-of-arrays register file, networks in batched form, the flow classified as
//!   polynomial in time or integrated by RK4 with step doubling per trajectory).
//! - [`sample_block`] / [`sample_block_into`]: deterministic sampling of a verify block
//!   across rayon's threads (with a [`PathSink`] per job that sees every trajectory); the
//!   trajectory file of `hnnc simulate` (the command is `driver::simulate`).
//! - [`falsify`] / [`falsify_loop`]: sampling plus local search for the engine, confirmed
//!   by plain re-simulation.
//!
//! Plain `f64` simulation: evidence (counterexamples), never a proof.
//!
//! Invariant: a lane's trajectory depends on its own start only (not on the other lanes of
//! its batch, the batch size or the thread count), and no non-finite number leaves the
//! simulator: a trajectory whose state becomes non-finite or huge stops as diverged, which
//! is never a violation.

mod closed;
mod falsify;
mod prog;
mod run;
mod sample;
mod sets;
#[cfg(test)]
mod tests;

pub use closed::{
    Batch, DEFAULT_SUBSTEPS, DIVERGED, DIVERGED_BOUND, DONE, Kind, Loop, MAX_SUBSTEPS, OFF, RK_GIVE_UP, RK_TOL,
    RUNNING, Record, SIGNAL_PIECES, SignalLayout, Signals, Steps, VIOLATED, Violation,
};
pub use falsify::{Budget, Counterexample, MAX_VALIDATIONS, Proof, Search, Validator, falsify, falsify_loop};
pub use prog::{CompileError, LANES, mid};
pub use run::{
    BlockStats, Found, MAX_WRITTEN, PathSink, Sampled, TrajBlock, load_networks, replay, sample_block,
    sample_block_into, step_spread, trajectory_block, trajectory_file, violated_set,
};
pub use sample::{MAX_CORNER_AXES, Sampler, splitmix64, uniform};
pub use sets::{Set, poly_times, roots_in};
