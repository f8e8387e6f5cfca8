//! Layer-by-layer Taylor-model propagation (the POLAR method).
//!
//! Every neuron's pre-activation `z = b + sum_j w_j a_j` is computed in Taylor-model
//! arithmetic (`mul_scalar`, `add`: rounding into the remainder). Its range `r` is the
//! model's bound intersected with the interval-propagation range (both valid). The
//! activation is then replaced by a sound model over `r`:
//!
//! * ReLU: the model itself when `r >= 0`, zero when `r <= 0`; otherwise the chord slope
//!   `l = hi / (hi - lo)` (any `f64` in `[0, 1]`) with `relu(x) - l x` bounded over `r`
//!   in interval arithmetic (`hull(0, -l lo, (1 - l) hi)`: the difference is piecewise
//!   linear with its extrema at `lo`, `0`, `hi`).
//! * tanh / sigmoid: of `compose` (Taylor expansion with a Lagrange remainder), a linear
//!   model `l x + R` with `l` the chord slope and `R` enclosing `f(x) - l x` over `r`
//!   (mean-value form on 16 pieces), and the constant `f(r)` (midpoint plus remainder),
//!   the one with the narrowest remainder (the uncertainty that loses the dependency on
//!   the cell variables).
//!
//! The output transform is applied in Taylor-model arithmetic as well.

use super::interval::{activate, affine, derivative};
use super::{BoundError, check_inputs};
use crate::check::netfile::Activation;
use crate::nn::Network;
use crate::numeric::{Interval, TaylorModel, TmError, Univariate};

/// Pieces of the mean-value bound of `f(x) - l x` for the linear tanh/sigmoid model.
const LINEAR_PIECES: usize = 16;

/// See the module documentation and [`super::enclose`]. Result order:
/// `max(order, inputs' order)`.
pub fn taylor_enclose(net: &Network, inputs: &[TaylorModel], order: u32) -> Result<Vec<TaylorModel>, BoundError> {
    let nvars = check_inputs(net, inputs)?;
    let order = inputs.iter().map(TaylorModel::order).fold(order, u32::max);
    let mut a: Vec<TaylorModel> = inputs
        .iter()
        .zip(net.input_offset.iter().zip(&net.input_scale))
        .map(|(g, (&o, &s))| g.with_order(order).add_interval(-Interval::point(o)).mul_scalar(s))
        .collect();
    let mut ranges: Vec<Interval> = a.iter().map(TaylorModel::bound).collect();
    for layer in &net.layers {
        let ibp = affine(layer, &ranges);
        let mut next = Vec::with_capacity(layer.rows);
        let mut next_ranges = Vec::with_capacity(layer.rows);
        for (i, zi) in ibp.iter().enumerate() {
            let row = &layer.weights[i * layer.cols..(i + 1) * layer.cols];
            let mut z = TaylorModel::constant(nvars, order, Interval::point(layer.bias[i]))?;
            for (&w, aj) in row.iter().zip(&a) {
                if w != 0.0 {
                    z = z.add(&aj.mul_scalar(w))?;
                }
            }
            let zb = z.bound();
            let r = zb.intersect(*zi).unwrap_or(zb);
            let out = activation_model(layer.activation, &z, r)?;
            let ob = out.bound();
            let act = activate(layer.activation, r);
            next_ranges.push(ob.intersect(act).unwrap_or(ob));
            next.push(out);
        }
        a = next;
        ranges = next_ranges;
    }
    Ok(a.into_iter()
        .enumerate()
        .map(|(i, y)| {
            let (o, s) = (net.output_offset[i], net.output_scale[i]);
            y.add_interval(-Interval::point(o)).mul_scalar(s)
        })
        .collect())
}

/// A model of `relu(x)` for every function `x` modelled by `t`, whose range is in `r`: the
/// identity or zero when the range has a sign, otherwise the chord relaxation
/// `relu(x) in l x + R`, `l = hi / (hi - lo)`, with `R` the hull of `relu(x) - l x` at the
/// range ends and 0 (where its extremes are). Sound under rounding.
pub fn relu_model(t: &TaylorModel, r: Interval) -> Result<TaylorModel, TmError> {
    let (lo, hi) = (r.lo(), r.hi());
    if lo >= 0.0 {
        return Ok(t.clone());
    }
    if hi <= 0.0 {
        return TaylorModel::constant(t.nvars(), t.order(), Interval::ZERO);
    }
    let l = (hi / (hi - lo)).clamp(0.0, 1.0);
    let li = Interval::point(l);
    let rem = Interval::ZERO.hull(-li * Interval::point(lo)).hull((Interval::ONE - li) * Interval::point(hi));
    Ok(t.mul_scalar(l).add_interval(rem))
}

/// A model of `act(x)` for every function `x` modelled by `t`, whose range is in `r`.
fn activation_model(act: Activation, t: &TaylorModel, r: Interval) -> Result<TaylorModel, BoundError> {
    let (nvars, order) = (t.nvars(), t.order());
    match act {
        Activation::Linear => Ok(t.clone()),
        Activation::Relu => Ok(relu_model(t, r)?),
        Activation::Tanh | Activation::Sigmoid => {
            let f = if act == Activation::Tanh { Univariate::Tanh } else { Univariate::Sigmoid };
            let constant = TaylorModel::constant(nvars, order, activate(act, r))?;
            let mut best = constant;
            let mut candidates = Vec::with_capacity(2);
            if let Ok(c) = t.compose(f) {
                candidates.push(c);
            }
            if let Some(lin) = linear_model(act, t, r) {
                candidates.push(lin);
            }
            for c in candidates {
                if c.remainder().width_up() < best.remainder().width_up() {
                    best = c;
                }
            }
            Ok(best)
        }
    }
}

/// `l t + R` with `l` the chord slope of `act` over `r` and `R` enclosing
/// `act(x) - l x` for every `x in r` (mean-value form on [`LINEAR_PIECES`] pieces).
fn linear_model(act: Activation, t: &TaylorModel, r: Interval) -> Option<TaylorModel> {
    let (lo, hi) = (r.lo(), r.hi());
    if lo >= hi || !r.is_bounded() {
        return None;
    }
    let flo = activate(act, Interval::point(lo)).mid();
    let fhi = activate(act, Interval::point(hi)).mid();
    let l = (fhi - flo) / (hi - lo);
    if !l.is_finite() {
        return None;
    }
    let li = Interval::point(l);
    let step = (hi - lo) / LINEAR_PIECES as f64;
    let mut rem: Option<Interval> = None;
    for k in 0..LINEAR_PIECES {
        let a = if k == 0 { lo } else { lo + step * k as f64 };
        let b = if k + 1 == LINEAR_PIECES { hi } else { lo + step * (k + 1) as f64 };
        let (a, b) = (a.min(hi), b.min(hi).max(a.min(hi)));
        let piece = Interval::from_bounds(a, b);
        let m = piece.mid();
        let mi = Interval::point(m);
        let g_mid = activate(act, mi) - li * mi;
        let slope = derivative(act, piece) - li;
        let g = g_mid + slope * (piece - mi);
        rem = Some(rem.map_or(g, |x| x.hull(g)));
    }
    Some(t.mul_scalar(l).add_interval(rem?))
}
