//! A method per network (`method M for NAME` in a verify block): from the source into the
//! plan, through the plan's JSON, and into the engine, where each network call is enclosed
//! with its own network's method. The flowpipe containment of mixed methods is checked by
//! `tests/engine.rs` (`*_mixed.hnn`).

use hnnc::check::model::Method;
use hnnc::check::{DiskFiles, MemFiles, Options, check_file};
use hnnc::engine::{self, Verdict, Why};
use hnnc::plan::{PlanFile, ReachPlan};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The plans of `text`, checked as if it were the file `path` (its networks on disk).
fn plans_of(path: &Path, text: &str) -> Vec<ReachPlan> {
    let mut files = MemFiles::over(&DiskFiles);
    files.insert(path, text.as_bytes().to_vec());
    let checked = check_file(path, &files, &Options::from_env());
    assert!(!checked.has_errors(), "{}: {:?}", path.display(), checked.diagnostics);
    hnnc::plan::build(&checked.model, &checked.sources, "spec").plans
}

fn plans(spec: &str) -> Vec<ReachPlan> {
    let path = root().join(spec);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{spec}: {e}"));
    plans_of(&path, &text)
}

fn method_of<'a>(plan: &'a ReachPlan, net: &str) -> Option<&'a Method> {
    plan.networks.iter().find(|n| n.name == net).unwrap_or_else(|| panic!("no network `{net}`")).method.as_ref()
}

fn run(plan: &ReachPlan) -> engine::BlockResult {
    let nets = hnnc::sim::load_networks(plan).unwrap_or_else(|e| panic!("networks: {e}"));
    engine::verify(plan, &nets, engine::Options::default())
}

#[test]
fn the_plan_gives_named_networks_their_method_and_the_others_none() {
    let plan = plans("tests/engine/hier_gap_mixed.hnn").remove(0);
    assert_eq!(plan.settings.method, Some(Method::Interval));
    assert_eq!(method_of(&plan, "side"), Some(&Method::Bernstein { degree: 3 }));
    assert_eq!(method_of(&plan, "go_right"), Some(&Method::Taylor { order: 4 }));
    assert_eq!(method_of(&plan, "go_left"), None, "an unnamed network keeps the block's method");
    // Without a parameter, the defaults of `method`.
    let text = std::fs::read_to_string(root().join("tests/engine/hier_gap_mixed.hnn")).unwrap_or_default();
    let text = text.replace("bernstein(degree 3) for side", "bernstein for side").replace("taylor(order 4)", "taylor");
    let plan = plans_of(&root().join("tests/engine/hier_gap_defaults.hnn"), &text).remove(0);
    assert_eq!(method_of(&plan, "side"), Some(&Method::Bernstein { degree: 3 }));
    assert_eq!(method_of(&plan, "go_right"), Some(&Method::Taylor { order: 4 }));
}

#[test]
fn the_plan_json_carries_a_network_method_only_when_it_has_one() {
    let plans = plans("tests/engine/hier_gap_mixed.hnn");
    let file = PlanFile { format: "hnnc-plan".into(), version: hnnc::plan::PLAN_VERSION, spec: "s".into(), plans };
    let text = serde_json::to_string(&file).unwrap_or_default();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let nets = &json["plans"][0]["networks"];
    let by_name =
        |n: &str| nets.as_array().and_then(|a| a.iter().find(|x| x["name"] == n)).cloned().unwrap_or_default();
    assert_eq!(by_name("side")["method"], serde_json::json!({"kind": "bernstein", "degree": 3}));
    assert_eq!(by_name("go_right")["method"], serde_json::json!({"kind": "taylor", "order": 4}));
    assert!(by_name("go_left").get("method").is_none(), "{}", by_name("go_left"));
    let back: PlanFile = serde_json::from_str(&text).unwrap_or_else(|e| panic!("read back: {e}"));
    assert_eq!(back, file);
    // A plan written before the field existed (version 2 without it) still reads, with no
    // network method of its own.
    let mut old = json.clone();
    for n in old["plans"][0]["networks"].as_array_mut().into_iter().flatten() {
        n.as_object_mut().map(|o| o.remove("method"));
    }
    let old: PlanFile = serde_json::from_value(old).unwrap_or_else(|e| panic!("old plan: {e}"));
    assert!(old.plans[0].networks.iter().all(|n| n.method.is_none()));
}

/// A degree whose total exceeds the Taylor-model limit: the Bernstein enclosure refuses it,
/// so a network given it makes the analysis UNKNOWN, and one not given it does not.
const REFUSED: Method = Method::Bernstein { degree: 101 };

fn set(plan: &mut ReachPlan, net: &str, m: Option<Method>) {
    if let Some(n) = plan.networks.iter_mut().find(|n| n.name == net) {
        n.method = m;
    }
}

fn refused_by_a_network(r: &engine::BlockResult) -> bool {
    r.verdict == Verdict::Unknown
        && r.unknown.as_ref().is_some_and(|u| matches!(&u.why, Why::Network(w) if w.contains("too large")))
}

#[test]
fn each_network_call_is_enclosed_with_its_own_method() {
    let base = plans("tests/engine/nonlinear_mixed.hnn").remove(0);
    assert_eq!(method_of(&base, "gain_one"), Some(&Method::Bernstein { degree: 3 }));
    let r = run(&base);
    assert_eq!(r.verdict, Verdict::Safe, "{}", r.reason);
    assert_eq!(r.tuning.method, "taylor(4), gain_one: bernstein(3)");

    // The refused method on one network only: that network's calls fail.
    for net in ["gain_one", "gain_half"] {
        let mut plan = base.clone();
        set(&mut plan, "gain_one", None);
        set(&mut plan, net, Some(REFUSED));
        let r = run(&plan);
        assert!(refused_by_a_network(&r), "{net}: {:?} {}", r.verdict, r.reason);
    }
    // The refused method for the block: a network without a method of its own uses it ...
    let mut plan = base.clone();
    plan.settings.method = Some(REFUSED);
    set(&mut plan, "gain_one", Some(Method::Taylor { order: 4 }));
    let r = run(&plan);
    assert!(refused_by_a_network(&r), "{:?} {}", r.verdict, r.reason);
    // ... and one with its own method does not: both named, the analysis succeeds.
    set(&mut plan, "gain_half", Some(Method::Bernstein { degree: 3 }));
    let r = run(&plan);
    assert_eq!(r.verdict, Verdict::Safe, "{}", r.reason);
    assert_eq!(r.tuning.method, "bernstein(101), gain_one: taylor(4), gain_half: bernstein(3)");
}

/// The paper's configuration on the left turn: the behavior network `mu` by Bernstein
/// polynomials, the motion networks by Taylor models. Both hierarchical blocks are proved
/// SAFE (as with Taylor models for every network); never UNSAFE, since the default analysis
/// proves them SAFE.
#[test]
fn left_turn_with_a_bernstein_behavior_network() {
    let path = root().join("specs/left_turn.hnn");
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let fixed = "verify Hierarchical on FixedWindow { expect safe }";
    let shrinking = "verify Hierarchical on ShrinkingWindow {\n    expect safe\n";
    assert!(text.contains(fixed) && text.contains(shrinking), "the spec's verify blocks changed");
    let text = text
        .replace(
            fixed,
            "verify Hierarchical on FixedWindow {\n    expect safe\n    method bernstein(degree 3) for mu\n}",
        )
        .replace(shrinking, &format!("{shrinking}    method bernstein(degree 3) for mu\n"));
    let plans = plans_of(&root().join("specs/left_turn_bernstein_mu.hnn"), &text);
    // The paper's two hierarchical experiments (the common set's blocks take minutes).
    let hierarchical: Vec<&ReachPlan> = plans
        .iter()
        .filter(|p| p.planner == "Hierarchical" && ["FixedWindow", "ShrinkingWindow"].contains(&p.scenario.as_str()))
        .collect();
    assert_eq!(hierarchical.len(), 2);
    for plan in hierarchical {
        assert_eq!(method_of(plan, "mu"), Some(&Method::Bernstein { degree: 3 }));
        assert!(plan.networks.iter().filter(|n| n.name != "mu").all(|n| n.method.is_none()));
        let r = run(plan);
        assert_eq!(r.verdict, Verdict::Safe, "{} on {}: {}", plan.planner, plan.scenario, r.reason);
        assert_eq!(r.tuning.method, "taylor(4), mu: bernstein(3)");
    }
}
