//! Interval bound propagation and an interval Jacobian (a local Lipschitz bound).

use crate::check::netfile::Activation;
use crate::nn::{Dense, Network};
use crate::numeric::Interval;

/// Encloses `act(z)` for every `z in z`. Sound under rounding.
pub(super) fn activate(a: Activation, z: Interval) -> Interval {
    match a {
        Activation::Relu => z.max(Interval::ZERO),
        Activation::Tanh => z.tanh(),
        Activation::Sigmoid => z.sigmoid(),
        Activation::Linear => z,
    }
}

/// Encloses `act'(z)` for every `z in z` where the derivative exists (ReLU: `[0, 1]` when
/// `z` reaches 0; that also covers its one-sided derivatives). Sound under rounding.
pub(super) fn derivative(a: Activation, z: Interval) -> Interval {
    match a {
        Activation::Relu if z.lo() > 0.0 => Interval::ONE,
        Activation::Relu if z.hi() < 0.0 => Interval::ZERO,
        Activation::Relu => Interval::from_bounds(0.0, 1.0),
        Activation::Tanh => {
            let d = Interval::ONE - z.tanh().sqr();
            d.intersect(Interval::from_bounds(0.0, 1.0)).unwrap_or(d)
        }
        Activation::Sigmoid => {
            let s = z.sigmoid();
            let d = s * (Interval::ONE - s);
            d.intersect(Interval::from_bounds(0.0, 0.25)).unwrap_or(d)
        }
        Activation::Linear => Interval::ONE,
    }
}

/// The input transform `(x_j - offset_j) * scale_j` in interval arithmetic.
pub(super) fn transform_inputs(net: &Network, x: &[Interval]) -> Vec<Interval> {
    x.iter()
        .zip(net.input_offset.iter().zip(&net.input_scale))
        .map(|(&xj, (&o, &s))| (xj - Interval::point(o)) * Interval::point(s))
        .collect()
}

/// The output transform `scale_i * (y_i - offset_i)` in interval arithmetic.
pub(super) fn transform_output(net: &Network, i: usize, y: Interval) -> Interval {
    let (o, s) = (net.output_offset.get(i).copied().unwrap_or(0.0), net.output_scale.get(i).copied().unwrap_or(1.0));
    Interval::point(s) * (y - Interval::point(o))
}

/// Pre-activations `W a + b` of one layer, in interval arithmetic.
pub(super) fn affine(layer: &Dense, a: &[Interval]) -> Vec<Interval> {
    (0..layer.rows)
        .map(|i| {
            let row = &layer.weights[i * layer.cols..(i + 1) * layer.cols];
            row.iter().zip(a).fold(Interval::point(layer.bias[i]), |z, (&w, &aj)| z + Interval::point(w) * aj)
        })
        .collect()
}

/// Encloses the network's outputs (transforms included) for every input in the box `x`
/// (`x.len() == net.inputs`): interval bound propagation. Sound under rounding.
pub fn interval_eval(net: &Network, x: &[Interval]) -> Vec<Interval> {
    let mut a = transform_inputs(net, x);
    for layer in &net.layers {
        a = affine(layer, &a).into_iter().map(|z| activate(layer.activation, z)).collect();
    }
    a.into_iter().enumerate().map(|(i, y)| transform_output(net, i, y)).collect()
}

/// Encloses `d N_i(mid + rad u) / d u_j` for every `u` with `mid + rad u` in the box `x`
/// (wherever the derivative exists; the network is Lipschitz, so along any segment
/// `|N_i(x) - N_i(y)| <= sum_j sup |J_ij| |u_j - v_j|`). Row `i` holds output `i`.
/// Forward-mode propagation of the interval Jacobian. Sound under rounding.
pub fn interval_jacobian_u(net: &Network, x: &[Interval], rad: &[f64]) -> Vec<Vec<Interval>> {
    let n = net.inputs;
    let mut a = transform_inputs(net, x);
    // jac[k][j] = d a_k / d u_j
    let mut jac: Vec<Vec<Interval>> = (0..n)
        .map(|k| {
            let mut row = vec![Interval::ZERO; n];
            row[k] = Interval::point(net.input_scale[k]) * Interval::point(rad.get(k).copied().unwrap_or(0.0));
            row
        })
        .collect();
    for layer in &net.layers {
        let z = affine(layer, &a);
        let mut next = Vec::with_capacity(layer.rows);
        for (i, zi) in z.iter().enumerate() {
            let row = &layer.weights[i * layer.cols..(i + 1) * layer.cols];
            let mut jrow = vec![Interval::ZERO; n];
            for (&w, jk) in row.iter().zip(&jac) {
                if w == 0.0 {
                    continue;
                }
                let wi = Interval::point(w);
                for (acc, &d) in jrow.iter_mut().zip(jk) {
                    *acc = *acc + wi * d;
                }
            }
            let d = derivative(layer.activation, *zi);
            next.push(jrow.into_iter().map(|v| v * d).collect());
        }
        jac = next;
        a = z.into_iter().map(|zi| activate(layer.activation, zi)).collect();
    }
    jac.into_iter()
        .enumerate()
        .map(|(i, row)| {
            let s = Interval::point(net.output_scale.get(i).copied().unwrap_or(1.0));
            row.into_iter().map(|v| v * s).collect()
        })
        .collect()
}
