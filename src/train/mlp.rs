//! A dense feed-forward network with hand-written backpropagation and Adam, for
//! `hnnc train`. Plain `f64`: training is not a verdict.

use crate::check::netfile::Activation;
use crate::sim::splitmix64;

/// Layers are the network module's dense layers (`rows` outputs, `cols` inputs).
pub use crate::nn::Dense;

/// A multilayer perceptron.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    pub layers: Vec<Dense>,
}

/// A deterministic stream of numbers in `[0, 1)` (SplitMix64).
#[derive(Debug, Clone)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(1);
        (splitmix64(self.0) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A whole number in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n.saturating_sub(1))
    }
}

/// Derivative of the activation, given the pre-activation `z` and the value `a`.
fn derivative(act: Activation, z: f64, a: f64) -> f64 {
    match act {
        Activation::Relu => {
            if z > 0.0 {
                1.0
            } else {
                0.0
            }
        }
        Activation::Tanh => 1.0 - a * a,
        Activation::Sigmoid => a * (1.0 - a),
        Activation::Linear => 1.0,
    }
}

impl Mlp {
    /// Layers `sizes[0] -> sizes[1] -> ...`; hidden layers use `hidden`, the last `output`.
    /// Weights are uniform in `±sqrt(6 / (fan_in + fan_out))` (Glorot), biases 0.
    #[allow(clippy::disallowed_methods)]
    pub fn new(sizes: &[usize], hidden: Activation, output: Activation, rng: &mut Rng) -> Mlp {
        let n = sizes.len().saturating_sub(1);
        let layers = (0..n)
            .map(|k| {
                let (i, o) = (sizes[k], sizes[k + 1]);
                let limit = (6.0 / (i + o) as f64).sqrt();
                let weights = (0..i * o).map(|_| (2.0 * rng.next_f64() - 1.0) * limit).collect();
                let activation = if k + 1 == n { output } else { hidden };
                Dense { rows: o, cols: i, weights, bias: vec![0.0; o], activation }
            })
            .collect();
        Mlp { layers }
    }

    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.cols)
    }

    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.rows)
    }

    /// Number of trainable parameters (weights then biases, layer by layer).
    pub fn param_count(&self) -> usize {
        self.layers.iter().map(|l| l.weights.len() + l.bias.len()).sum()
    }

    /// Forward pass; returns pre-activations and activations per layer (activations[0] = x).
    fn forward_all(&self, x: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let mut zs = Vec::with_capacity(self.layers.len());
        let mut acts = vec![x.to_vec()];
        for l in &self.layers {
            let input = &acts[acts.len() - 1];
            let z: Vec<f64> = (0..l.rows)
                .map(|r| {
                    let row = &l.weights[r * l.cols..(r + 1) * l.cols];
                    row.iter().zip(input).map(|(w, v)| w * v).sum::<f64>() + l.bias[r]
                })
                .collect();
            let a: Vec<f64> = z.iter().map(|&v| l.activation.apply(v)).collect();
            zs.push(z);
            acts.push(a);
        }
        (zs, acts)
    }

    /// The network's output at `x`.
    pub fn forward(&self, x: &[f64]) -> Vec<f64> {
        self.forward_all(x).1.pop().unwrap_or_default()
    }

    /// Adds to `grad` (laid out like [`Mlp::param_count`]) the gradient of
    /// `0.5 * sum_i mask_i * (f(x)_i - y_i)^2` and returns that loss.
    pub fn accumulate(&self, x: &[f64], y: &[f64], mask: &[bool], grad: &mut [f64]) -> f64 {
        let (zs, acts) = self.forward_all(x);
        let out = &acts[acts.len() - 1];
        let mut loss = 0.0;
        let mut delta: Vec<f64> = out
            .iter()
            .zip(y)
            .zip(mask)
            .map(|((o, t), m)| {
                if *m {
                    loss += 0.5 * (o - t) * (o - t);
                    o - t
                } else {
                    0.0
                }
            })
            .collect();
        // Offsets of each layer's parameters in `grad`.
        let mut offsets = Vec::with_capacity(self.layers.len());
        let mut off = 0;
        for l in &self.layers {
            offsets.push(off);
            off += l.weights.len() + l.bias.len();
        }
        for k in (0..self.layers.len()).rev() {
            let l = &self.layers[k];
            for (r, d) in delta.iter_mut().enumerate() {
                *d *= derivative(l.activation, zs[k][r], acts[k + 1][r]);
            }
            let input = &acts[k];
            let base = offsets[k];
            for r in 0..l.rows {
                let d = delta[r];
                if d != 0.0 {
                    let g = &mut grad[base + r * l.cols..base + (r + 1) * l.cols];
                    g.iter_mut().zip(input).for_each(|(gi, v)| *gi += d * v);
                }
                grad[base + l.weights.len() + r] += d;
            }
            if k > 0 {
                let mut prev = vec![0.0; l.cols];
                for (row, d) in l.weights.chunks(l.cols.max(1)).zip(&delta) {
                    prev.iter_mut().zip(row).for_each(|(p, w)| *p += d * w);
                }
                delta = prev;
            }
        }
        loss
    }

    /// Every parameter, in gradient order.
    pub fn params(&self) -> Vec<f64> {
        self.layers.iter().flat_map(|l| l.weights.iter().chain(&l.bias).copied()).collect()
    }

    /// Sets every parameter, in gradient order.
    pub fn set_params(&mut self, p: &[f64]) {
        let mut i = 0;
        for l in &mut self.layers {
            for w in l.weights.iter_mut().chain(l.bias.iter_mut()) {
                *w = p[i];
                i += 1;
            }
        }
    }
}

/// Adam's state.
#[derive(Debug, Clone)]
pub struct Adam {
    pub lr: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl Adam {
    pub fn new(n: usize, lr: f64) -> Adam {
        Adam { lr, m: vec![0.0; n], v: vec![0.0; n], t: 0 }
    }

    /// One step on `params` with gradient `grad`.
    #[allow(clippy::disallowed_methods)]
    pub fn step(&mut self, params: &mut [f64], grad: &[f64]) {
        let (b1, b2, eps) = (0.9_f64, 0.999_f64, 1e-8);
        self.t += 1;
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        for i in 0..params.len() {
            self.m[i] = b1 * self.m[i] + (1.0 - b1) * grad[i];
            self.v[i] = b2 * self.v[i] + (1.0 - b2) * grad[i] * grad[i];
            let mh = self.m[i] / c1;
            let vh = self.v[i] / c2;
            params[i] -= self.lr * mh / (vh.sqrt() + eps);
        }
    }
}

/// A data set: rows of inputs, targets and a mask of which targets are known.
#[derive(Debug, Clone, Default)]
pub struct Data {
    pub x: Vec<Vec<f64>>,
    pub y: Vec<Vec<f64>>,
    pub mask: Vec<Vec<bool>>,
}

impl Data {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    pub fn push(&mut self, x: Vec<f64>, y: Vec<f64>, mask: Vec<bool>) {
        self.x.push(x);
        self.y.push(y);
        self.mask.push(mask);
    }
}

/// Mean squared error over the known targets of `rows` (0 when there are none).
pub fn mse(net: &Mlp, d: &Data, rows: &[usize]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for &r in rows {
        let out = net.forward(&d.x[r]);
        for ((o, t), m) in out.iter().zip(&d.y[r]).zip(&d.mask[r]) {
            if *m {
                sum += (o - t) * (o - t);
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// Fisher-Yates shuffle driven by `rng`.
pub fn shuffle(v: &mut [usize], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.below(i + 1);
        v.swap(i, j);
    }
}

/// Optimiser settings.
#[derive(Debug, Clone, Copy)]
pub struct Fit {
    pub epochs: u64,
    pub batch: usize,
    pub lr: f64,
}

/// Trains `net` on the rows `train` of `d` with Adam (learning rate decaying linearly to a
/// tenth) and mini-batches of `batch`;
/// `report(epoch, mean loss)` is called after each epoch.
pub fn fit(net: &mut Mlp, d: &Data, train: &[usize], opts: Fit, rng: &mut Rng, mut report: impl FnMut(u64, f64)) {
    let Fit { epochs, batch, lr } = opts;
    let n = net.param_count();
    let mut adam = Adam::new(n, lr);
    let mut order = train.to_vec();
    let mut params = net.params();
    let mut grad = vec![0.0; n];
    let batch = batch.max(1);
    for epoch in 1..=epochs {
        // The learning rate falls linearly to a tenth of `lr` over the epochs.
        adam.lr = lr * (1.0 - 0.9 * (epoch - 1) as f64 / epochs.max(1) as f64);
        shuffle(&mut order, rng);
        let mut total = 0.0;
        for chunk in order.chunks(batch) {
            grad.iter_mut().for_each(|g| *g = 0.0);
            for &r in chunk {
                total += net.accumulate(&d.x[r], &d.y[r], &d.mask[r], &mut grad);
            }
            let scale = 1.0 / chunk.len() as f64;
            grad.iter_mut().for_each(|g| *g *= scale);
            adam.step(&mut params, &grad);
            net.set_params(&params);
        }
        report(epoch, 2.0 * total / order.len().max(1) as f64);
    }
}

/// A seed for one network of one train item.
pub fn splitmix_seed(seed: u64, net: u64) -> u64 {
    splitmix64(seed ^ splitmix64(net.wrapping_add(0x5EED)))
}
