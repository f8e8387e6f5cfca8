//! Sharded verification (`docs/distributed.md`): `hnnc verify --shard K/N` on every shard,
//! then `hnnc merge`, must answer as one unsharded run, for N = 1, 2, 3, 7, with a merged
//! flowpipe that holds every sampled trajectory; `hnnc merge` must reject parts that are
//! not one run (exit 2) and name what is missing.

mod common;

use common::hnnc;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn show(o: &Output) -> String {
    format!("stdout:\n{}\nstderr:\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-shard-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    dir
}

fn read(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// Runs every shard of `n`; the part files.
fn parts(spec: &str, only: &[&str], n: usize, dir: &Path) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            let part = dir.join(format!("part-{k}.json"));
            let shard = format!("{k}/{n}");
            let mut args = vec!["verify", spec, "--shard", &shard, "--progress", "none"];
            args.extend_from_slice(only);
            let report = p(&part);
            args.extend(["--report", &report]);
            let out = hnnc(&args);
            assert!(matches!(out.status.code(), Some(0 | 1 | 3)), "shard {shard} of {spec}: {}", show(&out));
            part
        })
        .collect()
}

fn merge(parts: &[PathBuf], extra: &[&str], report: &Path) -> Output {
    let mut args: Vec<String> = vec!["merge".into()];
    args.extend(parts.iter().map(|x| p(x)));
    args.extend(extra.iter().map(|s| s.to_string()));
    args.extend(["--report".into(), p(report)]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    hnnc(&refs)
}

/// Whether `x` at time `t` lies in a flowpipe entry of its time (any branch).
fn in_flowpipe(result: &Value, t: f64, x: &[f64]) -> bool {
    const TOL: f64 = 1e-9;
    result["flowpipe"].as_array().into_iter().flatten().any(|e| {
        let tt = &e["t"];
        let (t0, t1) = (tt[0].as_f64().unwrap_or(f64::NAN), tt[1].as_f64().unwrap_or(f64::NAN));
        t0 - TOL <= t
            && t <= t1 + TOL
            && e["box"].as_array().is_some_and(|b| {
                b.len() == x.len()
                    && b.iter().zip(x).all(|(iv, xi)| {
                        iv[0].as_f64().is_some_and(|lo| lo - TOL <= *xi)
                            && iv[1].as_f64().is_some_and(|hi| *xi <= hi + TOL)
                    })
            })
    })
}

/// Sampled trajectories of `spec` (`hnnc simulate`) lie in the block's merged flowpipe.
fn trajectories_inside(spec: &str, only: &[&str], merged: &Value, dir: &Path) {
    let out_path = dir.join("trajectories.json");
    let mut args = vec!["simulate", spec, "--samples", "300", "--seed", "3"];
    args.extend_from_slice(only);
    let o = p(&out_path);
    args.extend(["--out", &o]);
    let out = hnnc(&args);
    assert!(matches!(out.status.code(), Some(0 | 1)), "simulate {spec}: {}", show(&out));
    let tj = read(&out_path);
    let results = merged["results"].as_array().cloned().unwrap_or_default();
    for (block, result) in tj["blocks"].as_array().into_iter().flatten().zip(&results) {
        if result["verdict"] != "safe" {
            continue;
        }
        let mut checked = 0;
        for tr in block["trajectories"].as_array().into_iter().flatten() {
            let times = tr["times"].as_array().cloned().unwrap_or_default();
            let states = tr["states"].as_array().cloned().unwrap_or_default();
            for (t, x) in times.iter().zip(&states) {
                let t = t.as_f64().unwrap_or(f64::NAN);
                let x: Vec<f64> = x.as_array().into_iter().flatten().filter_map(Value::as_f64).collect();
                assert!(
                    in_flowpipe(result, t, &x),
                    "{spec} `{}`: a sampled state at t = {t}, {x:?}, is in no box of the merged flowpipe",
                    result["name"]
                );
                checked += 1;
            }
        }
        assert!(checked >= 500, "{spec}: only {checked} sampled states checked");
    }
}

/// The unsharded report of `spec`.
fn whole(spec: &str, only: &[&str], dir: &Path) -> Value {
    let path = dir.join("whole.json");
    let mut args = vec!["verify", spec, "--progress", "none"];
    args.extend_from_slice(only);
    let r = p(&path);
    args.extend(["--report", &r]);
    let out = hnnc(&args);
    assert!(matches!(out.status.code(), Some(0 | 1 | 3)), "{spec}: {}", show(&out));
    read(&path)
}

/// For each N: the merged answers equal the unsharded ones, and (SAFE blocks) every
/// sampled trajectory lies in the merged flowpipe.
fn sharding_keeps_answers(spec: &str, only: &[&str], ns: &[usize]) {
    let name = spec.replace(['/', '.'], "_");
    let dir = temp_dir(&name);
    let one = whole(spec, only, &dir);
    for &n in ns {
        let sub = dir.join(format!("n{n}"));
        let _ = std::fs::create_dir_all(&sub);
        let parts = parts(spec, only, n, &sub);
        let merged_path = sub.join("merged.json");
        let out = merge(&parts, &[], &merged_path);
        let merged = read(&merged_path);
        let (a, b) = (one["results"].as_array().cloned().unwrap_or_default(), merged["results"].clone());
        let b = b.as_array().cloned().unwrap_or_default();
        assert_eq!(a.len(), b.len(), "{spec}, {n} shards: blocks");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x["name"], y["name"], "{spec}, {n} shards: block order");
            assert_eq!(
                (&x["verdict"], &x["answer"], &x["met"]),
                (&y["verdict"], &y["answer"], &y["met"]),
                "{spec}, {n} shards, `{}`: merged {} against unsharded {}\nmerged reason: {}",
                x["name"],
                y["verdict"],
                x["verdict"],
                y["reason"]
            );
        }
        // A certified window holds no state where a sampled trajectory meets its avoided
        // set (a union of the cells' windows instead of their intersection would).
        for y in &b {
            let pairs = |v: &Value| -> Vec<(f64, f64)> {
                v.as_array().into_iter().flatten().filter_map(|w| Some((w[0].as_f64()?, w[1].as_f64()?))).collect()
            };
            for (lo, hi) in pairs(&y["windows"]) {
                for (a, z) in pairs(&y["window_sampled"]) {
                    assert!(
                        z < lo || hi < a,
                        "{spec}, {n} shards, `{}`: certified window [{lo}, {hi}] holds sampled hits [{a}, {z}]",
                        y["name"]
                    );
                }
            }
        }
        let code = one["results"].as_array().map(|r| {
            if r.iter().any(|b| b["verdict"] == "unsafe") {
                1
            } else if r.iter().any(|b| b["verdict"] == "unknown") {
                3
            } else {
                0
            }
        });
        assert_eq!(out.status.code(), code, "{spec}, {n} shards: merge's exit code\n{}", show(&out));
        assert!(merged["merged"]["count"] == n, "{spec}: the merged report names its {n} shards");
        trajectories_inside(spec, only, &merged, &sub);
    }
}

#[test]
fn the_example_merges_to_its_unsharded_answer() {
    sharding_keeps_answers("specs/examples/cart.hnn", &[], &[1, 2, 3, 7]);
}

#[test]
fn left_turn_merges_to_its_unsharded_answers() {
    sharding_keeps_answers("specs/left_turn.hnn", &[], &[1, 2, 3, 7]);
}

#[test]
fn highway_merging_windows_merge_to_their_unsharded_answers() {
    sharding_keeps_answers("specs/highway_merging.hnn", &[], &[1, 2, 3, 7]);
}

#[test]
fn arch_comp_benchmarks_merge_to_their_unsharded_answers() {
    sharding_keeps_answers("specs/benchmarks/single_pendulum.hnn", &[], &[1, 2, 3, 7]);
    sharding_keeps_answers("specs/benchmarks/vertical_cas.hnn", &[], &[1, 2, 3, 7]);
}

#[test]
fn parameters_disturbances_and_noise_merge_to_their_unsharded_answers() {
    // A parameter range is cut like a state (the grid is over states, then parameters).
    for spec in ["tests/engine/param_timed.hnn", "tests/engine/disturbance_signal.hnn", "tests/engine/noise_input.hnn"]
    {
        sharding_keeps_answers(spec, &[], &[1, 2, 3, 7]);
    }
}

#[test]
fn merge_rejects_a_cell_in_another_shards_part() {
    let dir = temp_dir("overlap");
    let a = parts("specs/examples/cart.hnn", &[], 3, &dir);
    let mut part: Value = read(&a[0]);
    let theirs: Value = read(&a[1]);
    // Shard 1's cell copied into shard 0's part: two parts claim it.
    let cell = theirs["shard"]["blocks"][0]["cells"][0].clone();
    if let Some(cells) = part["shard"]["blocks"][0]["cells"].as_array_mut() {
        cells.push(cell);
    }
    let crafted = dir.join("crafted.json");
    let _ = std::fs::write(&crafted, serde_json::to_string(&part).unwrap_or_default());
    let out = merge(&[crafted, a[1].clone(), a[2].clone()], &[], &dir.join("m.json"));
    assert_eq!(out.status.code(), Some(2), "{}", show(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cell 1 of block `Feedback on Approach` is not shard 0's cell"), "{err}");
}

#[test]
fn merge_rejects_parts_that_are_not_one_run() {
    let dir = temp_dir("reject");
    let spec = "specs/examples/cart.hnn";
    let a = parts(spec, &[], 3, &dir);
    let expect_2 = |o: &Output, words: &str| {
        assert_eq!(o.status.code(), Some(2), "{}", show(o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(words), "expected `{words}` in:\n{err}");
        assert!(!err.contains("panicked"), "{err}");
    };
    let out_path = dir.join("m.json");
    // A missing part.
    expect_2(&merge(&a[..2], &[], &out_path), "shard(s) 2 of 3 are missing");
    // The same part twice.
    expect_2(&merge(&[a[0].clone(), a[1].clone(), a[1].clone()], &[], &out_path), "are both shard 1");
    // A part of another run: other settings.
    let other = dir.join("other.json");
    let o =
        hnnc(&["verify", spec, "--shard", "2/3", "--time-limit", "100", "--progress", "none", "--report", &p(&other)]);
    assert!(matches!(o.status.code(), Some(0 | 1 | 3)), "{}", show(&o));
    expect_2(&merge(&[a[0].clone(), a[1].clone(), other], &[], &out_path), "parts of different runs");
    // A part that was changed after it was written.
    let text = std::fs::read_to_string(&a[2]).unwrap_or_default();
    let changed = dir.join("changed.json");
    let _ = std::fs::write(&changed, text.replacen("\"horizon_steps\": 50", "\"horizon_steps\": 5", 1));
    expect_2(&merge(&[a[0].clone(), a[1].clone(), changed], &[], &out_path), "digest does not match");
    // A plain report is no part.
    let plain = dir.join("plain.json");
    let o = hnnc(&["verify", spec, "--progress", "none", "--report", &p(&plain)]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    expect_2(&merge(&[plain], &[], &out_path), "not a part of a sharded run");
    // Not JSON at all.
    let junk = dir.join("junk.json");
    let _ = std::fs::write(&junk, "{\"format\": ");
    expect_2(&merge(&[junk], &[], &out_path), "is not an hnnc report");
    // Nothing was written by the failed merges.
    assert!(!out_path.exists(), "a rejected merge wrote a report");
}

#[test]
fn a_partial_merge_names_the_missing_cells() {
    let dir = temp_dir("partial");
    let a = parts("specs/examples/cart.hnn", &[], 3, &dir);
    let path = dir.join("m.json");
    let out = merge(&a[..2], &["--partial"], &path);
    assert_eq!(out.status.code(), Some(3), "{}", show(&out));
    let m = read(&path);
    let b = &m["results"][0];
    assert_eq!(b["verdict"], "unknown");
    let reason = b["reason"].as_str().unwrap_or("");
    assert!(reason.contains("1 of 3 cells were not run: 2 (the part of shard 2 was not given)"), "{reason}");
    assert!(b["unknown"]["cell"].is_array(), "the missing cell's box is named: {b}");
    assert_eq!(m["merged"]["parts"], serde_json::json!([0, 1]));
    let cells = m["merged"]["blocks"][0]["cells"].as_array().cloned().unwrap_or_default();
    assert_eq!(cells.len(), 3);
    assert_eq!(cells[2]["verdict"], "missing");
}

#[test]
fn shard_arguments_are_checked() {
    for bad in ["3/3", "1", "a/2", "0/0", "-1/2", "0/4097", "0/18446744073709551615", "0/99999999999999999999"] {
        let o = hnnc(&["verify", "specs/examples/cart.hnn", "--shard", bad, "--report", "/dev/null"]);
        assert_eq!(o.status.code(), Some(2), "--shard {bad}: {}", show(&o));
    }
    let o = hnnc(&["verify", "specs/examples/cart.hnn", "--shard", "0/2"]);
    assert_eq!(o.status.code(), Some(2), "--shard without --report: {}", show(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard needs --report"));
    let o =
        hnnc(&["verify", "specs/examples/cart.hnn", "--shard", "0/2", "--shard-cells", "0", "--report", "/dev/null"]);
    assert_eq!(o.status.code(), Some(2), "{}", show(&o));
}

#[test]
fn a_part_is_a_report_of_its_cells() {
    let dir = temp_dir("part");
    let a = parts("specs/examples/cart.hnn", &["--shard-cells", "6"], 4, &dir);
    let r = read(&a[1]);
    let s = &r["shard"];
    assert_eq!((s["index"].as_u64(), s["count"].as_u64(), s["cells"].as_u64()), (Some(1), Some(4), Some(6)));
    let cells = s["blocks"][0]["cells"].as_array().cloned().unwrap_or_default();
    let idx: Vec<u64> = cells.iter().filter_map(|c| c["index"].as_u64()).collect();
    // Cells are dealt out in turn: shard 1 of 4 has cells 1 and 5 of 6.
    assert_eq!(idx, vec![1, 5]);
    assert_eq!(s["blocks"][0]["total"], 6);
    assert!(s["digest"].as_str().is_some_and(|d| d.starts_with("sha256:") && d.len() == 7 + 64));
    assert_eq!(r["results"].as_array().map(Vec::len), Some(1));
    // The part reads back as a report.
    let text = std::fs::read_to_string(&a[1]).unwrap_or_default();
    let back: Result<hnnc::report::Report, _> = serde_json::from_str(&text);
    assert!(back.is_ok(), "the part does not read back as a report: {:?}", back.err());
}

#[test]
fn merge_draws_the_figures_verify_draws() {
    let dir = temp_dir("plot");
    let a = parts("specs/examples/cart.hnn", &[], 2, &dir);
    let figures = dir.join("fig");
    let out = merge(&a, &["--plot", &p(&figures)], &dir.join("m.json"));
    assert_eq!(out.status.code(), Some(0), "{}", show(&out));
    let svg = std::fs::read_to_string(figures.join("Feedback_on_Approach.svg")).unwrap_or_default();
    assert!(svg.starts_with("<svg") && svg.contains("rect"), "no figure drawn: {}", &svg[..svg.len().min(200)]);
}

#[test]
fn a_crafted_part_with_a_recomputed_digest_is_an_error_not_a_panic() {
    let dir = temp_dir("crafted");
    let a = parts("specs/examples/cart.hnn", &[], 1, &dir);
    let text = std::fs::read_to_string(&a[0]).unwrap_or_default();
    let mut r: hnnc::report::Report = serde_json::from_str(&text).expect("a part reads back");
    let Some(s) = r.shard.as_mut() else { panic!("no shard field") };
    // One initial range fewer than states, with a digest that matches again.
    s.plans[0].setup.initial.pop();
    s.digest = hnnc::report::shard::digest(s.cells, &s.settings, &s.plans).expect("digest");
    let crafted = dir.join("crafted.json");
    let _ = std::fs::write(&crafted, serde_json::to_string(&r).unwrap_or_default());
    let out = merge(&[crafted], &[], &dir.join("m.json"));
    assert_eq!(out.status.code(), Some(2), "{}", show(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("holds a plan hnnc cannot use") && !err.contains("panicked"), "{err}");
}

#[test]
fn parts_of_several_specs_merge_block_by_block() {
    // Plans are numbered across the specs: the second spec's blocks follow the first's.
    let dir = temp_dir("specs");
    let specs = ["specs/examples/cart.hnn", "specs/benchmarks/single_pendulum.hnn"];
    let parts: Vec<PathBuf> = (0..2)
        .map(|k| {
            let part = dir.join(format!("part-{k}.json"));
            let (shard, report) = (format!("{k}/2"), p(&part));
            let out =
                hnnc(&["verify", specs[0], specs[1], "--shard", &shard, "--progress", "none", "--report", &report]);
            assert!(matches!(out.status.code(), Some(0 | 1 | 3)), "{}", show(&out));
            part
        })
        .collect();
    let path = dir.join("m.json");
    let out = merge(&parts, &[], &path);
    let m = read(&path);
    let whole_path = dir.join("whole.json");
    let w = hnnc(&["verify", specs[0], specs[1], "--progress", "none", "--report", &p(&whole_path)]);
    assert_eq!(out.status.code(), w.status.code(), "{}", show(&out));
    let one = read(&whole_path);
    let names = |r: &Value, key: &str| -> Vec<Value> {
        r["results"].as_array().into_iter().flatten().map(|b| b[key].clone()).collect()
    };
    for key in ["spec", "name", "verdict", "answer"] {
        assert_eq!(names(&m, key), names(&one, key), "merged `{key}` of two specs");
    }
}
