//! The command line as users and tools see it: exit codes, JSON diagnostics, plans, the
//! standard library and its override.

mod common;

use std::process::{Command, Output};

fn hnnc(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hnnc"));
    cmd.args(args).current_dir(common::root());
    for (k, v) in env {
        cmd.env(k, v);
    }
    match cmd.output() {
        Ok(o) => o,
        Err(e) => panic!("cannot run hnnc: {e}"),
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    dir
}

#[test]
fn the_shipped_example_checks_and_plans() {
    let out = hnnc(&["check", "specs/examples/cart.hnn"], &[]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let dir = temp_dir("plan");
    let plan_path = dir.join("plan.json");
    let out = hnnc(&["plan", "specs/examples/cart.hnn", "-o", &plan_path.display().to_string()], &[]);
    assert_eq!(out.status.code(), Some(0));
    let text = std::fs::read_to_string(&plan_path).unwrap_or_default();
    let plan: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    assert_eq!(plan["format"], "hnnc-plan");
    assert_eq!(plan["plans"][0]["scenario_plan"]["horizon_steps"], 50);
    assert_eq!(plan["plans"][0]["scenario_plan"]["reach"][0]["step"], 50);
    assert_eq!(plan["plans"][0]["networks"][0]["inputs"], 2);
    let sha = plan["plans"][0]["networks"][0]["sha256"].as_str().unwrap_or_default();
    assert_eq!(sha.len(), 64);
    // The plan reads back into the typed schema.
    let typed: Result<hnnc::plan::PlanFile, _> = serde_json::from_str(&text);
    assert!(typed.is_ok(), "{typed:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn errors_exit_2_and_json_lists_them() {
    let dir = temp_dir("json");
    let spec = dir.join("bad.hnn");
    std::fs::write(&spec, "system S {\n    state x: m\n    der x = y\n}\n").unwrap_or_default();
    let out = hnnc(&["check", &spec.display().to_string(), "--format", "json"], &[]);
    assert_eq!(out.status.code(), Some(2));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    assert_eq!(doc["format"], "hnnc-diagnostics");
    assert_eq!(doc["errors"], 1);
    let d = &doc["diagnostics"][0];
    assert_eq!(d["code"], "E0101");
    assert_eq!(d["primary"]["start_pos"]["line"], 3);
    assert_eq!(d["primary"]["start_pos"]["column"], 13);
    let human = hnnc(&["check", &spec.display().to_string()], &[]);
    let stderr = String::from_utf8_lossy(&human.stderr);
    assert!(stderr.contains("error[E0101]: unknown name `y`"), "{stderr}");
    let plan = hnnc(&["plan", &spec.display().to_string()], &[]);
    assert_eq!(plan.status.code(), Some(2));
    assert!(plan.stdout.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hnn_stdlib_overrides_the_standard_library() {
    let dir = temp_dir("stdlib");
    std::fs::write(dir.join("plants.hnn"), "system Point { state x; input u in [-1, 1]; der x = u }\n")
        .unwrap_or_default();
    let spec = dir.join("uses.hnn");
    std::fs::write(&spec, "import std.plants\nscenario S for Point { initial { x = 0 }; horizon 1 s }\n")
        .unwrap_or_default();
    let spec_s = spec.display().to_string();
    let dir_s = dir.display().to_string();
    assert_eq!(hnnc(&["check", &spec_s], &[("HNN_STDLIB", &dir_s)]).status.code(), Some(0));
    let without = hnnc(&["check", &spec_s], &[]);
    assert_eq!(without.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&without.stderr).contains("E0104"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_standard_vehicles_check() {
    let dir = temp_dir("vehicles");
    let spec = dir.join("unicycle.hnn");
    std::fs::write(
        &spec,
        "import std.vehicles\n\
         planner Circle for Unicycle { every 0.1 s; speed = 2; omega = 0.5 }\n\
         scenario Start for Unicycle {\n  initial { px = 0; py = 0; theta in [-0.1, 0.1] }\n  unsafe wall { py >= 5 }\n  horizon 2 s\n}\n\
         verify Circle on Start { expect safe }\n",
    )
    .unwrap_or_default();
    let out = hnnc(&["check", &spec.display().to_string()], &[]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(hnnc(&["check"], &[]).status.code(), Some(2));
    assert_eq!(hnnc(&["frobnicate"], &[]).status.code(), Some(2));
}

#[test]
fn net_shows_and_evaluates_a_network() {
    let out = hnnc(&["net", "specs/examples/nets/saturated_feedback.json"], &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0));
    assert!(text.contains("layer 1: 2 -> 2, relu") && text.contains("layer 2: 2 -> 1, linear"), "{text}");
    // sat(-x - 1.5 v) at x = -0.2, v = 0.1 is 0.05; at x = 3 it saturates to -1.
    let eval = |p: &str| -> f64 {
        let o = hnnc(&["net", "specs/examples/nets/saturated_feedback.json", "--eval", p], &[]);
        String::from_utf8_lossy(&o.stdout).trim().parse().unwrap_or(f64::NAN)
    };
    assert!((eval("-0.2,0.1") - 0.05).abs() < 1e-12);
    assert_eq!(eval("3,0"), -1.0);
    assert_eq!(
        hnnc(&["net", "specs/examples/nets/saturated_feedback.json", "--eval", "1"], &[]).status.code(),
        Some(2)
    );
    assert_eq!(hnnc(&["net", "no/such.json"], &[]).status.code(), Some(2));
}

#[test]
fn net_evaluates_a_peer_polar_network_like_an_independent_reading() {
    let path = common::root().join("../shared/peers/reachnn_benchmarks/nn_1_relu");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("skipped: {} is absent", path.display());
        return;
    };
    // Independent reading of the POLAR layout: 2 inputs, 1 output, hidden 20, 20, all ReLU,
    // weights interleaved with biases per neuron, then offset and scale.
    let nums: Vec<&str> = text.split_whitespace().collect();
    let mut k = 3 + 2 + 3;
    let mut x = vec![0.85, 0.55];
    for (rows, relu) in [(20, true), (20, true), (1, true)] {
        let mut next = Vec::new();
        for _ in 0..rows {
            let mut z = 0.0;
            for xi in &x {
                z += nums[k].parse::<f64>().unwrap_or(f64::NAN) * xi;
                k += 1;
            }
            z += nums[k].parse::<f64>().unwrap_or(f64::NAN);
            k += 1;
            next.push(if relu { z.max(0.0) } else { z });
        }
        x = next;
    }
    let (offset, scale): (f64, f64) = (nums[k].parse().unwrap_or(f64::NAN), nums[k + 1].parse().unwrap_or(f64::NAN));
    let want = scale * (x[0] - offset);
    let o = hnnc(&["net", &path.display().to_string(), "--eval", "0.85,0.55"], &[]);
    let got: f64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap_or(f64::NAN);
    assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "{got} vs {want}");
}

#[test]
fn simulate_the_shipped_example() {
    let out = hnnc(&["simulate", "specs/examples/cart.hnn", "--samples", "2000", "--seed", "7"], &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("samples: 2000") && text.contains("violations: 0"), "{text}");
    assert_eq!(hnnc(&["simulate", "specs/examples/cart.hnn", "--only", "Nothing"], &[]).status.code(), Some(2));
}

#[test]
fn verify_a_spec_with_errors_exits_2_without_a_report() {
    let dir = temp_dir("verify-errors");
    let spec = dir.join("bad.hnn");
    std::fs::write(&spec, "system S {\n    state x: m\n    der x = y\n}\n").unwrap_or_default();
    let report = dir.join("r.json");
    let out = hnnc(&["verify", &spec.display().to_string(), "--report", &report.display().to_string()], &[]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("error[E0101]"), "{stderr}");
    assert!(!report.exists(), "a report was written for a spec with errors");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn verify_rejects_bad_arguments() {
    let cart = "specs/examples/cart.hnn";
    let out = hnnc(&["verify", cart, "--only", "nosuchblock"], &[]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("nosuchblock") && stderr.contains("`Feedback on Approach`"), "{stderr}");
    let out = hnnc(&["verify", cart, "--jobs", "0"], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--jobs"), "{stderr}");
    // `--time-limit -1` is refused by the argument parser (`-1` reads as a flag); the
    // others reach the value check.
    for (limit, checked) in [
        (&["--time-limit", "0"][..], true),
        (&["--time-limit", "-1"], false),
        (&["--time-limit=-1"], true),
        (&["--time-limit", "nan"], true),
    ] {
        let mut args = vec!["verify", cart];
        args.extend_from_slice(limit);
        let out = hnnc(&args, &[]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{limit:?}: {stderr}");
        assert!(!checked || stderr.contains("--time-limit takes a positive number"), "{limit:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{limit:?}: {}", String::from_utf8_lossy(&out.stdout));
    }
}

#[test]
fn verify_the_shipped_example_writes_a_report() {
    let dir = temp_dir("verify-report");
    let report = dir.join("r.json");
    let out = hnnc(&["verify", "specs/examples/cart.hnn", "--report", &report.display().to_string()], &[]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        stdout.lines().any(|l| l.starts_with("Feedback on Approach") && l.split_whitespace().any(|w| w == "SAFE")),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&report).unwrap_or_default();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    assert_eq!(doc["format"], "hnnc-report", "{text}");
    assert_eq!(doc["version"], 1);
    let results = doc["results"].as_array().cloned().unwrap_or_default();
    assert_eq!(results.len(), 1, "{text}");
    let r = &results[0];
    assert_eq!(r["verdict"], "safe");
    assert_eq!(r["met"], true);
    let states = r["states"].as_array().map(Vec::len).unwrap_or(0);
    assert_eq!(states, 2, "cart has states x and v");
    let pair = |v: &serde_json::Value| -> Option<(f64, f64)> {
        let a = v.as_array()?;
        if a.len() != 2 {
            return None;
        }
        Some((a[0].as_f64()?, a[1].as_f64()?))
    };
    let flowpipe = r["flowpipe"].as_array().cloned().unwrap_or_default();
    assert!(!flowpipe.is_empty(), "empty flowpipe");
    for e in &flowpipe {
        assert!(e["branch"].is_array(), "{e}");
        assert!(e["step"].is_u64(), "{e}");
        let t = pair(&e["t"]);
        assert!(t.is_some_and(|(lo, hi)| lo <= hi), "{e}");
        let b = e["box"].as_array().cloned().unwrap_or_default();
        assert_eq!(b.len(), states, "{e}");
        for iv in &b {
            assert!(pair(iv).is_some_and(|(lo, hi)| lo <= hi), "{e}");
        }
    }
    // The whole horizon (5 s) is covered.
    let last_t = flowpipe.iter().filter_map(|e| pair(&e["t"])).map(|(_, hi)| hi).fold(f64::NEG_INFINITY, f64::max);
    assert!(last_t >= 5.0 - 1e-9, "flowpipe ends at {last_t}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn verify_with_a_missing_network_file_exits_2() {
    let dir = temp_dir("verify-missing-net");
    let spec = dir.join("missing.hnn");
    std::fs::write(
        &spec,
        "system Mover {\n    state x: m\n    input u: m/s in [-2, 2]\n    der x = u\n}\n\
         network one = \"nets/no_such_network.json\"\n\
         planner Slow for Mover {\n    every 1 s\n    u = one(x)\n}\n\
         scenario Band for Mover {\n    initial { x in [0, 0.01] }\n    unsafe band { 3.1 <= x <= 3.2 }\n    horizon 3 s\n}\n\
         verify Slow on Band { expect safe }\n",
    )
    .unwrap_or_default();
    let report = dir.join("r.json");
    let out = hnnc(&["verify", &spec.display().to_string(), "--report", &report.display().to_string()], &[]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("error[E0401]") && stderr.contains("no_such_network.json"), "{stderr}");
    assert!(!report.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_closed_standard_output_ends_quietly() {
    // The reader goes away before hnnc prints its table: no panic message, exit 141 (or 0
    // if everything fit into the pipe before it closed).
    for _ in 0..3 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hnnc"))
            .args(["verify", "specs/examples/cart.hnn", "--quiet"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn hnnc");
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked") && !err.contains("backtrace"), "{err}");
        assert!(matches!(out.status.code(), Some(141) | Some(0)), "{:?} {err}", out.status);
    }
}

/// Runs hnnc in `dir` with `stdin` as its standard input.
fn hnnc_stdin(args: &[&str], dir: &std::path::Path, stdin: &str) -> Output {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_hnnc"))
        .args(args)
        .current_dir(dir)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run hnnc");
    child.stdin.take().expect("stdin").write_all(stdin.as_bytes()).expect("write stdin");
    child.wait_with_output().expect("wait")
}

#[test]
fn report_dash_is_json_on_standard_output() {
    let out = hnnc(&["verify", "specs/examples/cart.hnn", "--report", "-", "-q"], &[]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is one JSON document");
    assert_eq!(doc["format"], "hnnc-report");
    assert_eq!(doc["results"][0]["name"], "Feedback on Approach");
    assert_eq!(doc["specs"][0], "specs/examples/cart.hnn");
    // The human table moved to standard error.
    assert!(String::from_utf8_lossy(&out.stderr).contains("SAFE"));
}

#[test]
fn dash_reads_the_spec_from_standard_input() {
    let dir = common::root().join("specs/examples");
    let cart = std::fs::read_to_string(dir.join("cart.hnn")).expect("cart");
    // Imports and network files resolve from the working directory.
    let out = hnnc_stdin(&["check", "-"], &dir, &cart);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("<stdin>: ok"));
    let out = hnnc_stdin(&["plan", "-", "-o", "-"], &dir, &cart);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let plan: serde_json::Value = serde_json::from_slice(&out.stdout).expect("plan JSON");
    assert_eq!(plan["spec"], "<stdin>");
    let out = hnnc_stdin(&["check", "-"], &dir, "system S { state x; der x = y }\n");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("<stdin>:1:"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// A block that runs for minutes: fine fixed partition, interval arithmetic, long horizon.
const LONG_BLOCK: &str = "import std.vehicles
network feedback = \"nets/saturated_feedback.json\"
planner Feedback for DoubleIntegrator {
    every 0.1 s
    a = feedback(x, v)
}
scenario Long for DoubleIntegrator {
    initial { x in [0.9, 1.1]; v in [-0.1, 0.1] }
    unsafe overshoot { x <= -0.5 }
    horizon 1000 s
}
verify long: Feedback on Long { expect safe; method interval; partition 0.01 }
";

#[test]
fn ctrl_c_writes_the_report_with_the_block_interrupted() {
    use std::io::{BufRead, Write};
    let dir = temp_dir("interrupt");
    let report = dir.join("r.json");
    let spec = LONG_BLOCK;
    let mut command = Command::new(env!("CARGO_BIN_EXE_hnnc"));
    command
        .args(["verify", "-", "--progress", "plain", "--report"])
        .arg(&report)
        .current_dir(common::root().join("specs/examples"))
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    // A test run started in the background of a script inherits SIGINT ignored, which hnnc
    // (as every program) keeps: the child starts with the default disposition, as from a
    // terminal.
    // SAFETY: `signal` is async-signal-safe, and nothing else runs between fork and exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        command.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    let mut child = command.spawn().expect("run hnnc");
    child.stdin.take().expect("stdin").write_all(spec.as_bytes()).expect("write stdin");
    // The first progress line means the block is running (and the handler installed).
    let mut err = std::io::BufReader::new(child.stderr.take().expect("stderr"));
    let mut line = String::new();
    while err.read_line(&mut line).expect("read stderr") > 0 && !line.contains("progress: long") {
        line.clear();
    }
    assert!(line.contains("progress: long"), "no progress line: {line}");
    let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill");
    assert!(killed.success());
    let out = child.wait_with_output().expect("wait");
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stdout));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report written")).expect("valid JSON");
    let block = &doc["results"][0];
    assert_eq!(block["name"], "long");
    assert_eq!(block["verdict"], "unknown");
    assert!(block["reason"].as_str().is_some_and(|r| r.starts_with("interrupted")), "{block}");
    assert_eq!(block["unknown"]["why"], "interrupted");
    assert_eq!(block["unknown"]["stopped"], "interrupted");
}

#[test]
fn jobs_do_not_change_the_answers_of_several_specs() {
    let specs = ["tests/engine/nonlinear.hnn", "tests/engine/hier_gap.hnn", "tests/engine/refined_unsafe.hnn"];
    let run = |jobs: &str| {
        let mut args = vec!["verify"];
        args.extend(specs);
        args.extend(["--jobs", jobs, "--report", "-", "-q"]);
        let out = hnnc(&args, &[]);
        assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
        let mut doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("report");
        for r in doc["results"].as_array_mut().expect("results") {
            r["wall_s"] = serde_json::Value::Null;
        }
        doc
    };
    let (one, two) = (run("1"), run("2"));
    assert_eq!(one["specs"].as_array().map(Vec::len), Some(3));
    let names: Vec<&str> =
        one["results"].as_array().expect("results").iter().filter_map(|r| r["spec"].as_str()).collect();
    assert_eq!(names.first(), Some(&specs[0]), "in argument order: {names:?}");
    assert_eq!(one, two);
}

#[test]
fn named_blocks_select_and_name_figures() {
    let dir = temp_dir("named");
    let cart = std::fs::read_to_string(common::root().join("specs/examples/cart.hnn")).expect("cart");
    let spec = cart.replace(
        "verify Feedback on Approach { expect safe }",
        "verify fine: Feedback on Approach { expect safe }\n\
         verify Feedback on Approach { expect safe }\n\
         verify Feedback on Approach { samples 500 }",
    );
    let plots = dir.join("plots");
    let report = dir.join("r.json");
    let run = |only: &str| {
        let args = ["verify", "-", "--only", only, "-q", "--plot", plots.to_str().expect("path"), "--report"];
        let mut args: Vec<&str> = args.to_vec();
        args.push(report.to_str().expect("path"));
        hnnc_stdin(&args, &common::root().join("specs/examples"), &spec)
    };
    let out = run("Feedback on Approach #2");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("W0004"));
    assert!(plots.join("Feedback_on_Approach_2.svg").exists());
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    assert_eq!(doc["results"].as_array().map(Vec::len), Some(1));
    assert_eq!(doc["results"][0]["name"], "Feedback on Approach #2");
    let out = run("fine");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(plots.join("fine.svg").exists());
    assert!(String::from_utf8_lossy(&out.stdout).contains("fine (Feedback on Approach)"));
    // `P on S` still selects every block of the pair.
    let out = run("Feedback on Approach");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    assert_eq!(doc["results"].as_array().map(Vec::len), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn time_limit_none_is_accepted() {
    let out = hnnc(&["verify", "specs/examples/cart.hnn", "--time-limit", "none", "-q"], &[]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let out = hnnc(&["verify", "specs/examples/cart.hnn", "--time-limit", "never"], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`none`"));
}

#[test]
fn completions_for_every_shell_and_a_man_page() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let out = hnnc(&["completions", shell], &[]);
        assert_eq!(out.status.code(), Some(0), "{shell}");
        let script = String::from_utf8_lossy(&out.stdout);
        assert!(script.contains("hnnc") && script.contains("verify") && script.contains("lib-path"), "{shell}");
    }
    assert_eq!(hnnc(&["completions", "tcsh"], &[]).status.code(), Some(2));
    let man = hnnc(&["man"], &[]);
    assert_eq!(man.status.code(), Some(0));
    let page = String::from_utf8_lossy(&man.stdout);
    assert!(page.starts_with(".ie") || page.contains(".TH hnnc"), "{page}");
    assert!(page.contains("verify") && page.contains("\\-\\-color"), "{page}");
}

#[test]
fn explain_prints_the_documented_section_of_a_code() {
    let out = hnnc(&["explain", "E0101"], &[]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("### E0101") && text.contains("Unknown name"), "{text}");
    assert!(!text.contains("### E0102"), "{text}");
    assert_eq!(hnnc(&["explain", "w0002"], &[]).status.code(), Some(0));
    let out = hnnc(&["explain", "E9999"], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`E9999` is not a diagnostic code"));
    assert!(out.stdout.is_empty());
}

#[test]
fn color_flag_decides_terminal_colours_of_diagnostics() {
    let dir = temp_dir("color");
    let spec = dir.join("bad.hnn");
    std::fs::write(&spec, "system S {\n    state x: m\n    der x = y\n}\n").unwrap_or_default();
    let spec = spec.display().to_string();
    let escapes = |args: &[&str], env: &[(&str, &str)]| {
        let out = hnnc(args, env);
        assert_eq!(out.status.code(), Some(2));
        String::from_utf8_lossy(&out.stderr).contains('\u{1b}')
    };
    // Standard error is a pipe here: `auto` means no colours.
    assert!(!escapes(&["check", &spec], &[]));
    assert!(escapes(&["check", &spec, "--color", "always"], &[]));
    assert!(escapes(&["--color", "always", "check", &spec], &[("NO_COLOR", "1")]));
    assert!(!escapes(&["check", &spec, "--color", "never"], &[]));
    assert_eq!(hnnc(&["check", &spec, "--color", "sometimes"], &[]).status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The longest run of significant digits of a number in `line`.
fn most_digits(line: &str) -> usize {
    line.split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .map(|n| n.trim_start_matches(['0', '.']).chars().filter(char::is_ascii_digit).count())
        .max()
        .unwrap_or(0)
}

#[test]
fn human_output_prints_short_numbers() {
    let dir = temp_dir("numbers");
    let spec = dir.join("slide.hnn");
    // Unsafe: from x = 0 with v near 1/3 the point passes 0.2 (a 1/3 prints 17 digits raw).
    std::fs::write(
        &spec,
        "import std.vehicles\n\
         planner Coast for DoubleIntegrator { every 0.1 s; a = 0 }\n\
         scenario Slide for DoubleIntegrator {\n  initial { x = 0; v in [0.3333333333333333, 0.34] }\n  unsafe far { x >= 0.2 }\n  horizon 1 s\n}\n\
         verify Coast on Slide { expect unsafe }\n",
    )
    .unwrap_or_default();
    let spec = spec.display().to_string();
    for args in [vec!["simulate", &spec, "--samples", "50"], vec!["verify", &spec, "--quiet"]] {
        let out = hnnc(&args, &[]);
        assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text.lines().find(|l| l.contains("counterexample")).unwrap_or_else(|| panic!("{text}"));
        assert!(most_digits(line) <= 6, "{line}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
