//! `hnnc test`: the shipped specs and the exact-answer specs meet their expectations, and
//! a mismatch or a broken file fails the run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn hnnc_test(paths: &[&Path]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hnnc")).arg("test").args(paths).current_dir(root()).output().expect("run hnnc")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hnnc-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn every_shipped_spec_meets_its_expectation() {
    // The case studies and examples (the peer benchmarks under specs/benchmarks have their
    // own runner, `cargo bench --bench peers`, with minute-long time limits).
    let paths = [
        "specs/examples",
        "specs/left_turn.hnn",
        "specs/highway_merging.hnn",
        "specs/benchmarks/vertical_cas.hnn",
        "tests/engine",
    ];
    let paths: Vec<&Path> = paths.iter().map(Path::new).collect();
    let o = hnnc_test(&paths);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{}", String::from_utf8_lossy(&o.stderr));
    let last = out.lines().last().unwrap_or("");
    assert!(last.ends_with("passed, 0 failed"), "{out}");
    let passed: usize = last.split(' ').next().and_then(|n| n.parse().ok()).unwrap_or(0);
    assert!(passed >= 13, "{out}");
    assert_eq!(out.lines().filter(|l| l.starts_with("ok ")).count(), passed, "{out}");
}

#[test]
fn a_mismatch_or_a_broken_file_fails() {
    let dir = temp_dir("mismatch");
    let cart = std::fs::read_to_string(root().join("specs/examples/cart.hnn")).expect("cart");
    let nets = root().join("specs/examples/nets/saturated_feedback.json");
    let cart = cart.replace("\"nets/saturated_feedback.json\"", &format!("{:?}", nets.display().to_string()));
    std::fs::write(dir.join("a_wrong.hnn"), cart.replace("expect safe", "expect unsafe")).expect("write");
    std::fs::write(dir.join("b_broken.hnn"), "system S { state x; der x = y }\n").expect("write");
    std::fs::write(dir.join("c_module.hnn"), "system M { state x; der x = 0 }\n").expect("write");
    std::fs::write(dir.join("d_right.hnn"), &cart).expect("write");
    // Network files in a folder that does not exist (peer data not installed): skipped.
    let elsewhere = cart.replace(&format!("{:?}", nets.display().to_string()), "\"../no-such-peers/net.json\"");
    std::fs::write(dir.join("e_no_data.hnn"), elsewhere).expect("write");
    let o = hnnc_test(&[&dir]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(out.contains("FAIL") && out.contains("a_wrong.hnn") && out.contains("expected unsafe"), "{out}");
    assert!(out.lines().any(|l| l.starts_with("FAIL") && l.contains("b_broken.hnn")), "{out}");
    assert!(!out.contains("c_module.hnn"), "a module without verify blocks is skipped: {out}");
    assert!(out.lines().any(|l| l.starts_with("ok") && l.contains("d_right.hnn")), "{out}");
    assert!(
        out.lines().any(|l| l.starts_with("skip") && l.contains("e_no_data.hnn") && l.contains("not present")),
        "{out}"
    );
    assert_eq!(out.lines().last(), Some("1 passed, 2 failed"), "{out}");
    let missing = hnnc_test(&[&dir.join("nope")]);
    assert_eq!(missing.status.code(), Some(2));
}

/// Every peer-benchmark spec checks (`hnnc check`: parse, names, units, networks read and
/// their arity), so the ARCH-COMP and ReachNN specs stay valid although their runs, minutes
/// long, belong to `cargo bench --bench peers`. A spec whose networks are read in place
/// from `../shared/peers` (a network path into it; comments that name it do not count) is
/// skipped when that folder is absent (a user's clone).
#[test]
fn every_benchmark_spec_checks() {
    let peers = root().join("../shared/peers").is_dir();
    let mut checked = 0;
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("specs/benchmarks"))
        .expect("specs/benchmarks")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "hnn"))
        .collect();
    files.sort();
    for path in &files {
        let text = std::fs::read_to_string(path).expect("read spec");
        if !peers && text.contains("\"../../../shared/peers/") {
            eprintln!("skipped {}: ../shared/peers is absent", path.display());
            continue;
        }
        let o =
            Command::new(env!("CARGO_BIN_EXE_hnnc")).arg("check").arg(path).current_dir(root()).output().expect("run");
        assert_eq!(o.status.code(), Some(0), "{}: {}", path.display(), String::from_utf8_lossy(&o.stderr));
        checked += 1;
    }
    // acc, airplane, attitude_control, double_pendulum, quadrotor, single_pendulum, tora,
    // unicycle, vertical_cas ship their networks.
    assert!(checked >= 9, "{checked} benchmark specs checked");
}

#[test]
fn junit_and_json_formats() {
    let dir = temp_dir("formats");
    let cart = std::fs::read_to_string(root().join("specs/examples/cart.hnn")).expect("cart");
    let nets = root().join("specs/examples/nets/saturated_feedback.json");
    let cart = cart.replace("\"nets/saturated_feedback.json\"", &format!("{:?}", nets.display().to_string()));
    let two = cart.replace(
        "verify Feedback on Approach { expect safe }",
        "verify right: Feedback on Approach { expect safe }\nverify wrong: Feedback on Approach { expect unsafe }\n\
         verify loose: Feedback on Approach { samples 500 }",
    );
    std::fs::write(dir.join("a_two.hnn"), two).expect("write");
    std::fs::write(dir.join("b_broken.hnn"), "system S { state x; der x = y }\n").expect("write");
    let run = |format: &str| {
        Command::new(env!("CARGO_BIN_EXE_hnnc"))
            .args(["test", "--format", format])
            .arg(&dir)
            .current_dir(root())
            .output()
            .expect("run hnnc")
    };
    let o = run("junit");
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let xml = stdout(&o);
    let doc = roxmltree::Document::parse(&xml).unwrap_or_else(|e| panic!("invalid XML: {e}\n{xml}"));
    let top = doc.root_element();
    assert_eq!(top.tag_name().name(), "testsuites");
    let suites: Vec<_> = top.children().filter(|n| n.has_tag_name("testsuite")).collect();
    assert_eq!(suites.len(), 2, "{xml}");
    // One testcase per block with an `expect`; the unmet one has a failure.
    let cases: Vec<_> = suites[0].children().filter(|n| n.has_tag_name("testcase")).collect();
    let names: Vec<_> = cases.iter().filter_map(|c| c.attribute("name")).collect();
    assert_eq!(names, ["right", "wrong"], "{xml}");
    assert!(cases[0].children().all(|n| !n.has_tag_name("failure")));
    let failure = cases[1].children().find(|n| n.has_tag_name("failure")).expect("failure");
    assert!(failure.attribute("message").is_some_and(|m| m.contains("expected unsafe")), "{xml}");
    assert_eq!(suites[0].attribute("failures"), Some("1"));
    assert!(suites[1].descendants().any(|n| n.has_tag_name("failure")), "the broken spec fails: {xml}");
    assert_eq!(top.attribute("failures"), Some("2"));

    let o = run("json");
    assert_eq!(o.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!((doc["passed"].as_u64(), doc["failed"].as_u64()), (Some(1), Some(2)), "{doc}");
    assert_eq!(doc["files"][0]["blocks"][2]["status"], "skip");
    assert_eq!(doc["files"][1]["status"], "fail");
}
