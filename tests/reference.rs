//! Every example of the language reference (`../shared/design/language.md`, copied into
//! `tests/reference/`) parses, checks without errors, means what it says, and compiles to
//! the snapshot-tested plan.

mod common;

use common::*;
use hnnc::check::model::{Control, Expectation, Selection, Trigger};

fn checked(name: &str) -> hnnc::check::Checked {
    let c = check_with(&format!("tests/reference/{name}.hnn"), &reference_nets());
    assert!(c.diagnostics.is_empty(), "{name}:\n{}", rendered(&c));
    c
}

#[test]
fn reference_copies_match_the_design_document() {
    let doc = root().join("../shared/design/language.md");
    let Ok(text) = std::fs::read_to_string(&doc) else {
        eprintln!("skipped: {} is absent (a user's clone has no shared/)", doc.display());
        return;
    };
    let blocks: Vec<&str> = text.split("```hnn\n").skip(1).filter_map(|b| b.split("```").next()).collect();
    for (block, name) in blocks.iter().zip(["left_turn", "highway_merging", "reach_benchmark"]) {
        let copy = std::fs::read_to_string(root().join(format!("tests/reference/{name}.hnn"))).unwrap_or_default();
        assert_eq!(*block, copy, "tests/reference/{name}.hnn differs from language.md");
    }
    assert!(blocks.iter().any(|b| b.contains("train Hierarchical from Expert on TrainingSet")));
    // The uncertainty example, followed in the copy by the network it calls.
    let swing = std::fs::read_to_string(root().join("tests/reference/swing.hnn")).unwrap_or_default();
    assert!(blocks.iter().any(|b| b.contains("disturbance w in [-1, 1]") && swing.starts_with(*b)));
}

#[test]
fn uncertainty_example_means_what_it_says() {
    let c = checked("swing");
    let m = &c.model;
    let sys = &m.systems[0];
    assert_eq!(sys.disturbances.len(), 1);
    assert_eq!(sys.disturbances[0].range.outer().lo, -1.0);
    // der x = w * cos(s) + u reads the disturbance.
    let flow = format!("{:?}", sys.flow[0]);
    assert!(flow.contains("Disturbance { index: 0 }"), "{flow}");
    let p = &m.planners[0];
    assert_eq!(p.noises.len(), 1);
    let Control::Single { assign, .. } = &p.control else { panic!("a single planner") };
    assert!(format!("{:?}", assign[0].value).contains("Noise { index: 0 }"));
}

#[test]
fn left_turn_means_what_it_says() {
    let c = checked("left_turn");
    let m = &c.model;
    assert_eq!(m.systems[0].states.len(), 5);
    assert_eq!(m.verifies.len(), 3);
    let hier = &m.planners[1];
    let Control::Hierarchical { selection: Selection::Rules { rules }, modes, .. } = &hier.control else {
        panic!("Hierarchical should be hierarchical")
    };
    assert_eq!(modes.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(), ["stop", "yield", "proceed"]);
    assert!(rules[2].condition.is_none());
    assert_eq!(m.verifies[0].expect, Some(Expectation::Unsafe));
    assert_eq!(m.verifies[1].trigger, Some(Trigger::Once));
    assert_eq!(m.verifies[2].trigger, Some(Trigger::OnUpdate));
    // 12 s at 0.5 s; the shrinking window's updates at t = 7, 8, 9, 10 from t = 6.
    assert_eq!(m.verifies[1].horizon_steps, 24);
    assert_eq!(m.verifies[2].horizon_steps, 32);
    assert_eq!(m.verifies[2].update_steps, [2, 4, 6, 8]);
    let collision = &m.scenarios[0].unsafe_sets[0];
    assert_eq!(collision.constraints.len(), 4);
}

#[test]
fn highway_merging_means_what_it_says() {
    let c = checked("highway_merging");
    let m = &c.model;
    assert_eq!(m.verifies[0].expect, Some(Expectation::NoWindow { window: 0, holding: None }));
    assert_eq!(m.verifies[1].expect, Some(Expectation::Window { window: 0, lo: 80.0, hi: 110.0 }));
    // abs(p1 - p2) <= 19.75 is two rows.
    assert_eq!(m.scenarios[0].windows[0].avoid.constraints.len(), 2);
    assert_eq!(m.verifies[1].horizon_steps, 16);
}

#[test]
fn reach_benchmark_means_what_it_says() {
    let c = checked("reach_benchmark");
    let m = &c.model;
    // 0.95 and 1.05 are not doubles: each end is the pair of doubles around its decimal;
    // the outer range holds both decimals, the inner one only values between them.
    let k = m.systems[0].params[0].range;
    for end in [k.lo, k.hi] {
        assert_eq!(end.hi, end.lo.next_up(), "{end:?} is the pair of doubles around a decimal");
    }
    assert!(k.lo.lo <= 0.95 && 0.95 <= k.lo.hi && k.hi.lo <= 1.05 && 1.05 <= k.hi.hi, "{k:?}");
    let (outer, inner) = (k.outer(), k.inner().expect("a wide range has an inner reading"));
    assert!(outer.lo == k.lo.lo && outer.hi == k.hi.hi && inner.lo == k.lo.hi && inner.hi == k.hi.lo);
    assert_eq!(m.verifies[0].reach_steps, [35]);
    assert_eq!(m.verifies[0].horizon_steps, 35);
}

#[test]
fn training_example_checks() {
    let c = checked("training");
    assert_eq!(c.model.trains.len(), 1);
    assert_eq!(c.model.trains[0].hidden, [10, 10]);
    assert_eq!(c.model.trains[0].samples, 20000);
}

#[test]
fn plans_of_the_examples() {
    for name in ["left_turn", "highway_merging", "reach_benchmark"] {
        let c = checked(name);
        let plan = hnnc::plan::build(&c.model, &c.sources, &format!("tests/reference/{name}.hnn"));
        let mut json = serde_json::to_string_pretty(&plan).unwrap_or_default();
        json = json.replace(&format!("{}/", root().display()), "");
        insta::assert_snapshot!(format!("plan_{name}"), json);
    }
}
