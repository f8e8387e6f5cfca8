//! Benchmarks: batched network evaluation and over-approximation per method.
//!
//! Peer networks come from `../shared/peers` (skipped with a message when absent).

use divan::Bencher;
use hnnc::check::netfile::{Activation, NetFormat, read_network};
use hnnc::nn::bounds::box_inputs;
use hnnc::nn::{Dense, Method, Network, enclose, output_ranges};
use hnnc::numeric::Interval;

fn main() {
    report_widths();
    divan::main();
}

fn peer(rel: &str) -> Option<Network> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/peers/").to_string() + rel;
    let bytes = std::fs::read(&path).ok()?;
    read_network(&bytes, NetFormat::Polar, None).ok().map(|f| Network::from(&f))
}

/// A 4 -> 10 -> 10 -> 1 network with fixed pseudo-random weights.
fn small_net() -> Network {
    let mut s = 0x1234_5678_u64;
    let mut rnd = move || {
        s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut layer = |rows: usize, cols: usize, activation| Dense {
        rows,
        cols,
        weights: (0..rows * cols).map(|_| rnd()).collect(),
        bias: (0..rows).map(|_| rnd()).collect(),
        activation,
    };
    let layers =
        vec![layer(10, 4, Activation::Tanh), layer(10, 10, Activation::Relu), layer(1, 10, Activation::Linear)];
    Network {
        inputs: 4,
        layers,
        input_offset: vec![0.0; 4],
        input_scale: vec![1.0; 4],
        output_offset: vec![0.0],
        output_scale: vec![1.0],
    }
}

const BATCH: usize = 1024;

fn eval_bench(bencher: Bencher, net: &Network) {
    let xs: Vec<f64> = (0..BATCH * net.inputs).map(|i| ((i as f64 * 0.618_033_988_75).fract() - 0.5) * 0.2).collect();
    let mut out = vec![0.0; BATCH * net.outputs()];
    bencher.counter(divan::counter::ItemsCount::new(BATCH)).bench_local(|| {
        net.eval_batch(divan::black_box(&xs), &mut out);
        divan::black_box(&out);
    });
}

/// Batched evaluation of 1024 points of a 4->10->10->1 network (items = points).
#[divan::bench]
fn eval_batch_4_10_10_1(bencher: Bencher) {
    eval_bench(bencher, &small_net());
}

/// Batched evaluation of 1024 points of ReachNN benchmark 5 (3 inputs, 3 x 100 ReLU).
#[divan::bench]
fn eval_batch_reachnn_b5(bencher: Bencher) {
    match peer("reachnn_benchmarks/nn_5_relu") {
        Some(net) => eval_bench(bencher, &net),
        None => eprintln!("skipped: ../shared/peers is absent"),
    }
}

const B1: [(f64, f64); 2] = [(0.8, 0.9), (0.5, 0.6)];
const B6: [(f64, f64); 4] = [(-0.77, -0.75), (-0.45, -0.43), (0.51, 0.54), (-0.3, -0.28)];

fn methods() -> [Method; 5] {
    [
        Method::Interval,
        Method::Taylor { order: 2 },
        Method::Taylor { order: 4 },
        Method::Bernstein { degree: 2 },
        Method::Bernstein { degree: 4 },
    ]
}

fn cell(b: &[(f64, f64)]) -> Vec<Interval> {
    b.iter().map(|&(l, h)| Interval::new(l, h).unwrap_or(Interval::ENTIRE)).collect()
}

fn cases() -> Vec<(&'static str, &'static [(f64, f64)])> {
    vec![
        ("reachnn_benchmarks/nn_1_relu", &B1),
        ("reachnn_benchmarks/nn_1_tanh", &B1),
        ("reachnn_benchmarks/nn_1_sigmoid", &B1),
        ("reachnn_benchmarks/nn_6_relu_tanh", &B6),
        ("reachnn_benchmarks/nn_6_tanh", &B6),
    ]
}

/// Prints the output-range width of every method on every case (once, before timing).
fn report_widths() {
    for (rel, b) in cases() {
        let Some(net) = peer(rel) else {
            eprintln!("skipped {rel}: ../shared/peers is absent");
            continue;
        };
        let Ok(inputs) = box_inputs(&cell(b), 1) else { continue };
        let widths: Vec<String> = methods()
            .iter()
            .map(|&m| match output_ranges(&net, &inputs, m) {
                Ok(r) => format!("{m}: {:.4e}", r[0].width_up()),
                Err(e) => format!("{m}: {e}"),
            })
            .collect();
        println!("width {rel}: {}", widths.join(", "));
    }
}

#[derive(Clone, Copy)]
struct Case {
    rel: &'static str,
    cell: &'static [(f64, f64)],
    method: Method,
}

impl std::fmt::Display for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.rel.trim_start_matches("reachnn_benchmarks/"), self.method)
    }
}

fn all_cases() -> Vec<Case> {
    cases()
        .into_iter()
        .filter(|(rel, _)| rel.contains("relu_tanh") || rel.ends_with("1_tanh"))
        .flat_map(|(rel, cell)| methods().into_iter().map(move |method| Case { rel, cell, method }))
        .collect()
}

/// Over-approximation time of one method on ReachNN B1 / B6 networks over their initial sets.
#[divan::bench(args = all_cases())]
fn enclose_initial_set(bencher: Bencher, case: Case) {
    let Some(net) = peer(case.rel) else {
        eprintln!("skipped {}: ../shared/peers is absent", case.rel);
        return;
    };
    let Ok(inputs) = box_inputs(&cell(case.cell), 1) else { return };
    bencher.bench_local(|| enclose(divan::black_box(&net), divan::black_box(&inputs), case.method));
}
