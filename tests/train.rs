//! `hnnc train`: backpropagation against finite differences, determinism, and end-to-end
//! training of a single and a hierarchical planner on the double integrator.

use hnnc::check::netfile::{Activation, NetFormat, read_network};
use hnnc::train::mlp::{Mlp, Rng};
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-train-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn hnnc(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hnnc")).args(args).current_dir(dir).output().unwrap()
}

#[test]
fn backprop_matches_finite_differences() {
    let mut rng = Rng(42);
    let acts = [Activation::Relu, Activation::Tanh, Activation::Sigmoid];
    let mut net = Mlp::new(&[3, 5, 4, 4, 2], Activation::Tanh, Activation::Linear, &mut rng);
    for (k, l) in net.layers.iter_mut().enumerate().take(3) {
        l.activation = acts[k];
        // Biases away from zero so ReLU kinks are not hit by the differences.
        l.bias.iter_mut().for_each(|b| *b = 0.3 * (rng.next_f64() - 0.5));
    }
    let x = [0.3, -0.7, 1.1];
    let y = [0.2, -0.4];
    let mask = [true, true];
    let mut grad = vec![0.0; net.param_count()];
    net.accumulate(&x, &y, &mask, &mut grad);
    let p0 = net.params();
    let h = 1e-6;
    for i in 0..p0.len() {
        let mut p = p0.clone();
        p[i] += h;
        net.set_params(&p);
        let lp = net.accumulate(&x, &y, &mask, &mut vec![0.0; p0.len()]);
        p[i] -= 2.0 * h;
        net.set_params(&p);
        let lm = net.accumulate(&x, &y, &mask, &mut vec![0.0; p0.len()]);
        let fd = (lp - lm) / (2.0 * h);
        assert!(
            (fd - grad[i]).abs() <= 1e-6 + 1e-4 * fd.abs(),
            "parameter {i}: backprop {} vs finite difference {fd}",
            grad[i]
        );
    }
    net.set_params(&p0);
    // A masked output contributes nothing.
    let mut g2 = vec![0.0; p0.len()];
    let l2 = net.accumulate(&x, &y, &[false, false], &mut g2);
    assert_eq!(l2, 0.0);
    assert!(g2.iter().all(|g| *g == 0.0));
}

const SINGLE: &str = r#"import std.vehicles

network feedback = "nets/feedback.json"

planner Expert for DoubleIntegrator {
    every 0.1 s
    a = clamp(-1 * x - 1.5 * v, -1, 1)
}

planner Learned for DoubleIntegrator {
    every 0.1 s
    a = feedback(x, v)
}

scenario Start for DoubleIntegrator {
    initial { x in [-1, 1]; v in [-1, 1] }
    horizon 3 s
}

train Learned from Expert on Start {
    hidden [16, 16] tanh
    output tanh
    samples 200
    seed 3
    epochs 60
}
"#;

fn read(path: &Path) -> hnnc::check::netfile::NetFile {
    read_network(&std::fs::read(path).unwrap(), NetFormat::Json, None).unwrap()
}

#[test]
#[allow(clippy::disallowed_methods)] // plain f64 sqrt in a test
fn single_planner_trains_checks_and_is_deterministic() {
    let dir = temp_dir("single");
    std::fs::write(dir.join("spec.hnn"), SINGLE).unwrap();
    let out = hnnc(&["train", "spec.hnn"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("wrote"));
    let file = dir.join("nets/feedback.json");
    let first = std::fs::read(&file).unwrap();
    let net = read(&file);
    // Held-out trajectories (starts the training never saw, exact double-integrator steps
    // of 0.1 s): RMS error below 0.05 and worst error below 0.2 (the expert is in [-1, 1]).
    let mut rng = Rng(987);
    let (mut sum, mut n, mut worst) = (0.0, 0usize, 0.0_f64);
    for _ in 0..20 {
        let (mut x, mut v) = (2.0 * rng.next_f64() - 1.0, 2.0 * rng.next_f64() - 1.0);
        for _ in 0..30 {
            let a = (-x - 1.5 * v).clamp(-1.0, 1.0);
            let e = net.eval(&[x, v])[0] - a;
            sum += e * e;
            n += 1;
            worst = worst.max(e.abs());
            x += 0.1 * v + 0.005 * a;
            v += 0.1 * a;
        }
    }
    let rms = (sum / n as f64).sqrt();
    assert!(rms < 0.05 && worst < 0.2, "held-out RMS error {rms}, worst {worst}");
    assert!(hnnc(&["check", "spec.hnn"], &dir).status.success());
    // Same seed: byte-identical file.
    let again = hnnc(&["train", "spec.hnn"], &dir);
    assert!(again.status.success());
    assert_eq!(first, std::fs::read(&file).unwrap());
}

const HIERARCHICAL: &str = r#"import std.vehicles

network mu = "nets/mu.json"
network k_push = "nets/push.json"
network k_brake = "nets/brake.json"

planner Expert for DoubleIntegrator {
    every 0.1 s
    behavior rule(x, v) {
        push  if x < -0.5
        brake otherwise
    }
    mode push  { a = 1 }
    mode brake { a = clamp(-1 * x - 1.5 * v, -1, 1) }
}

planner Learned for DoubleIntegrator {
    every 0.1 s
    behavior mu(x, v) {
        push  if mu < 0
        brake otherwise
    }
    mode push  { a = 0.5 * k_push(x, v) }
    mode brake { a = k_brake(x, v) }
}

scenario Start for DoubleIntegrator {
    initial { x in [-1, 1]; v in [-1, 1] }
    horizon 2 s
}

train Learned from Expert on Start {
    hidden [12, 12] tanh
    output tanh
    samples 150
    seed 1
    epochs 60
}
"#;

#[test]
fn hierarchical_planner_trains_behavior_and_modes() {
    let dir = temp_dir("hier");
    std::fs::write(dir.join("spec.hnn"), HIERARCHICAL).unwrap();
    let out = hnnc(&["train", "spec.hnn"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mu = read(&dir.join("nets/mu.json"));
    // The behavior network's sign picks the mode away from the boundary x = -0.5.
    for (x, v) in [(-0.9, 0.0), (-0.8, 0.5), (0.0, 0.0), (0.5, -0.5)] {
        let m = mu.eval(&[x, v])[0];
        assert_eq!(m < 0.0, x < -0.5, "mu({x}, {v}) = {m}");
    }
    // The push network learns a / 0.5 = 2.
    let push = read(&dir.join("nets/push.json"));
    assert!((push.eval(&[-0.8, 0.0])[0] - 2.0).abs() < 0.2);
    let brake = read(&dir.join("nets/brake.json"));
    assert!((brake.eval(&[0.2, 0.1])[0] - (-0.35)).abs() < 0.1);
    assert!(hnnc(&["check", "spec.hnn"], &dir).status.success());
}

#[test]
fn spec_errors_exit_2_and_unsupported_forms_exit_1() {
    let dir = temp_dir("errors");
    std::fs::write(dir.join("bad.hnn"), "train A from B on C {}\n").unwrap();
    assert_eq!(hnnc(&["train", "bad.hnn"], &dir).status.code(), Some(2));
    let unsupported = SINGLE.replace("a = feedback(x, v)", "a = feedback(x, v) + 0.5 * v");
    std::fs::write(dir.join("spec.hnn"), unsupported).unwrap();
    let out = hnnc(&["train", "spec.hnn"], &dir);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not support"));
}

#[test]
fn argmax_behavior_network_gets_one_output_per_mode() {
    let dir = temp_dir("argmax");
    let spec = HIERARCHICAL
        .replace(
            "behavior mu(x, v) {\n        push  if mu < 0\n        brake otherwise\n    }",
            "behavior mu(x, v) argmax { push, brake }",
        )
        .replace("a = 0.5 * k_push(x, v)", "a = 1")
        .replace("network k_push = \"nets/push.json\"\n", "");
    assert!(spec.contains("argmax"));
    std::fs::write(dir.join("spec.hnn"), spec).unwrap();
    let out = hnnc(&["train", "spec.hnn"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mu = read(&dir.join("nets/mu.json"));
    assert_eq!(mu.outputs(), 2);
    let push = mu.eval(&[-0.9, 0.0]);
    assert!(push[0] > push[1], "{push:?}");
    let brake = mu.eval(&[0.3, 0.0]);
    assert!(brake[1] > brake[0], "{brake:?}");
    assert!(hnnc(&["check", "spec.hnn"], &dir).status.success());
}

/// `hnnc train` regenerates the committed case-study networks bit for bit (run from a copy
/// of the spec with the same relative path, so the provenance in `meta` matches).
#[test]
fn the_case_study_networks_regenerate_bit_for_bit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (spec, nets) in [
        ("left_turn.hnn", &["single", "behavior", "stop", "yield", "proceed"][..]),
        ("highway_merging.hnn", &["single", "behavior", "yield", "proceed"][..]),
    ] {
        let folder = if spec == "left_turn.hnn" { "left_turn" } else { "merge" };
        let dir = temp_dir(&format!("regen-{folder}"));
        std::fs::create_dir_all(dir.join("specs")).unwrap();
        std::fs::copy(root.join("specs").join(spec), dir.join("specs").join(spec)).unwrap();
        let out = hnnc(&["train", &format!("specs/{spec}")], &dir);
        assert!(out.status.success(), "{spec}: {}", String::from_utf8_lossy(&out.stderr));
        for n in nets {
            let rel = format!("specs/nets/{folder}/{n}.json");
            let fresh = std::fs::read(dir.join(&rel)).unwrap();
            let committed = std::fs::read(root.join(&rel)).unwrap();
            assert!(fresh == committed, "{rel}: `hnnc train` wrote different bytes than the committed file");
        }
    }
}

/// The behavior network learns the expert's rules at every control step, not only where
/// the expert's trigger fires: with `trigger once` the expert holds `push` from its start
/// (x < -0.5) through x > 0.5, yet the rows of the states past x = -0.5 are labelled as its
/// rules decide there (brake, then push again past 0.5); a re-triggered planner calls the
/// network on such states. `Other` starts in brake, so that its network has data.
const HELD: &str = r#"import std.vehicles

network mu = "nets/mu.json"
network k_push = "nets/push.json"
network k_brake = "nets/brake.json"

planner Expert for DoubleIntegrator {
    every 0.1 s
    behavior rule(x, v) {
        push  if x < -0.5 or x > 0.5
        brake otherwise
    }
    trigger once
    mode push  { a = 1 }
    mode brake { a = clamp(-1 * x - 1.5 * v, -1, 1) }
}

planner Learned for DoubleIntegrator {
    every 0.1 s
    behavior mu(x, v) {
        push  if mu < 0
        brake otherwise
    }
    trigger once
    mode push  { a = 0.5 * k_push(x, v) }
    mode brake { a = k_brake(x, v) }
}

scenario Start for DoubleIntegrator {
    initial { x in [-1, -0.6]; v in [0, 0.5] }
    horizon 2 s
}

scenario Other for DoubleIntegrator {
    initial { x in [-0.4, 0.4]; v in [-0.2, 0.2] }
    horizon 2 s
}

train Learned from Expert on Start, Other {
    hidden [12, 12] tanh
    output tanh
    samples 100
    seed 1
    epochs 60
}
"#;

#[test]
fn behavior_rows_at_every_step_several_scenarios_and_the_seed_flag() {
    let dir = temp_dir("held");
    std::fs::write(dir.join("spec.hnn"), HELD).unwrap();
    let out = hnnc(&["train", "spec.hnn"], &dir);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    // 100 trajectories from each of the two scenarios.
    assert!(err.contains("on Start, Other (seed 1): 200 trajectories"), "{err}");
    let mu = read(&dir.join("nets/mu.json"));
    // Start's trajectories hold push from x < -0.5 to x > 1 (x(2 s) >= 1): the states
    // past 0.5, which only they visit, are labelled push by the rules at those steps.
    assert!(mu.eval(&[-0.9, 0.1])[0] < 0.0, "push at the start");
    assert!(mu.eval(&[0.0, 0.0])[0] > 0.0, "brake in the middle");
    assert!(mu.eval(&[1.5, 2.0])[0] < 0.0, "push past x = 0.5 (rules decide at every step)");
    let seed1 = std::fs::read(dir.join("nets/mu.json")).unwrap();
    // `--seed` replaces the train item's seed, recorded in the file's provenance.
    let out = hnnc(&["train", "spec.hnn", "--seed", "7"], &dir);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success() && err.contains("(seed 7)"), "{err}");
    let seed7 = std::fs::read(dir.join("nets/mu.json")).unwrap();
    assert_ne!(seed1, seed7, "another seed gives other weights");
    let meta: serde_json::Value = serde_json::from_slice(&seed7).unwrap();
    assert_eq!(meta["meta"]["seed"], 7);
    // An unknown training scenario is a spec error.
    std::fs::write(dir.join("bad.hnn"), HELD.replace("on Start, Other", "on Start, Missing")).unwrap();
    let out = hnnc(&["train", "bad.hnn"], &dir);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("Missing"));
}
