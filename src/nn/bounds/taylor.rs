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
use crate::numeric::rounding::add_up;
use crate::numeric::taylor::affine_image;
use crate::numeric::{Interval, TaylorModel, TmError, Univariate};

/// Pieces of the mean-value bound of `f(x) - l x` for the linear tanh/sigmoid model.
const LINEAR_PIECES: usize = 16;

/// A neuron's value: a Taylor model in the cell variables plus `sum_s g[s] e_s`, where
/// `e_s in [-1, 1]` is the error of an earlier relaxation (symbol `s`), shared by every
/// neuron that depends on it (zonotope-style, as DeepZ): relaxation errors then cancel
/// through later layers instead of adding up in absolute value.
#[derive(Clone)]
struct Value {
    tm: TaylorModel,
    g: Vec<f64>,
}

/// Remainders narrower than this stay in the Taylor model (rounding residue).
const SYMBOL_MIN_RADIUS: f64 = 1e-300;

impl Value {
    /// The range: the model's bound plus the symbols' `sum |g_s|`.
    fn bound(&self) -> Interval {
        let mag = self.g.iter().fold(0.0, |acc, c| add_up(acc, c.abs()));
        self.tm.bound() + Interval::from_bounds(-mag, mag)
    }

    /// `k * self`, the coefficients' rounding in the remainder.
    fn scale(&self, k: f64) -> Value {
        let mut err = 0.0;
        let g = self.g.iter().map(|c| exact_or_err(Interval::point(*c) * Interval::point(k), &mut err)).collect();
        Value { tm: self.tm.mul_scalar(k).add_interval(Interval::from_bounds(-err, err)), g }
    }

    /// Moves `extra` (an interval added to the value) and the model's remainder into one
    /// new symbol `symbol` (its centre into the constant).
    fn with_symbol(mut self, extra: Interval, symbol: usize) -> Result<Value, TmError> {
        let r = self.tm.remainder() + extra;
        let c = r.mid();
        let rad = (r - Interval::point(c)).mag();
        self.g.resize(symbol + 1, 0.0);
        if rad > SYMBOL_MIN_RADIUS && rad.is_finite() {
            self.tm = self.tm.with_remainder(Interval::ZERO).add_interval(Interval::point(c));
            self.g[symbol] = rad;
        } else {
            self.tm = self.tm.add_interval(extra);
        }
        Ok(self)
    }

    /// The Taylor model with the symbols bounded into its remainder.
    fn into_model(self) -> TaylorModel {
        let mag = self.g.iter().fold(0.0, |acc, c| add_up(acc, c.abs()));
        self.tm.add_interval(Interval::from_bounds(-mag, mag))
    }
}

/// The midpoint of `v`; `err` grows by the distance to its ends.
fn exact_or_err(v: Interval, err: &mut f64) -> f64 {
    let m = v.mid();
    *err = add_up(*err, (v - Interval::point(m)).mag());
    m
}

/// See the module documentation and [`super::enclose`]. Result order:
/// `max(order, inputs' order)`.
pub fn taylor_enclose(net: &Network, inputs: &[TaylorModel], order: u32) -> Result<Vec<TaylorModel>, BoundError> {
    let nvars = check_inputs(net, inputs)?;
    let order = inputs.iter().map(TaylorModel::order).fold(order, u32::max);
    // Each input's remainder is its own symbol from the start: every first-layer neuron
    // reads the same unknown value, so its weights combine with signs instead of each
    // neuron taking it in absolute value (the inputs' remainders are what is left of
    // earlier steps' errors when the state could not be shrink-wrapped).
    let mut a: Vec<Value> = Vec::with_capacity(inputs.len());
    for (j, (g, (&o, &s))) in inputs.iter().zip(net.input_offset.iter().zip(&net.input_scale)).enumerate() {
        let v = Value { tm: g.with_order(order).add_interval(-Interval::point(o)).mul_scalar(s), g: Vec::new() };
        a.push(v.with_symbol(Interval::ZERO, j)?);
    }
    let mut ranges: Vec<Interval> = a.iter().map(Value::bound).collect();
    let mut symbols = a.iter().map(|v| v.g.len()).max().unwrap_or(0);
    for layer in &net.layers {
        let ibp = affine(layer, &ranges);
        // the layer's values are read once, by the affine image: moved, not copied
        let (tms, shared): (Vec<TaylorModel>, Vec<Vec<f64>>) = a.drain(..).map(|v| (v.tm, v.g)).unzip();
        let rows = affine_image(nvars, order, &layer.weights, &layer.bias, &tms, &shared)?;
        let mut next = Vec::with_capacity(layer.rows);
        let mut next_ranges = Vec::with_capacity(layer.rows);
        for (row, zi) in rows.into_iter().zip(&ibp) {
            let z = Value { tm: row.model, g: row.shared };
            let zb = z.bound();
            let r = zb.intersect(*zi).unwrap_or(zb);
            let out = activation_value(layer.activation, z, r, symbols)?;
            if out.g.len() > symbols {
                symbols = out.g.len();
            }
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
            y.into_model().add_interval(-Interval::point(o)).mul_scalar(s)
        })
        .collect())
}

/// The activation of one neuron whose value `z` has its range in `r`: ReLU and the linear
/// tanh/sigmoid models keep the symbols (`l z` plus a new symbol for the relaxation
/// error); without symbols, tanh/sigmoid may also use their Taylor composition.
fn activation_value(act: Activation, z: Value, r: Interval, symbol: usize) -> Result<Value, BoundError> {
    let (lo, hi) = (r.lo(), r.hi());
    match act {
        Activation::Linear => Ok(z),
        Activation::Relu if lo >= 0.0 => Ok(z),
        Activation::Relu if hi <= 0.0 => {
            Ok(Value { tm: TaylorModel::constant(z.tm.nvars(), z.tm.order(), Interval::ZERO)?, g: Vec::new() })
        }
        Activation::Relu => {
            let (l, rem) = relu_chord(r);
            Ok(z.scale(l).with_symbol(rem, symbol)?)
        }
        Activation::Tanh | Activation::Sigmoid if z.g.iter().all(|c| *c == 0.0) => {
            let out = activation_model(act, &z.tm, r)?;
            Ok(Value { tm: out, g: Vec::new() }.with_symbol(Interval::ZERO, symbol)?)
        }
        Activation::Tanh | Activation::Sigmoid => {
            // The symbols kept through the chord (`l z` plus a new error symbol), or the
            // symbols bounded into the model and the best single-model relaxation
            // (Taylor composition, chord, constant): the narrower new error wins.
            let folded = activation_model(act, &z.clone().into_model(), r)?;
            match linear_slope(act, r) {
                Some((l, rem)) if rem.width_up() < folded.remainder().width_up() => {
                    Ok(z.scale(l).with_symbol(rem, symbol)?)
                }
                _ => Ok(Value { tm: folded, g: Vec::new() }.with_symbol(Interval::ZERO, symbol)?),
            }
        }
    }
}

/// The chord slope `l = hi / (hi - lo)` of ReLU over `r` (which straddles 0) and the hull
/// `R` of `relu(x) - l x` over it (at the ends and 0, where its extremes are).
fn relu_chord(r: Interval) -> (f64, Interval) {
    let (lo, hi) = (r.lo(), r.hi());
    let l = (hi / (hi - lo)).clamp(0.0, 1.0);
    let li = Interval::point(l);
    (l, Interval::ZERO.hull(-li * Interval::point(lo)).hull((Interval::ONE - li) * Interval::point(hi)))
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
    let (l, rem) = relu_chord(r);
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
/// `act(x) - l x` for every `x in r` (see [`linear_slope`]).
fn linear_model(act: Activation, t: &TaylorModel, r: Interval) -> Option<TaylorModel> {
    let (l, rem) = linear_slope(act, r)?;
    Some(t.mul_scalar(l).add_interval(rem))
}

/// The chord slope `l` of `act` over `r` and an enclosure `R` of `act(x) - l x` for every
/// `x in r` (mean-value form on [`LINEAR_PIECES`] pieces).
fn linear_slope(act: Activation, r: Interval) -> Option<(f64, Interval)> {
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
    Some((l, rem?))
}
