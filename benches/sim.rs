//! Throughput of closed-loop sampling: the left-turn hierarchical planner of the language
//! reference (24 steps of 0.5 s, behavior and mode networks 4-10-10-1 ReLU/ReLU/tanh; a
//! flow polynomial in time), and TORA (a flow integrated by RK4).
//!
//! `cargo bench --bench sim`; items/s is trajectories per second over rayon's
//! global pool (all cores).

use hnnc::sim::{Loop, load_networks, sample_block};
use std::path::PathBuf;

fn main() {
    divan::main();
}

/// A 4-10-10-1 network with deterministic pseudo-random weights (scaled by 1/sqrt(fan-in)).
#[allow(clippy::disallowed_methods)]
fn mlp(seed: u64) -> String {
    let mut k = 0u64;
    let mut next = |scale: f64| {
        k += 1;
        let u = hnnc::sim::uniform(seed, k, 0) * 2.0 - 1.0;
        format!("{:.6}", u * scale)
    };
    let mut layer = |rows: usize, cols: usize, act: &str| {
        let s = 1.0 / (cols as f64).sqrt();
        let w: Vec<String> =
            (0..rows).map(|_| format!("[{}]", (0..cols).map(|_| next(s)).collect::<Vec<_>>().join(", "))).collect();
        let b: Vec<String> = (0..rows).map(|_| next(0.1)).collect();
        format!(r#"{{"weights": [{}], "bias": [{}], "activation": "{act}"}}"#, w.join(", "), b.join(", "))
    };
    let layers = [layer(10, 4, "relu"), layer(10, 10, "relu"), layer(1, 10, "tanh")];
    format!(
        r#"{{"format": "hnnc-network", "version": 1, "inputs": 4, "input_scale": [0.02, 0.1, 0.1, 0.1], "layers": [{}]}}"#,
        layers.join(", ")
    )
}

/// The left-turn spec of the language reference with generated networks, compiled.
pub fn left_turn() -> Loop {
    let dir = std::env::temp_dir().join(format!("hnnc-sim-bench-{}", std::process::id()));
    let nets = dir.join("nets/left_turn");
    std::fs::create_dir_all(&nets).unwrap_or_else(|e| panic!("{e}"));
    for (i, name) in ["single", "behavior", "stop", "yield", "proceed"].iter().enumerate() {
        std::fs::write(nets.join(format!("{name}.json")), mlp(i as u64 + 11)).unwrap_or_else(|e| panic!("{e}"));
    }
    let spec = dir.join("left_turn.hnn");
    let src = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/left_turn.hnn"));
    std::fs::copy(&src, &spec).unwrap_or_else(|e| panic!("{e}"));
    let checked = hnnc::check::check_file(&spec, &hnnc::check::DiskFiles, &hnnc::check::Options::from_env());
    assert!(!checked.has_errors());
    let file = hnnc::plan::build(&checked.model, &checked.sources, "left_turn.hnn");
    let plan = file
        .plans
        .iter()
        .find(|p| p.planner == "Hierarchical" && p.scenario == "FixedWindow")
        .unwrap_or_else(|| panic!("no block"));
    let nets = load_networks(plan).unwrap_or_else(|e| panic!("{e}"));
    Loop::new(plan, &nets).unwrap_or_else(|e| panic!("{e}"))
}

const N: u64 = 1 << 20;

#[divan::bench(sample_count = 5, sample_size = 1)]
fn hierarchical_fixed_window(bencher: divan::Bencher) {
    let lp = left_turn();
    let stats = sample_block(&lp, 4096, 1, 0);
    let (flops, select) = lp.flops_per_trajectory();
    eprintln!(
        "left turn: {} steps, {flops} flops/trajectory over the full horizon ({select} in the behavior layer); \
         in 4096 samples: {} violations, {} goals, modes {:?}",
        lp.horizon_steps, stats.violations, stats.goals, stats.modes
    );
    bencher.counter(divan::counter::ItemsCount::new(N)).bench(|| sample_block(&lp, N, 1, 0));
}

/// Full-horizon work: no goal, so that no trajectory leaves early.
#[divan::bench(sample_count = 5, sample_size = 1)]
fn hierarchical_fixed_window_no_goal(bencher: divan::Bencher) {
    let mut lp = left_turn();
    lp.goals.clear();
    bencher.counter(divan::counter::ItemsCount::new(N)).bench(|| sample_block(&lp, N, 1, 0));
}

/// A closed loop whose flow is not polynomial in time (RK4): TORA with the ReLU + tanh
/// controller on `Goal` (`specs/benchmarks/tora.hnn`, 10 steps of 0.5 s, 4-20-20-20-1).
fn tora() -> Loop {
    let spec = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/benchmarks/tora.hnn"));
    let checked = hnnc::check::check_file(&spec, &hnnc::check::DiskFiles, &hnnc::check::Options::from_env());
    assert!(!checked.has_errors());
    let file = hnnc::plan::build(&checked.model, &checked.sources, &spec.display().to_string());
    let plan = file
        .plans
        .iter()
        .find(|p| p.planner == "C_relutanh" && p.scenario == "Goal")
        .unwrap_or_else(|| panic!("no block"));
    let nets = load_networks(plan).unwrap_or_else(|e| panic!("{e}"));
    Loop::new(plan, &nets).unwrap_or_else(|e| panic!("{e}"))
}

const N_RK4: u64 = 1 << 16;

#[divan::bench(sample_count = 5, sample_size = 1)]
fn tora_rk4(bencher: divan::Bencher) {
    let lp = tora();
    assert!(lp.poly_degree().is_none(), "TORA's flow is integrated by RK4");
    eprintln!("tora: {}", lp.integration());
    bencher.counter(divan::counter::ItemsCount::new(N_RK4)).bench(|| sample_block(&lp, N_RK4, 1, 0));
}
