//! The engine's divergence test (`docs/engine.md`, section 2): a cell fails where its
//! enclosure is far wider than the sampled trajectories (`sim::step_spread`), so that
//! bisection starts where the cell gave way. The spread itself: every sample inside each
//! step's range, no range from the first step a sample misses, the same with any thread
//! count. The unicycle (its only set a goal box at 10 s) is proved with it (and with
//! symbolic remainders), and its sampled trajectories lie in the reported flowpipe.

mod common;

use common::hnnc;
use hnnc::plan::ReachPlan;
use hnnc::sim::{Loop, load_networks, sample_block, step_spread};
use serde_json::Value;
use std::path::Path;

/// `x` drifts at its own rate `v in [1, 2]`, `x = x0 + v t`; the goal `x >= 2.9` takes the
/// fastest trajectories (x0 = 1, v = 2) at the step of t = 1 s and the slowest (x0 = 0,
/// v = 1) at t = 3 s, after the horizon.
const SPEC: &str = "
system Drift { state x: m; state v: m/s; input u in [-1, 1]; der x = v + 0 * u; der v = 0 }
planner Hold for Drift { every 0.25 s; u = 0 }
scenario Run for Drift { initial { x in [0, 1]; v in [1, 2] } goal far { x >= 2.9 } horizon 2 s }
verify Hold on Run {}
";

fn plan_of(path: &Path) -> ReachPlan {
    let checked = hnnc::check::check_file(path, &hnnc::check::DiskFiles, &common::options());
    assert!(!checked.has_errors(), "{}", common::rendered(&checked));
    hnnc::plan::build(&checked.model, &checked.sources, &path.display().to_string()).plans.remove(0)
}

#[test]
fn the_spread_holds_every_sample_until_one_stops() {
    let dir = common::temp_dir("divergence-spread");
    let path = dir.join("drift.hnn");
    std::fs::write(&path, SPEC).expect("write");
    let plan = plan_of(&path);
    let lp = Loop::new(&plan, &load_networks(&plan).expect("nets")).expect("compiles");
    let spread = step_spread(&lp, 256, 0);
    assert_eq!(spread.len(), 9, "steps 0 to 8 of 0.25 s");
    // x = x0 + v t exactly; the samples hold the corners, so the ranges are the exact ones.
    for (k, row) in spread.iter().enumerate().take(5) {
        let t = 0.25 * k as f64;
        let row = row.as_ref().unwrap_or_else(|| panic!("step {k}: every sample reaches it"));
        assert!((row[0].0 - t).abs() < 1e-9 && (row[0].1 - (1.0 + 2.0 * t)).abs() < 1e-9, "step {k}: {row:?}");
        assert_eq!(row[1], (1.0, 2.0), "step {k}");
    }
    // The fastest samples end in the goal at 1 s (step 4, which holds them): no range after.
    assert!(spread[5..].iter().all(Option::is_none), "{spread:?}");
    // Every kept trajectory's states at the steps with a range lie in it.
    let stats = sample_block(&lp, 256, 0, 256);
    for s in &stats.kept {
        for (t, x) in s.record.times.iter().zip(&s.record.states) {
            let k = (t / 0.25).round() as usize;
            if let Some(Some(row)) = spread.get(k) {
                for (v, (lo, hi)) in x.iter().zip(row) {
                    assert!(lo <= v && v <= hi, "sample {} at t = {t}: {v} outside [{lo}, {hi}]", s.index);
                }
            }
        }
    }
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    assert_eq!(one.install(|| step_spread(&lp, 256, 0)), spread, "the same with one thread");
}

/// Without the test the unicycle ran 2,046 cells in 120 s and stopped at step 36 (a round
/// re-gridded from exploded ends); with it, a few dozen cells prove it.
#[test]
fn the_unicycle_is_proved_with_cells_failing_where_they_diverge() {
    let dir = common::temp_dir("divergence-unicycle");
    let report = dir.join("report.json");
    let out = dir.join("samples.json");
    let (r, o) = (report.display().to_string(), out.display().to_string());
    let spec = "specs/benchmarks/unicycle.hnn";
    let v = hnnc(&["verify", spec, "--quiet", "--time-limit", "300", "--report", &r]);
    let text = std::fs::read_to_string(&report).expect("report");
    let doc: Value = serde_json::from_str(&text).expect("JSON");
    let block = &doc["results"][0];
    assert_eq!(block["verdict"], "safe", "{}\n{}", block["reason"], String::from_utf8_lossy(&v.stderr));
    assert_eq!(v.status.code(), Some(0));
    let cells = block["stats"]["cells"].as_u64().unwrap_or(u64::MAX);
    assert!(cells <= 200, "{cells} cell runs");
    // Its split cells succeed only with symbolic remainders (the partition's last rung),
    // so the samples below check those flowpipes too.
    let rounds = block["tuning"]["rounds"].as_array().expect("rounds");
    let symbolic: u64 = rounds.iter().map(|r| r["symbolic"].as_u64().unwrap_or(0)).sum();
    assert!(symbolic >= 1, "no cell needed symbolic remainders: {rounds:?}");
    let s = hnnc(&["simulate", spec, "--samples", "400", "--out", &o]);
    assert_eq!(s.status.code(), Some(0), "{}", String::from_utf8_lossy(&s.stderr));
    let sim: Value = serde_json::from_str(&std::fs::read_to_string(&out).expect("samples")).expect("JSON");
    let checked = common::assert_samples_in_flowpipe(block, &sim);
    assert!(checked >= 100 * 50, "{checked} sampled states checked");
}
