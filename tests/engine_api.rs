//! The engine through the library: the paths of the verdicts that the exact-answer specs of
//! `tests/engine.rs` do not reach alone (falsification from a stuck cell, UNKNOWN with its
//! location, the time limit) and the report's round trip.

use hnnc::engine::{self, Options, Verdict, Why};
use hnnc::plan::ReachPlan;
use std::path::Path;

fn plans(spec: &str) -> Vec<ReachPlan> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(spec);
    let checked = hnnc::check::check_file(&path, &hnnc::check::DiskFiles, &hnnc::check::Options::from_env());
    assert!(!checked.has_errors(), "{spec}: {:?}", checked.diagnostics);
    hnnc::plan::build(&checked.model, &checked.sources, spec).plans
}

fn run(plan: &ReachPlan, opts: Options<'_>) -> engine::BlockResult {
    let nets = hnnc::sim::load_networks(plan).expect("networks");
    engine::verify(plan, &nets, opts)
}

#[test]
fn a_stuck_cell_is_falsified_from_its_initial_states() {
    // No samples up front: the UNSAFE answer must come from the cell whose enclosure met
    // the set at the minimum width.
    let mut plan = plans("tests/engine/refined_unsafe.hnn").remove(0);
    plan.settings.samples = Some(0);
    let r = run(&plan, Options::default());
    assert_eq!(r.verdict, Verdict::Unsafe, "{}", r.reason);
    assert!(r.reason.contains("cell"), "{}", r.reason);
    let c = r.counterexample.expect("counterexample");
    // x(t) = x0 + v0 t + t^2 / 4 from the reported start: inside `x >= 2.475` at `at`.
    let (x0, v0, t) = (c.initial[0], c.initial[1], c.at);
    assert!(x0 + v0 * t + t * t / 4.0 >= 2.475, "{c:?}");
    assert!(r.stats.cells > 0 && r.stats.splits > 0);
}

#[test]
fn unknown_says_where_and_why() {
    let plan = plans("tests/engine/boundary_unknown.hnn").remove(0);
    let r = run(&plan, Options::default());
    assert_eq!(r.verdict, Verdict::Unknown, "{}", r.reason);
    let u = r.unknown.expect("location");
    // The maximum 2.5 is reached at the horizon, t = 2 s: the last step (19 of 20).
    assert_eq!(u.step, 19, "{u:?}");
    assert!(matches!(&u.why, Why::UnsafeMet { set, time } if set == "far" && time.hi() >= 2.0), "{u:?}");
    assert!(u.stopped.contains("bisected"), "{}", u.stopped);
    // The stuck cell holds the states that lead to the maximum (x = 0.5 + 0.5 t + t^2/4
    // and v = 0.5 + t / 2 at t = 1.9 from x0 = v0 = 0.5).
    let (x, v) = (0.5 + 0.5 * 1.9 + 1.9 * 1.9 / 4.0, 0.5 + 1.9 / 2.0);
    assert!(u.cell[0].lo() <= x + 1e-9 && x - 1e-9 <= u.cell[0].hi(), "{u:?}");
    assert!(u.cell[1].lo() <= v + 1e-9 && v - 1e-9 <= u.cell[1].hi(), "{u:?}");
    assert!(r.counterexample.is_none());
}

#[test]
fn the_time_limit_gives_unknown() {
    let plan = plans("tests/engine/nonlinear.hnn").remove(0);
    let r = run(
        &plan,
        Options { time_limit_s: Some(1e-9), progress: None, interrupt: None, flowpipe_always: false, region: None },
    );
    assert_eq!(r.verdict, Verdict::Unknown, "{}", r.reason);
    assert_eq!(r.unknown.expect("location").why, Why::TimeLimit);
}

#[test]
fn the_report_reads_back() {
    let plan = plans("specs/examples/cart.hnn").remove(0);
    let r = run(&plan, Options::default());
    assert_eq!(r.verdict, Verdict::Safe, "{}", r.reason);
    let block = hnnc::report::block(&plan, &r, 0.0);
    assert_eq!(block.met, Some(true));
    assert_eq!(block.stats.steps, 50);
    assert_eq!(block.flowpipe.len(), 50, "one entry per step of the single branch");
    let doc = hnnc::report::Report {
        format: "hnnc-report".into(),
        version: hnnc::report::REPORT_VERSION,
        spec: "cart".into(),
        specs: vec!["cart".into()],
        results: vec![block],
        shard: None,
        merged: None,
    };
    let text = serde_json::to_string(&doc).expect("serialise");
    let back: hnnc::report::Report = serde_json::from_str(&text).expect("read back");
    assert_eq!(back, doc);
    // Every step's box holds the reach target's time check: the cart settles.
    let last = &back.results[0].flowpipe[49].bounds;
    assert!(last[0][0] >= -0.2 && last[0][1] <= 0.2, "{last:?}");
}

/// A step's box tightens only the segments that could hold its ends, and is the same box
/// as tightening every segment: on a flowpipe of a nonlinear plant (the Van der Pol
/// oscillator) over many segments, whose term-wise boxes are wider than the tightened.
fn boxes(segs: &[hnnc::numeric::Segment]) -> Vec<hnnc::engine::sets::SegmentBox<'_>> {
    segs.iter().map(hnnc::engine::sets::SegmentBox::new).collect()
}

#[test]
fn the_lazy_step_box_is_the_box_of_every_tightened_segment() {
    use hnnc::engine::sets::segments_hull;
    use hnnc::numeric::{Expr, FlowSettings, Interval, Segment, TaylorModel, flowpipe};
    let iv = |lo: f64, hi: f64| Interval::new(lo, hi).unwrap();
    let (x, y) = (Expr::state(0), Expr::state(1));
    let rhs = vec![y.clone(), Expr::constant(1.0) * (Expr::constant(1.0) - x.clone().pow(2)) * y.clone() - x.clone()];
    let init = TaylorModel::from_box(&[iv(1.25, 1.55), iv(2.28, 2.32)], 4).unwrap();
    let settings = FlowSettings { order: 4, max_step: 0.05, hull_ldb_iterations: 0, ..FlowSettings::default() };
    let fp = flowpipe(&rhs, &init, &[], &[], 1.5, &settings).unwrap();
    assert!(fp.segments.len() >= 20, "{}", fp.segments.len());
    let every: Vec<Vec<Interval>> = boxes(&fp.segments).iter().map(|b| b.tight().to_vec()).collect();
    let eager: Vec<Interval> = (0..2).map(|i| every.iter().skip(1).fold(every[0][i], |h, b| h.hull(b[i]))).collect();
    assert_eq!(segments_hull(&boxes(&fp.segments)), Some(eager.clone()));
    // boxes tightened already are reused, with the same result
    let some = boxes(&fp.segments);
    some.iter().step_by(3).for_each(|b| assert!(!b.tight().is_empty()));
    assert_eq!(segments_hull(&some), Some(eager));
    let tighter = fp.segments.iter().zip(&every).any(|(s, t)| s.hull.iter().zip(t).any(|(a, b)| a != b));
    assert!(tighter, "no segment's box tightens: the test cannot tell the lazy box from the cheap one");
    assert_eq!(segments_hull(&[]), None);
    // The segment with the lowest term-wise end is not the one with the lowest tightened
    // end: `2 z0 + z0 z1 / 2 + z1 / 2` is bounded by -3 term-wise and by about -2
    // tightened (its minimum), `-2.5 + z0 / 10` by -2.6 either way.
    let segment = |terms: &[(Vec<u32>, f64)]| {
        let m = TaylorModel::from_terms(2, 4, terms).unwrap();
        Segment { t: Interval::ZERO, start: 0.0, step: 0.1, hull: vec![m.bound()], models: vec![m] }
    };
    let a = segment(&[(vec![1, 0], 2.0), (vec![1, 1], 0.5), (vec![0, 1], 0.5)]);
    let b = segment(&[(vec![0, 0], -2.5), (vec![1, 0], 0.1)]);
    let pair = [a, b];
    let lone = boxes(&pair);
    assert!(pair[0].hull[0].lo() < pair[1].hull[0].lo() && lone[0].tight()[0].lo() > pair[1].hull[0].lo());
    let eager = lone[0].tight()[0].hull(lone[1].tight()[0]);
    assert_eq!(segments_hull(&boxes(&pair)), Some(vec![eager]));
}
