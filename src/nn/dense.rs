//! The dense form: each layer's weights in one row-major block.

use crate::check::netfile::{Activation, NetFile};

/// One layer: `out[i] = act(sum_j w[i * cols + j] * in[j] + bias[i])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub rows: usize,
    pub cols: usize,
    pub weights: Vec<f64>,
    pub bias: Vec<f64>,
    pub activation: Activation,
}

/// A feed-forward network with its input and output transforms (see `NetFile`).
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    pub inputs: usize,
    pub layers: Vec<Dense>,
    pub input_offset: Vec<f64>,
    pub input_scale: Vec<f64>,
    pub output_offset: Vec<f64>,
    pub output_scale: Vec<f64>,
}

impl From<&NetFile> for Network {
    fn from(f: &NetFile) -> Network {
        let layers = f
            .layers
            .iter()
            .map(|l| Dense {
                rows: l.weights.len(),
                cols: l.weights.first().map_or(0, Vec::len),
                weights: l.weights.iter().flatten().copied().collect(),
                bias: l.bias.clone(),
                activation: l.activation,
            })
            .collect();
        Network {
            inputs: f.inputs,
            layers,
            input_offset: f.input_offset.clone(),
            input_scale: f.input_scale.clone(),
            output_offset: f.output_offset.clone(),
            output_scale: f.output_scale.clone(),
        }
    }
}

/// The activation in plain floating point (simulation, not verification).
#[allow(clippy::disallowed_methods)]
fn activate(a: Activation, z: f64) -> f64 {
    match a {
        Activation::Relu => z.max(0.0),
        Activation::Tanh => z.tanh(),
        Activation::Sigmoid => 1.0 / (1.0 + (-z).exp()),
        Activation::Linear => z,
    }
}

impl Network {
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.rows)
    }

    /// Widest layer (inputs included): the scratch size one point needs.
    fn widest(&self) -> usize {
        self.layers.iter().map(|l| l.rows).chain([self.inputs]).max().unwrap_or(0)
    }

    /// The output at `x` (`x.len() == inputs`), after the output transform.
    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.outputs()];
        self.eval_batch(x, &mut out);
        out
    }

    /// Evaluates `n = xs.len() / inputs` points stored one after another into `out`
    /// (`n * outputs` values). Each point is computed with the same operations in the same
    /// order whatever `n` is, so results do not depend on the batch size.
    pub fn eval_batch(&self, xs: &[f64], out: &mut [f64]) {
        let (ni, no) = (self.inputs, self.outputs());
        if ni == 0 || no == 0 {
            return;
        }
        let w = self.widest();
        let mut a = vec![0.0; w];
        let mut b = vec![0.0; w];
        for (x, y) in xs.chunks_exact(ni).zip(out.chunks_exact_mut(no)) {
            for j in 0..ni {
                a[j] = (x[j] - self.input_offset[j]) * self.input_scale[j];
            }
            for layer in &self.layers {
                for (i, bi) in b[..layer.rows].iter_mut().enumerate() {
                    let row = &layer.weights[i * layer.cols..(i + 1) * layer.cols];
                    let mut z = layer.bias[i];
                    for (wij, aj) in row.iter().zip(&a[..layer.cols]) {
                        z += wij * aj;
                    }
                    *bi = activate(layer.activation, z);
                }
                std::mem::swap(&mut a, &mut b);
            }
            for i in 0..no {
                y[i] = self.output_scale[i] * (a[i] - self.output_offset[i]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::netfile::{NetFormat, read_network};

    fn peer(rel: &str) -> Option<NetFile> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/peers").join(rel);
        let bytes = std::fs::read(&path).ok()?;
        let format = crate::check::netfile::format_from_path(rel);
        read_network(&bytes, format, None).ok()
    }

    fn points(n: usize, dim: usize) -> Vec<f64> {
        (0..n * dim).map(|i| ((i as f64 * 0.618_033_988_75).fract() - 0.5) * 2.0).collect()
    }

    #[test]
    fn batches_give_the_same_bits_as_single_points() {
        let files = [
            "reachnn_benchmarks/nn_6_relu_tanh",
            "reachnn_benchmarks/nn_3_sigmoid",
            "arch_comp_onnx/NAV/nn-nav-set.onnx",
        ];
        let mut seen = 0;
        for rel in files {
            let Some(file) = peer(rel) else { continue };
            seen += 1;
            let net = Network::from(&file);
            let xs = points(97, net.inputs);
            let mut batch = vec![0.0; 97 * net.outputs()];
            net.eval_batch(&xs, &mut batch);
            for (k, x) in xs.chunks(net.inputs).enumerate() {
                let one = net.eval(x);
                assert_eq!(&batch[k * net.outputs()..(k + 1) * net.outputs()], one.as_slice(), "{rel} point {k}");
                // The reader's own forward pass is an independent implementation.
                for (a, b) in one.iter().zip(file.eval(x)) {
                    assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{rel}: {a} vs {b}");
                }
            }
        }
        if seen == 0 {
            eprintln!("skipped: ../shared/peers is absent");
        }
        // Always: the shipped example, against the formula it encodes.
        let text = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/examples/nets/saturated_feedback.json"))
            .unwrap_or_default();
        let file = read_network(&text, NetFormat::Json, None).unwrap_or_else(|e| panic!("{e}"));
        let net = Network::from(&file);
        for x in points(50, 2).chunks(2) {
            let z: f64 = -3.0 * x[0] - 1.5 * 3.0 * x[1];
            assert!((net.eval(&[3.0 * x[0], 3.0 * x[1]])[0] - z.clamp(-1.0, 1.0)).abs() < 1e-12);
        }
    }
}
