//! A sound Lipschitz bound of a network in the infinity norm.

use super::Network;
use crate::check::netfile::Activation;

/// An upper bound `L` with `|N(x) - N(y)|_inf <= L |x - y|_inf` for all x, y (input and
/// output transforms included): the product over layers of the largest absolute row sum
/// times the activation's Lipschitz constant (ReLU, tanh, linear 1; sigmoid 1/4). Every
/// operation rounds upward (values are non-negative, so rounding to nearest and stepping
/// up one ulp is an upper bound), so the result is sound under floating point.
pub fn lipschitz_bound(net: &Network) -> f64 {
    let up = |x: f64| if x.is_finite() { x.next_up() } else { x };
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut l = max_abs(&net.input_scale);
    for layer in &net.layers {
        let mut norm = 0.0f64;
        for i in 0..layer.rows {
            let row = &layer.weights[i * layer.cols..(i + 1) * layer.cols];
            let sum = row.iter().fold(0.0, |s, w| up(s + w.abs()));
            norm = norm.max(sum);
        }
        let act = match layer.activation {
            Activation::Sigmoid => 0.25,
            _ => 1.0,
        };
        l = up(up(l * norm) * act);
    }
    up(l * max_abs(&net.output_scale))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::netfile::{NetFormat, read_network};

    #[test]
    fn bounds_the_saturated_feedback() {
        let text = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/examples/nets/saturated_feedback.json"))
            .unwrap_or_default();
        let file = read_network(&text, NetFormat::Json, None).unwrap_or_else(|e| panic!("{e}"));
        let net = Network::from(&file);
        let l = lipschitz_bound(&net);
        // |W1|_inf = 2.5, |W2|_inf = 2: the bound is 5, and the true constant (2.5) is below.
        assert!((5.0..5.0001).contains(&l), "{l}");
        let (a, b) = ([0.1, 0.0], [0.0, 0.1]);
        let d = (net.eval(&a)[0] - net.eval(&b)[0]).abs();
        assert!(d <= l * 0.1);
    }
}
