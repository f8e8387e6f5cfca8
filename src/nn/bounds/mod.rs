//! Sound over-approximation of a network composed with its input expressions on a cell.
//!
//! The cell is `[-1, 1]^m` in normalised cell variables `z`; the network's `j`-th input is
//! given as a Taylor model `g_j(z)` (affine for a box cell, any polynomial for a planner's
//! input expressions). [`enclose`] returns, per network output `i`, a Taylor model
//! `p_i + I_i` in the same `z` with `N(g(z))_i in p_i(z) + I_i` for every `z` of the cell
//! (input transform, every layer and output transform included). Three methods:
//!
//! * [`Method::Interval`]: interval bound propagation (IBP) of the input ranges; constant
//!   models (midpoint as coefficient, the rest as remainder).
//! * [`Method::Bernstein`] (ReachNN): a tensor Bernstein polynomial of the network over the
//!   box of the inputs' ranges, with a sound error bound (sampled error computed in
//!   interval arithmetic plus a Lipschitz bound times the sampling radius), then composed
//!   with the input models. See [`bernstein`].
//! * [`Method::Taylor`] (POLAR): layer-by-layer Taylor-model propagation with sound
//!   activation relaxations. See [`taylor`].
//!
//! Soundness rests entirely on `crate::numeric` (outward-rounded intervals and Taylor
//! models); plain `f64` arithmetic is used only to *choose* polynomials and slopes, whose
//! error is then measured soundly.

mod bernstein;
mod interval;
mod taylor;

pub use bernstein::{BERNSTEIN_SAMPLE_BUDGET, bernstein_enclose};
pub use interval::{interval_eval, interval_jacobian_u};
pub use taylor::{relu_model, taylor_enclose};

use super::Network;
use crate::numeric::{Interval, TaylorModel, TmError};
use std::fmt;

/// How [`enclose`] over-approximates the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Interval bound propagation.
    Interval,
    /// Bernstein approximation of the given degree in every input variable (ReachNN).
    Bernstein {
        /// Degree per network input (tensor product: `(degree + 1)^n` coefficients).
        degree: u32,
    },
    /// Taylor-model propagation of the given order (POLAR).
    Taylor {
        /// Truncation order of the propagated models.
        order: u32,
    },
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Method::Interval => write!(f, "interval"),
            Method::Bernstein { degree } => write!(f, "bernstein({degree})"),
            Method::Taylor { order } => write!(f, "taylor({order})"),
        }
    }
}

/// Why no enclosure was computed.
#[derive(Clone, Debug, PartialEq)]
pub enum BoundError {
    /// `inputs.len()` differs from the network's input count.
    InputCount {
        /// The network's input count.
        expected: usize,
        /// Models given.
        got: usize,
    },
    /// The input models have different variable counts.
    VarCount,
    /// An input model has an unbounded range (nothing finite can be claimed).
    Unbounded {
        /// Index of the input.
        input: usize,
    },
    /// The Bernstein degree is too high for the number of inputs (more than 2^16
    /// coefficients, or a total degree above the Taylor-model order limit).
    TooLarge,
    /// The network's dimensions are inconsistent (a hand-built [`Network`] whose transform
    /// or layer sizes do not match; never the case for one built from a `NetFile`).
    BadNetwork,
    /// A Taylor-model operation failed.
    Model(TmError),
}

impl fmt::Display for BoundError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BoundError::InputCount { expected, got } => {
                write!(f, "the network has {expected} inputs but {got} input models were given")
            }
            BoundError::VarCount => write!(f, "the input models have different variable counts"),
            BoundError::Unbounded { input } => write!(f, "input {input} has an unbounded range"),
            BoundError::BadNetwork => write!(f, "the network's layer or transform sizes are inconsistent"),
            BoundError::TooLarge => write!(f, "the Bernstein approximation would be too large"),
            BoundError::Model(e) => write!(f, "Taylor-model operation failed: {e}"),
        }
    }
}

impl std::error::Error for BoundError {}

impl From<TmError> for BoundError {
    fn from(e: TmError) -> Self {
        BoundError::Model(e)
    }
}

/// Encloses the network's outputs on the cell: `inputs[j]` is the Taylor model (in the
/// cell variables over `[-1, 1]^m`) of the network's `j`-th input. Returns one model per
/// output (in the same variables) enclosing the output (after the output transform) for
/// every point of the cell. The result's order is the inputs' order for `Interval`,
/// `max(inputs' order, order)` for `Taylor` and `max(inputs' order, n * degree)` for
/// `Bernstein` (`n` the network's input count), capped at the Taylor-model limit.
///
/// Errors: [`BoundError::InputCount`], [`BoundError::VarCount`], [`BoundError::Unbounded`],
/// [`BoundError::BadNetwork`], [`BoundError::TooLarge`] (Bernstein), [`BoundError::Model`].
pub fn enclose(net: &Network, inputs: &[TaylorModel], method: Method) -> Result<Vec<TaylorModel>, BoundError> {
    let nvars = check_inputs(net, inputs)?;
    match method {
        Method::Interval => {
            let order = inputs.first().map_or(0, TaylorModel::order);
            let ranges: Vec<Interval> = inputs.iter().map(TaylorModel::bound).collect();
            interval_eval(net, &ranges)
                .into_iter()
                .map(|r| TaylorModel::constant(nvars, order, r).map_err(BoundError::from))
                .collect()
        }
        Method::Bernstein { degree } => bernstein_enclose(net, inputs, degree),
        Method::Taylor { order } => taylor_enclose(net, inputs, order),
    }
}

/// The range of every output on the cell (the bound of each model of [`enclose`],
/// intersected with the interval-propagation range, which is always valid too).
pub fn output_ranges(net: &Network, inputs: &[TaylorModel], method: Method) -> Result<Vec<Interval>, BoundError> {
    let models = enclose(net, inputs, method)?;
    let ranges: Vec<Interval> = inputs.iter().map(TaylorModel::bound).collect();
    let ibp = interval_eval(net, &ranges);
    Ok(models.iter().zip(ibp).map(|(m, r)| m.bound().intersect(r).unwrap_or_else(|| m.bound())).collect())
}

/// Input models of a box cell: `x_j = mid_j + rad_j z_j` (see [`TaylorModel::from_box`]).
pub fn box_inputs(bounds: &[Interval], order: u32) -> Result<Vec<TaylorModel>, BoundError> {
    Ok(TaylorModel::from_box(bounds, order)?)
}

/// Checks the network's dimensions and the input models; returns the models' common
/// variable count.
fn check_inputs(net: &Network, inputs: &[TaylorModel]) -> Result<usize, BoundError> {
    let mut width = net.inputs;
    let layers_ok = net.layers.iter().all(|l| {
        let ok = l.cols == width && l.weights.len() == l.rows * l.cols && l.bias.len() == l.rows;
        width = l.rows;
        ok
    });
    let outs = net.outputs();
    if !layers_ok
        || net.layers.is_empty()
        || net.input_offset.len() != net.inputs
        || net.input_scale.len() != net.inputs
        || net.output_offset.len() != outs
        || net.output_scale.len() != outs
    {
        return Err(BoundError::BadNetwork);
    }
    if inputs.len() != net.inputs {
        return Err(BoundError::InputCount { expected: net.inputs, got: inputs.len() });
    }
    let nvars = inputs.first().map_or(0, TaylorModel::nvars);
    if inputs.iter().any(|t| t.nvars() != nvars) {
        return Err(BoundError::VarCount);
    }
    for (j, t) in inputs.iter().enumerate() {
        if !t.bound().is_bounded() {
            return Err(BoundError::Unbounded { input: j });
        }
    }
    Ok(nvars)
}
