//! Disturbances and sensor noise (issue 16): specs with exactly known answers
//! (`tests/engine/disturbance_signal.hnn`, `tests/engine/noise_input.hnn`) get them, an
//! UNSAFE answer carries the signals its validated replay used, and sampled trajectories
//! (with random signals) lie inside the flowpipe of a SAFE answer.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn hnnc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hnnc"))
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")))
        .output()
        .expect("hnnc runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hnnc-uncertainty-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("file written")).expect("JSON")
}

/// The result of one block, and hnnc's sampled trajectories of it.
fn run(spec: &str, block: &str) -> (Value, Value) {
    let dir = scratch(&block.replace(' ', "_"));
    let (report, traj) = (dir.join("r.json"), dir.join("t.json"));
    hnnc(&["verify", spec, "--quiet", "--only", block, "--report", &report.display().to_string()]);
    let sim = ["simulate", spec, "--only", block, "--samples", "3000", "--out", &traj.display().to_string()];
    hnnc(&sim);
    let r = json(&report)["results"][0].clone();
    let t = json(&traj)["blocks"][0].clone();
    let _ = std::fs::remove_dir_all(&dir);
    (r, t)
}

/// Every recorded state of every trajectory lies in a flowpipe box of its time.
fn contained(r: &Value, t: &Value) -> usize {
    let boxes = r["flowpipe"].as_array().expect("a flowpipe");
    let mut checked = 0;
    for tr in t["trajectories"].as_array().expect("trajectories") {
        let times = tr["times"].as_array().expect("times");
        for (time, x) in times.iter().zip(tr["states"].as_array().expect("states")) {
            let (time, x) = (time.as_f64().unwrap(), x.as_array().unwrap());
            let inside = boxes.iter().any(|b| {
                let span = b["t"].as_array().unwrap();
                span[0].as_f64().unwrap() <= time + 1e-9
                    && time <= span[1].as_f64().unwrap() + 1e-9
                    && b["box"].as_array().unwrap().iter().zip(x).all(|(iv, v)| {
                        let v = v.as_f64().unwrap();
                        iv[0].as_f64().unwrap() - 1e-9 <= v && v <= iv[1].as_f64().unwrap() + 1e-9
                    })
            });
            assert!(inside, "sample {} at t = {time}, state {x:?}, is in no flowpipe box", tr["sample"]);
            checked += 1;
        }
    }
    checked
}

#[test]
fn a_disturbance_is_a_signal_not_a_constant() {
    let spec = "tests/engine/disturbance_signal.hnn";
    // The signal w = sign(cos s) reaches x = 1.5: UNSAFE, with the signal recorded.
    let (r, _) = run(spec, "Idle on Turn");
    assert_eq!(r["verdict"], "unsafe", "{}", r["reason"]);
    let c = &r["counterexample"];
    assert!(c["proof"].is_object(), "validated: {c}");
    let w = c["signals"]["disturbance"]["w"].as_array().expect("the signal w");
    assert_eq!(c["signals"]["pieces"], 4);
    assert_eq!(w.len(), 8 * 4, "one value per piece of every period");
    assert!(w.iter().all(|v| v.as_f64().is_some_and(|v| (-1.0..=1.0).contains(&v))));
    // Every constant w is safe there.
    let (r, _) = run(spec, "IdleConstant on TurnConstant");
    assert_eq!(r["verdict"], "safe", "{}", r["reason"]);
    // Over 3 s the signal's best is 1.859: SAFE, and random signals stay in the flowpipe.
    let (r, t) = run(spec, "Idle on Calm");
    assert_eq!(r["verdict"], "safe", "{}", r["reason"]);
    assert_eq!(t["violations"], 0);
    assert!(contained(&r, &t) >= 600, "the first 100 trajectories, every control step");
}

#[test]
fn noise_is_fresh_at_every_step_and_recorded() {
    let spec = "tests/engine/noise_input.hnn";
    let (r, t) = run(spec, "Measured on Low");
    assert_eq!(r["verdict"], "safe", "{}", r["reason"]);
    assert!(contained(&r, &t) >= 600, "the first 100 trajectories, every control step");
    let (r, _) = run(spec, "Measured on Lower");
    assert_eq!(r["verdict"], "unsafe", "{}", r["reason"]);
    let e = r["counterexample"]["signals"]["noise"]["e"].as_array().expect("the noise e");
    assert_eq!(e.len(), 20, "one value per control step");
    assert!(e.iter().all(|v| v.as_f64().is_some_and(|v| (-0.05..=0.05).contains(&v))));
}

#[test]
fn a_parameter_is_drawn_on_request() {
    let dir = scratch("param-plot");
    let spec = "tests/engine/param_timed.hnn";
    let (report, figs) = (dir.join("r.json"), dir.join("figs"));
    let out = hnnc(&[
        "verify",
        spec,
        "--quiet",
        "--report",
        &report.display().to_string(),
        "--plot",
        &figs.display().to_string(),
        "--axes",
        "k,x",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let r = json(&report)["results"][0].clone();
    assert_eq!(r["verdict"], "safe");
    // Every flowpipe box carries the parameter's range over its cells.
    for e in r["flowpipe"].as_array().unwrap() {
        let k = e["params"][0].as_array().expect("the box's k range");
        assert!(k[0].as_f64().unwrap() >= 0.9 - 1e-12 && k[1].as_f64().unwrap() <= 1.1 + 1e-12, "{e}");
    }
    let svg = std::fs::read_to_string(figs.join("Idle_on_Reverse.svg")).expect("the figure");
    assert!(svg.contains("\nk\n") && svg.contains("\nx (m)\n"), "axis titles");
    // Density figures are over states: a parameter axis is refused there, with exit 2.
    let out = hnnc(&["simulate", spec, "--samples", "10", "--plot", &figs.display().to_string(), "--axes", "k,x"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("a parameter is drawn by `hnnc verify --plot`"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_names_the_parameter_refinement_split() {
    // x' = k from x = 0, k in [0.9, 1.1]: x(1) = 1.1 only for k = 1.1, on the closed set's
    // boundary, where no enclosure can decide and no counterexample enters by a margin.
    let dir = scratch("param-unknown");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/engine/param_timed.hnn"))
        .unwrap()
        .replace("initial { x in [0, 0.1]; g = 1; t = 0 }", "initial { x = 0; g = 1; t = 0 }")
        .replace("    at t = 1 { g = -1 }\n", "")
        .replace("unsafe high { x >= 1.23 }", "unsafe high { x >= 1.1 }")
        .replace("horizon 3 s", "horizon 1 s")
        .replace("expect safe", "expect unknown");
    let spec = dir.join("touch.hnn");
    std::fs::write(&spec, text).unwrap();
    std::fs::create_dir_all(dir.join("nets")).unwrap();
    let nets = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/engine/nets/const_zero.json");
    std::fs::copy(nets, dir.join("nets/const_zero.json")).unwrap();
    let report = dir.join("r.json");
    hnnc(&["verify", &spec.display().to_string(), "--quiet", "--report", &report.display().to_string()]);
    let r = json(&report)["results"][0].clone();
    assert_eq!(r["verdict"], "unknown", "{}", r["reason"]);
    let reason = r["reason"].as_str().unwrap();
    assert!(reason.contains("refinement split parameter `k` down to"), "{reason}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_replays_a_reported_counterexample_with_its_signals() {
    let dir = scratch("replay");
    let spec = "tests/engine/disturbance_signal.hnn";
    let report = dir.join("r.json");
    hnnc(&["verify", spec, "--quiet", "--only", "Idle on Turn", "--report", &report.display().to_string()]);
    let at = json(&report)["results"][0]["counterexample"]["at"].as_f64().expect("a counterexample");
    let out = hnnc(&["simulate", spec, "--only", "Idle on Turn", "--replay", &report.display().to_string()]);
    assert_eq!(out.status.code(), Some(1), "the replay violates again");
    let text = String::from_utf8_lossy(&out.stdout);
    // Human text rounds its numbers (docs/report.md, "Numbers in human text").
    let shown: f64 = text
        .split("replayed: unsafe `far` at t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    assert!((shown - at).abs() <= 1e-3 * at.abs().max(1.0), "{text} (report: {at})");
    // Without the signal (a constant w = 0) the same start is safe: the signal is replayed.
    let mut doc = json(&report);
    doc["results"][0]["counterexample"]["signals"]["disturbance"]["w"] = serde_json::json!(vec![0.0; 32]);
    std::fs::write(&report, doc.to_string()).unwrap();
    let out = hnnc(&["simulate", spec, "--only", "Idle on Turn", "--replay", &report.display().to_string()]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}
