//! The defects of issue 14 ("Soundness first"), one exact-answer spec each in
//! `tests/soundness/` (derivations in each spec's doc comment). Every test here fails on
//! the engine before the fix (commit 33a466a): it answered SAFE on the unsafe specs and
//! UNSAFE, with a counterexample that is none, on the safe ones.
//!
//! Checked from the report alone: the verdict; for UNSAFE, the validated replay's proof
//! (its start inside the initial set, its state box inside the unsafe set for every
//! reading of the set's interval coefficients, its entry time where the closed form puts
//! the violation); for SAFE, the closed-form trajectories inside the flowpipe and the
//! expected windows.

// The closed forms are evaluated in plain f64: the flowpipe boxes are far wider than that
// rounding.
#![allow(clippy::disallowed_methods)]

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `hnnc verify tests/soundness/NAME.hnn --report`: the block's result and the plan.
fn verify(name: &str) -> (Value, Value) {
    let spec = root().join("tests/soundness").join(format!("{name}.hnn"));
    let dir = std::env::temp_dir().join(format!("hnnc-soundness-{name}-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let report = dir.join("report.json");
    let plan = dir.join("plan.json");
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_hnnc")).args(args).output();
        match out {
            Ok(o) => o,
            Err(e) => panic!("cannot run hnnc {args:?}: {e}"),
        }
    };
    let spec_s = spec.display().to_string();
    let out = run(&["verify", &spec_s, "--report", &report.display().to_string(), "--quiet"]);
    assert!(
        matches!(out.status.code(), Some(0 | 1 | 3)),
        "{name}: exit {:?}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    let planned = run(&["plan", &spec_s, "-o", &plan.display().to_string()]);
    assert_eq!(planned.status.code(), Some(0), "{name}: hnnc plan");
    let read = |p: &PathBuf| -> Value {
        let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{name}: {}: {e}", p.display()));
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {}: {e}", p.display()))
    };
    let (r, p) = (read(&report), read(&plan));
    (r["results"][0].clone(), p["plans"][0].clone())
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn pair(v: &Value) -> [f64; 2] {
    [num(&v[0]), num(&v[1])]
}

fn verdict(r: &Value) -> &str {
    r["verdict"].as_str().unwrap_or("")
}

/// The proof of an UNSAFE result: its start lies in the initial set (per state: inside
/// the exact range's inner reading, or, for a decimal point, its two doubles), and its
/// state box lies inside the named unsafe set for every admissible coefficient.
fn check_proof(name: &str, r: &Value, plan: &Value) -> Value {
    assert_eq!(verdict(r), "unsafe", "{name}: {}", r["reason"]);
    let c = &r["counterexample"];
    let proof = c["proof"].clone();
    assert!(proof.is_object(), "{name}: UNSAFE without a validated proof: {c}");
    let initial = plan["scenario_plan"]["initial"].as_array().cloned().unwrap_or_default();
    for (i, (s, range)) in proof["start"].as_array().cloned().unwrap_or_default().iter().zip(&initial).enumerate() {
        let [lo, hi] = pair(s);
        let (a, b) = (pair(&range["lo"]), pair(&range["hi"]));
        let inner = a[1] <= b[0];
        let ok = if inner { a[1] <= lo && hi <= b[0] } else { a[0] <= lo && hi <= b[1] };
        assert!(ok, "{name}: start {i} [{lo}, {hi}] is not provably in the initial range {range}");
    }
    let set = plan["scenario_plan"]["unsafe"]
        .as_array()
        .and_then(|v| v.iter().find(|s| s["name"] == proof["set"]))
        .cloned()
        .unwrap_or_else(|| panic!("{name}: no unsafe set {}", proof["set"]));
    let bx: Vec<[f64; 2]> = proof["state"].as_array().cloned().unwrap_or_default().iter().map(pair).collect();
    for c in set["constraints"].as_array().cloned().unwrap_or_default() {
        // sup over the box and the coefficients of sum c_i x_i - b must be <= 0 (< 0 strict).
        let mut sup = -pair(&c["bound"])[0];
        for (k, x) in c["coeffs"].as_array().cloned().unwrap_or_default().iter().zip(&bx) {
            let k = pair(k);
            sup += [k[0] * x[0], k[0] * x[1], k[1] * x[0], k[1] * x[1]].into_iter().fold(f64::MIN, f64::max);
        }
        // The sum above is rounded: demand a margin of 1e-13 of the terms' size.
        let margin =
            1e-13 * (1.0 + pair(&c["bound"])[1].abs() + bx.iter().map(|x| x[1].abs().max(x[0].abs())).sum::<f64>());
        assert!(sup <= -margin, "{name}: the proof's box {bx:?} is not inside {c}");
    }
    proof
}

/// Every flowpipe entry whose time holds `t` (some must) and the union of their boxes
/// holds state `i`'s value `v`.
fn in_flowpipe(name: &str, r: &Value, t: f64, i: usize, v: f64) {
    let entries: Vec<&Value> = r["flowpipe"]
        .as_array()
        .map(|f| f.iter().filter(|e| pair(&e["t"])[0] <= t && t <= pair(&e["t"])[1]).collect())
        .unwrap_or_default();
    assert!(!entries.is_empty(), "{name}: no flowpipe entry at t = {t}");
    let held = entries.iter().any(|e| {
        let b = pair(&e["box"][i]);
        b[0] <= v && v <= b[1]
    });
    assert!(held, "{name}: state {i} = {v} at t = {t} is in no flowpipe box");
}

#[test]
fn min_and_max_read_every_argument() {
    let (r, plan) = verify("minmax_three");
    let proof = check_proof("minmax_three", &r, &plan);
    // From the sliver the input saturates at 100: x reaches 2 within (2 - 0.3212) / 100.
    assert!(pair(&proof["entry"])[1] <= 0.0168 + 1e-6, "{proof}");
    let x0 = pair(&proof["start"][0]);
    assert!((0.3212..=0.3222).contains(&x0[0]), "{proof}");
}

#[test]
fn updates_of_one_step_apply_in_source_order() {
    let (r, plan) = verify("same_step_updates");
    let proof = check_proof("same_step_updates", &r, &plan);
    // x = x0 + 3 (t - 1) after the updates: x = 4 at t = 1 + (4 - x0) / 3.
    let x0 = pair(&proof["start"][0])[0];
    let entry = pair(&proof["entry"]);
    let exact = 1.0 + (4.0 - x0) / 3.0;
    assert!(entry[0] >= exact - 1e-9 && entry[1] <= exact + 0.01, "entry {entry:?}, exact {exact}");
}

#[test]
fn saturation_at_a_decimal_bound_is_not_safe() {
    let (r, _) = verify("decimal_saturation");
    assert_ne!(verdict(&r), "safe", "{}", r["reason"]);
}

#[test]
fn the_network_list_index_rounds_exactly() {
    let (r, _) = verify("index_rounding");
    assert_eq!(verdict(&r), "safe", "{}", r["reason"]);
    // Mode `down`: x(t) = x0 - t.
    for k in 0..=20 {
        let t = k as f64 * 0.1;
        for x0 in [0.0, 0.05, 0.1] {
            in_flowpipe("index_rounding", &r, t, 0, x0 - t);
        }
    }
}

#[test]
fn windows_see_the_state_before_a_step_0_update() {
    let (r, _) = verify("window_before_update");
    assert_eq!(r["windows"], serde_json::json!([]), "{}", r["reason"]);
    // The step-0 box holds the state before the update (y = 2) and after it (y = 0).
    in_flowpipe("window_before_update", &r, 0.0, 1, 2.0);
    in_flowpipe("window_before_update", &r, 0.0, 1, 0.0);
}

#[test]
fn windows_see_states_inside_a_goal() {
    let (r, _) = verify("window_in_goal");
    assert_eq!(r["windows"], serde_json::json!([]), "{}", r["reason"]);
    in_flowpipe("window_in_goal", &r, 0.0, 1, 2.0);
}

#[test]
fn a_counterexample_never_starts_outside_the_decimal_initial_set() {
    let (r, _) = verify("outer_initial_double");
    assert_ne!(verdict(&r), "unsafe", "{}", r["reason"]);
}

#[test]
fn a_rule_decided_in_f64_is_no_counterexample() {
    let (r, _) = verify("rule_in_decimal");
    assert_ne!(verdict(&r), "unsafe", "{}", r["reason"]);
}

#[test]
fn f64_cancellation_in_the_plant_is_no_counterexample() {
    let (r, _) = verify("cancellation");
    assert_ne!(verdict(&r), "unsafe", "{}", r["reason"]);
}

#[test]
fn a_stiff_plant_is_followed_not_blown_up() {
    let (r, _) = verify("stiff");
    assert_eq!(verdict(&r), "safe", "{}", r["reason"]);
    for k in 0..=100 {
        let t = k as f64 * 0.01;
        for x0 in [0.9, 0.95, 1.0] {
            in_flowpipe("stiff", &r, t, 0, x0 * (-1000.0 * t).exp());
        }
    }
}

#[test]
fn an_overflowing_simulation_is_no_counterexample() {
    let (r, _) = verify("overflow");
    assert_ne!(verdict(&r), "unsafe", "{}", r["reason"]);
    if verdict(&r) == "safe" {
        for k in 0..=30 {
            let t = k as f64 * 0.1;
            for x0 in [9.9, 10.0] {
                in_flowpipe("overflow", &r, t, 0, x0 / (1.0 + 2.0 * x0 * x0 * t).sqrt());
            }
        }
    }
    // No candidate or counterexample holds a non-finite number (JSON has none: `null`).
    for key in ["counterexample", "candidate"] {
        let text = r[key].to_string();
        assert!(!text.contains("null") || r[key].is_null(), "{key}: {text}");
    }
}
