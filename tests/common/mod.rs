//! Shared helpers for the integration tests: in-memory network files of a given shape.
#![allow(dead_code)]

use hnnc::check::{self, Checked, DiskFiles, MemFiles, Options};
use std::path::{Path, PathBuf};

/// The project root (where `Cargo.toml` is).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty folder `hnnc-NAME-PID` under the system's temporary folder.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Runs the built `hnnc` from the project root.
pub fn hnnc(args: &[&str]) -> std::process::Output {
    match std::process::Command::new(env!("CARGO_BIN_EXE_hnnc")).args(args).current_dir(root()).output() {
        Ok(o) => o,
        Err(e) => panic!("cannot run hnnc {args:?}: {e}"),
    }
}

/// Options with the project's own stdlib.
pub fn options() -> Options {
    Options { stdlib: Some(root().join("stdlib")), ..Options::default() }
}

/// A real hnnc JSON network: `inputs -> 4 (relu) -> outputs (tanh)`, small fixed weights.
pub fn json_net(inputs: usize, outputs: usize) -> String {
    let row = |n: usize, k: usize| -> String {
        let w: Vec<String> = (0..n).map(|j| format!("{:.3}", 0.1 * ((j + k) % 5) as f64 - 0.2)).collect();
        format!("[{}]", w.join(", "))
    };
    let hidden: Vec<String> = (0..4).map(|k| row(inputs, k)).collect();
    let out: Vec<String> = (0..outputs).map(|k| row(4, k)).collect();
    format!(
        r#"{{"format": "hnnc-network", "version": 1, "inputs": {inputs},
  "layers": [
    {{"weights": [{}], "bias": [{}], "activation": "relu"}},
    {{"weights": [{}], "bias": [{}], "activation": "tanh"}}
  ]}}"#,
        hidden.join(", "),
        ["0.0"; 4].join(", "),
        out.join(", "),
        vec!["0.0"; outputs].join(", ")
    )
}

/// A POLAR text network `inputs -> 3 (ReLU) -> 1 (tanh)` with offset 0 and scale 1.
pub fn polar_net(inputs: usize) -> String {
    let mut lines = vec![inputs.to_string(), "1".into(), "1".into(), "3".into(), "ReLU".into(), "tanh".into()];
    for k in 0..3 {
        for j in 0..inputs {
            lines.push(format!("{}", 0.1 * (j + k) as f64));
        }
        lines.push("0".into());
    }
    lines.extend(["0.5".to_string(), "-0.5".into(), "0.25".into(), "0".into(), "0".into(), "1".into()]);
    lines.join("\n") + "\n"
}

/// Checks `spec` (relative to the project root) with the given in-memory files beside the
/// disk; paths of `nets` are relative to the spec's folder.
pub fn check_with(spec: &str, nets: &[(&str, String)]) -> Checked {
    let disk = DiskFiles;
    let mut files = MemFiles::over(&disk);
    let spec = root().join(spec);
    let dir = spec.parent().map(Path::to_path_buf).unwrap_or_default();
    for (p, content) in nets {
        files.insert(dir.join(p), content.clone());
    }
    check::check_file(&spec, &files, &options())
}

/// The networks of the language reference's examples, at the arity their calls need.
pub fn reference_nets() -> Vec<(&'static str, String)> {
    vec![
        ("nets/left_turn/single.json", json_net(4, 1)),
        ("nets/left_turn/behavior.json", json_net(4, 1)),
        ("nets/left_turn/stop.json", json_net(4, 1)),
        ("nets/left_turn/yield.json", json_net(4, 1)),
        ("nets/left_turn/proceed.json", json_net(4, 1)),
        ("nets/merge/behavior.json", json_net(3, 1)),
        ("nets/merge/yield.json", json_net(3, 1)),
        ("nets/merge/proceed.json", json_net(3, 1)),
        ("nets/merge/single.json", json_net(3, 1)),
        ("nets/nn_1_relu", polar_net(2)),
        ("nets/swing.json", json_net(2, 1)),
    ]
}

/// Rendered diagnostics without colour, with the project root made relative.
pub fn rendered(c: &Checked) -> String {
    let text = hnnc::diag::render_terminal(&c.sources, &c.diagnostics, false);
    text.replace(&format!("{}/", root().display()), "")
}

/// The boxes of a report block's flowpipe whose time holds `t`.
pub fn boxes_at(block: &serde_json::Value, t: f64) -> Vec<Vec<[f64; 2]>> {
    let entries = block["flowpipe"].as_array().expect("flowpipe");
    entries
        .iter()
        .filter(|e| e["t"][0].as_f64().unwrap_or(f64::NAN) <= t && t <= e["t"][1].as_f64().unwrap_or(f64::NAN))
        .map(|e| {
            e["box"]
                .as_array()
                .expect("box")
                .iter()
                .map(|b| [b[0].as_f64().unwrap_or(f64::NAN), b[1].as_f64().unwrap_or(f64::NAN)])
                .collect()
        })
        .collect()
}

/// Asserts that every state of every trajectory of `hnnc simulate`'s first block (`sim`)
/// lies in a box of the report block's flowpipe whose time holds its time; the number of
/// states checked.
pub fn assert_samples_in_flowpipe(block: &serde_json::Value, sim: &serde_json::Value) -> usize {
    let mut checked = 0;
    for traj in sim["blocks"][0]["trajectories"].as_array().expect("trajectories") {
        let times = traj["times"].as_array().expect("times");
        let states = traj["states"].as_array().expect("states");
        for (t, x) in times.iter().zip(states) {
            let t = t.as_f64().expect("time");
            let x: Vec<f64> = x.as_array().expect("state").iter().map(|v| v.as_f64().expect("value")).collect();
            let held = boxes_at(block, t).iter().any(|b| b.iter().zip(&x).all(|(iv, v)| iv[0] <= *v && *v <= iv[1]));
            assert!(held, "t = {t}: sampled state {x:?} is in no flowpipe box");
            checked += 1;
        }
    }
    checked
}
