//! Flowpipe settings and errors.

use crate::numeric::taylor::TmError;
use std::fmt;

/// Tuning of the validated integrator. All choices affect tightness and speed only,
/// never soundness.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowSettings {
    /// Truncation order of the Taylor models (in cell variables and time jointly).
    pub order: u32,
    /// Largest sub-step.
    pub max_step: f64,
    /// Smallest sub-step tried before giving up.
    pub min_step: f64,
    /// Size of the first remainder guess (symmetric, per state).
    pub initial_remainder: f64,
    /// How many times a remainder guess is inflated before the step is halved.
    pub max_inflations: u32,
    /// How many contraction sweeps refine a verified remainder.
    pub refinements: u32,
    /// A verified remainder wider than this (in any state) counts as a failure and the
    /// step is halved.
    pub max_remainder_width: f64,
    /// Coefficients with magnitude at most this move into the remainder.
    pub cutoff: f64,
    /// Domain reductions of the linear dominated bounder used for segment hulls
    /// (0: term-wise bound only, cheapest).
    pub hull_ldb_iterations: usize,
    /// Most sub-steps one flowpipe may take before it gives up (a set that only verifies
    /// at tiny steps is better split by the caller than integrated slowly).
    pub max_segments: usize,
    /// Remainders kept as variables (POLAR's symbolic remainders): inside a step a model
    /// input's remainder is a variable too ([`super::Input::Model`]), and the engine gives
    /// each cell one noise variable per state, into which every step's end remainders are
    /// re-boxed (`taylor::rebox_noise`) instead of being wrapped into the cell's
    /// variables. Tighter over long horizons, costlier per step.
    pub symbolic_remainders: bool,
    /// Once this instant has passed, a flowpipe stops with [`FlowError::Deadline`]
    /// (checked before every sub-step), so a caller's time limit holds inside a long
    /// control step too.
    pub deadline: Option<std::time::Instant>,
}

impl Default for FlowSettings {
    fn default() -> Self {
        FlowSettings {
            order: 6,
            max_step: 0.05,
            min_step: 1e-6,
            initial_remainder: 1e-12,
            max_inflations: 12,
            refinements: 3,
            max_remainder_width: 1e6,
            cutoff: 1e-18,
            hull_ldb_iterations: 3,
            max_segments: usize::MAX,
            symbolic_remainders: false,
            deadline: None,
        }
    }
}

/// Why a flowpipe could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum FlowError {
    /// Initial set, inputs or parameters do not match the right-hand side.
    Dimension {
        /// What was expected.
        expected: usize,
        /// What was given.
        got: usize,
        /// Which argument.
        what: &'static str,
    },
    /// Bad settings (non-positive steps or horizon, NaN).
    Settings(&'static str),
    /// Evaluating the right-hand side on Taylor models failed (e.g. `sqrt` of a range
    /// reaching zero, division by a range containing zero).
    Model(TmError),
    /// More than `FlowSettings::max_segments` sub-steps were needed.
    TooManySegments {
        /// Relative time reached.
        at: f64,
        /// The limit.
        limit: usize,
    },
    /// No remainder could be verified even at the minimum step.
    NotVerified {
        /// Relative time at which integration stopped.
        at: f64,
        /// Last step size tried.
        step: f64,
    },
    /// `FlowSettings::deadline` passed.
    Deadline,
}

impl fmt::Display for FlowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FlowError::Dimension { expected, got, what } => write!(f, "{what}: expected {expected}, got {got}"),
            FlowError::Settings(s) => write!(f, "bad flowpipe settings: {s}"),
            FlowError::Model(e) => write!(f, "right-hand side evaluation: {e}"),
            FlowError::TooManySegments { at, limit } => {
                write!(f, "more than {limit} sub-steps needed (stopped at t = {at})")
            }
            FlowError::NotVerified { at, step } => {
                write!(f, "remainder not verified at t = {at} with step {step}")
            }
            FlowError::Deadline => write!(f, "the time limit was reached"),
        }
    }
}

impl std::error::Error for FlowError {}

impl From<TmError> for FlowError {
    fn from(e: TmError) -> Self {
        FlowError::Model(e)
    }
}
