//! `hnnc verify --plot DIR [--axes X,Y]`: one SVG per block that parses, holds the title and
//! a rectangle per flowpipe entry, and renders (with resvg, no fonts needed) to a PNG with
//! the flowpipe, the unsafe set and the trajectories in it.

mod common;

use hnnc::plan::PlanFile;
use hnnc::report::Report;
use hnnc::report::plot::{self, Axis};
use resvg::{tiny_skia, usvg};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hnnc(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_hnnc")).args(args).current_dir(common::root()).output();
    match out {
        Ok(o) => o,
        Err(e) => panic!("cannot run hnnc: {e}"),
    }
}

/// A fresh folder under the target directory (kept after the run, to look at).
fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("plot").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `verify --plot FIGS --axes p1,t` of one block of the left turn (`--only`: the spec's
/// common-set blocks take minutes), with `extra` arguments.
fn left_turn_block(block: &str, figs: &Path, extra: &[&str]) -> std::process::Output {
    let f = figs.display().to_string();
    let mut args = vec!["verify", "specs/left_turn.hnn", "--quiet", "--only", block, "--plot", &f, "--axes", "p1,t"];
    args.extend(extra);
    hnnc(&args)
}

/// Runs `verify --plot` (and `--report`) on `spec`; returns the report and the figures.
fn verify_plot(spec: &str, axes: Option<&str>, code: i32, name: &str) -> (Report, PathBuf) {
    let dir = out_dir(name);
    let report = dir.join("report.json");
    let figs = dir.join("figs");
    let (r, f) = (report.display().to_string(), figs.display().to_string());
    let mut args = vec!["verify", spec, "--quiet", "--report", &r, "--plot", &f];
    if let Some(a) = axes {
        args.extend(["--axes", a]);
    }
    let out = hnnc(&args);
    assert_eq!(out.status.code(), Some(code), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Report = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    (report, figs)
}

/// Pixel counts of a rendered figure.
#[derive(Debug, Default)]
struct Pixels {
    width: u32,
    height: u32,
    png_bytes: usize,
    not_white: usize,
    red: usize,
    blue: usize,
    dark: usize,
}

/// Parses the SVG (an XML parse), renders it and writes the PNG next to it.
fn render(svg_path: &Path) -> Pixels {
    let text = std::fs::read_to_string(svg_path).unwrap();
    let tree = match usvg::Tree::from_str(&text, &usvg::Options::default()) {
        Ok(t) => t,
        Err(e) => panic!("{}: not a valid SVG: {e}", svg_path.display()),
    };
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    let png = pixmap.encode_png().unwrap();
    std::fs::write(svg_path.with_extension("png"), &png).unwrap();
    let mut p = Pixels { width: size.width(), height: size.height(), png_bytes: png.len(), ..Pixels::default() };
    for px in pixmap.pixels() {
        let c = px.demultiply();
        let (r, g, b) = (c.red() as i32, c.green() as i32, c.blue() as i32);
        if (r, g, b) != (255, 255, 255) {
            p.not_white += 1;
        }
        if r > g + 60 && r > b + 60 {
            p.red += 1;
        }
        if b > r + 20 && b >= g {
            p.blue += 1;
        }
        if r < 140 && g < 140 && b < 140 {
            p.dark += 1;
        }
    }
    p
}

fn check_figure(report: &Report, figs: &Path) -> Vec<(String, Pixels)> {
    let mut out = Vec::new();
    for b in &report.results {
        let path = figs.join(format!("{}_on_{}.svg", b.planner, b.scenario));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(text.contains("<svg") && text.trim_end().ends_with("</svg>"), "{}", path.display());
        let title = format!("{} on {}: {}", b.planner, b.scenario, b.verdict.to_uppercase());
        assert!(text.contains(&title), "no title `{title}` in {}", path.display());
        if b.verdict == "safe" {
            assert!(!b.flowpipe.is_empty());
            assert!(text.matches("<rect").count() >= b.flowpipe.len(), "{}", path.display());
        }
        let px = render(&path);
        assert!(px.width > 0 && px.height > 0 && px.png_bytes > 0, "{px:?}");
        assert!(px.not_white > 10_000, "{}: nearly blank: {px:?}", path.display());
        out.push((b.verdict.clone(), px));
    }
    out
}

#[test]
fn cart_figure_over_time_and_position() {
    let (report, figs) = verify_plot("specs/examples/cart.hnn", Some("t,x"), 0, "cart");
    let px = check_figure(&report, &figs);
    assert_eq!(px.len(), 1);
    let p = &px[0].1;
    assert!(p.blue > 1_000, "the flowpipe is missing: {p:?}");
    assert!(p.red > 1_000, "the unsafe set x <= -0.5 is missing: {p:?}");
    assert!(p.dark > 500, "the trajectories are missing: {p:?}");
    let text = std::fs::read_to_string(figs.join("Feedback_on_Approach.svg")).unwrap();
    assert!(text.contains("time (s)") && text.contains("x (m)"), "axis titles");
    assert!(text.contains("unsafe overshoot") && text.contains("reach settled"), "legend");
    assert!(text.contains("100 sampled trajectories"));
}

#[test]
fn hierarchical_figure_colours_each_mode() {
    let (report, figs) = verify_plot("tests/engine/hier_gap.hnn", Some("t,y"), 0, "hier");
    let px = check_figure(&report, &figs);
    assert!(px[0].1.blue > 500 && px[0].1.red > 500, "{:?}", px[0].1);
    let text = std::fs::read_to_string(figs.join("Split_on_Gap.svg")).unwrap();
    // `t` is the state here, with its unit.
    assert!(text.contains("t (s)") && !text.contains("time (s)"));
    assert!(text.contains("mode left") && text.contains("mode right"));
    // The unsafe band -0.1 <= y <= 0.1, t >= 0.5 involves only the axes: not projected.
    assert!(text.contains("unsafe middle") && !text.contains("projected"));
}

#[test]
fn unsafe_figure_shows_the_counterexample() {
    let (report, figs) = verify_plot("tests/engine/single_gap.hnn", None, 1, "unsafe");
    assert_eq!(report.results[0].verdict, "unsafe");
    let px = check_figure(&report, &figs);
    assert!(px[0].1.red > 1_000 && px[0].1.dark > 200, "{:?}", px[0].1);
    let text = std::fs::read_to_string(figs.join("Single_on_Gap.svg")).unwrap();
    assert!(text.contains("counterexample"));
    // The default axes: time (the state named t) and the first state, y.
    assert!(text.contains("t (s)") && text.contains("y (m)"));
}

#[test]
fn an_unknown_axis_stops_before_verifying() {
    let dir = out_dir("bad-axis");
    let f = dir.join("figs").display().to_string();
    let out = hnnc(&["verify", "specs/examples/cart.hnn", "--plot", &f, "--axes", "t,speed"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("`speed`") && err.contains("`x`") && err.contains("`v`"), "{err}");
    assert!(out.stdout.is_empty(), "verification ran: {}", String::from_utf8_lossy(&out.stdout));
    assert!(!dir.join("figs").exists());
    let out = hnnc(&["verify", "specs/examples/cart.hnn", "--plot", &f, "--axes", "x"]);
    assert_eq!(out.status.code(), Some(2));
}

/// Degenerate inputs draw without panicking: no flowpipe and no trajectories, point boxes,
/// infinite and enormous bounds, the same axis twice.
#[test]
fn degenerate_inputs_still_draw() {
    let (report, _) = verify_plot("specs/examples/cart.hnn", Some("x,v"), 0, "degenerate");
    let dir = out_dir("degenerate-plan");
    let plan_path = dir.join("plan.json");
    let out = hnnc(&["plan", "specs/examples/cart.hnn", "-o", &plan_path.display().to_string()]);
    assert_eq!(out.status.code(), Some(0));
    let file: PlanFile = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    let plan = &file.plans[0];
    let base = &report.results[0];
    let axes_list = [(Axis::Time, Axis::State(0)), (Axis::State(0), Axis::State(1)), (Axis::State(1), Axis::State(1))];
    let mut variants = Vec::new();
    let mut empty = base.clone();
    empty.flowpipe.clear();
    variants.push(empty.clone());
    let mut point = empty.clone();
    let mut e = base.flowpipe[0].clone();
    e.t = [0.0, 0.0];
    e.bounds = vec![[1.0, 1.0], [0.0, 0.0]];
    point.flowpipe.push(e.clone());
    variants.push(point.clone());
    let mut wild = point.clone();
    e.bounds = vec![[f64::NEG_INFINITY, f64::INFINITY], [-1e300, 1e300]];
    wild.flowpipe.push(e.clone());
    e.bounds = vec![[0.0, 1.0]];
    wild.flowpipe.push(e);
    variants.push(wild);
    for b in &variants {
        for axes in axes_list {
            match plot::svg(plan, b, &[], axes) {
                Ok(svg) => assert!(svg.contains("<svg") && svg.contains("Feedback on Approach")),
                Err(e) => panic!("{axes:?}: {e}"),
            }
        }
    }
    assert_eq!(plot::parse_axes(plan, None), Ok((Axis::Time, Axis::State(0))));
    assert_eq!(plot::parse_axes(plan, Some("v,x")), Ok((Axis::State(1), Axis::State(0))));
    assert!(plot::parse_axes(plan, Some("t,w")).is_err_and(|e| e.contains("`x`, `v`")));
}

#[test]
fn a_set_that_changes_with_updates_is_drawn_per_phase() {
    // The left turn's shrinking window: tau_min is 13, 15, 17, 19, 20 from t = 6, 7, 8, 9,
    // 10 (1 to 4 s after the start), so the collision set is drawn five times.
    // The paper's two hierarchical blocks only (the spec's other blocks take minutes).
    let dir = out_dir("left-turn");
    let figs = dir.join("figs");
    for block in ["Hierarchical on ShrinkingWindow", "Hierarchical on FixedWindow"] {
        let report = dir.join("report.json");
        let r = report.display().to_string();
        let out = left_turn_block(block, &figs, &["--report", &r]);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let report: Report = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        check_figure(&report, &figs);
    }
    let text = std::fs::read_to_string(figs.join("Hierarchical_on_ShrinkingWindow.svg")).unwrap();
    for from in ["0", "1", "2", "3", "4"] {
        let label = format!("unsafe collision from {from}");
        assert!(text.contains(&label), "{label} missing");
    }
    // The fixed window's set does not change: drawn once, whole (tau_min, tau_max known).
    let fixed = std::fs::read_to_string(figs.join("Hierarchical_on_FixedWindow.svg")).unwrap();
    assert!(fixed.contains("unsafe collision") && !fixed.contains("from 0") && !fixed.contains("projected"));
}

/// The plan of the spec's first block, through `hnnc plan`.
fn first_plan(spec: &str, name: &str) -> hnnc::plan::ReachPlan {
    let plan_path = out_dir(name).join("plan.json");
    let out = hnnc(&["plan", spec, "-o", &plan_path.display().to_string()]);
    assert_eq!(out.status.code(), Some(0));
    let file: PlanFile = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    file.plans.into_iter().next().unwrap()
}

/// Flowpipe boxes (drawn at opacity 0.22) filled with `colour`, as `x` positions.
fn boxes_of(svg: &str, colour: &str) -> Vec<f64> {
    svg.split("<rect")
        .skip(1)
        .filter(|r| r.contains("opacity=\"0.22\"") && r.contains(&format!("fill=\"{colour}\"")))
        .map(|r| {
            let x = r.split("x=\"").nth(1).and_then(|v| v.split('"').next()).unwrap();
            x.parse().unwrap()
        })
        .collect()
}

/// The contents of the SVG's `<text>` elements, trimmed.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.trim().to_string()))
        .collect()
}

fn count_text(svg: &str, text: &str) -> usize {
    texts(svg).iter().filter(|t| *t == text).count()
}

/// The first two colours of the palette: the first and second mode of a planner.
const FIRST_MODE: &str = "#1F77B4";
const SECOND_MODE: &str = "#FF7F0E";

/// `Alternate` switches flip, hold, flip at steps 0, 1, 2: each box takes the colour of
/// the mode in force at its step (modes `hold, flip`: hold first).
#[test]
fn each_box_has_the_colour_of_its_step_mode() {
    let (report, figs) = verify_plot("tests/engine/switched.hnn", Some("t,x"), 0, "switched");
    let b = &report.results[0];
    assert_eq!(b.modes, ["hold", "flip"]);
    let last: Vec<(usize, &str)> = b.flowpipe.iter().map(|e| (e.step, e.branch.last().unwrap().as_str())).collect();
    assert_eq!(last, [(0, "flip"), (1, "hold"), (2, "flip")]);
    let px = check_figure(&report, &figs);
    assert!(px[0].1.blue > 1_000, "{:?}", px[0].1);
    let svg = std::fs::read_to_string(figs.join("Alternate_on_Above.svg")).unwrap();
    assert_eq!((boxes_of(&svg, FIRST_MODE).len(), boxes_of(&svg, SECOND_MODE).len()), (1, 2), "hold once, flip twice");
    assert!(svg.contains("reachable set, mode hold") && svg.contains("reachable set, mode flip"));
}

/// `--panels modes`: one panel per mode, side by side, each with its mode's boxes.
#[test]
fn one_panel_per_mode() {
    let dir = out_dir("panels");
    let f = dir.join("figs").display().to_string();
    let out = hnnc(&["verify", "tests/engine/hier_gap.hnn", "--quiet", "--plot", &f, "--panels", "modes"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let path = dir.join("figs/Split_on_Gap.svg");
    render(&path);
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.contains("width=\"1420\""), "two panels of 560 and the legend");
    assert!(svg.contains("Split on Gap: SAFE"));
    assert_eq!((count_text(&svg, "mode left"), count_text(&svg, "mode right")), (1, 1), "captions");
    let (left, right) = (boxes_of(&svg, FIRST_MODE), boxes_of(&svg, SECOND_MODE));
    assert!(!left.is_empty() && left.iter().all(|x| *x < 560.0), "mode left in the first panel: {left:?}");
    assert!(!right.is_empty() && right.iter().all(|x| (560.0..1120.0).contains(x)), "{right:?}");
    assert_eq!(count_text(&svg, "unsafe middle"), 1, "the sets once in the legend");
    // The left turn's three modes, two of them never selected on the paper's fixed-window
    // set (proceed only); a single planner: one chart.
    for block in ["Hierarchical on FixedWindow", "Single on SingleWindow"] {
        let out = left_turn_block(block, &dir.join("figs"), &["--panels", "modes"]);
        assert_eq!(out.status.code(), Some(0));
    }
    let svg = std::fs::read_to_string(dir.join("figs/Hierarchical_on_FixedWindow.svg")).unwrap();
    assert!(svg.contains("width=\"1980\""));
    for caption in ["mode stop (no reachable set)", "mode yield (no reachable set)", "mode proceed"] {
        assert_eq!(count_text(&svg, caption), 1, "{caption}");
    }
    let single = std::fs::read_to_string(dir.join("figs/Single_on_SingleWindow.svg")).unwrap();
    assert!(single.contains("width=\"1060\"") && !texts(&single).iter().any(|t| t.starts_with("mode ")));
    // --panels needs --plot.
    let out = hnnc(&["verify", "tests/engine/hier_gap.hnn", "--panels", "modes"]);
    assert_eq!(out.status.code(), Some(2));
}

/// An UNSAFE block whose report also has a flowpipe draws both, on every panel.
#[test]
fn an_unsafe_block_with_a_flowpipe_draws_both() {
    let (safe, _) = verify_plot("tests/engine/switched.hnn", None, 0, "both-safe");
    let (bad, _) = verify_plot("tests/engine/switched_unsafe.hnn", None, 1, "both-unsafe");
    let plan = first_plan("tests/engine/switched_unsafe.hnn", "both-plan");
    let mut block = bad.results[0].clone();
    assert!(block.counterexample.is_some());
    // The same system and initial set: the safe block's flowpipe holds this one's start.
    block.flowpipe = safe.results[0].flowpipe.clone();
    let dir = out_dir("both");
    for (panels, n) in [(plot::Panels::None, 1), (plot::Panels::Modes, 2)] {
        let svg = plot::svg_with(&plan, &block, &[], (Axis::Time, Axis::State(0)), panels).unwrap();
        let path = dir.join(format!("panels_{n}.svg"));
        std::fs::write(&path, &svg).unwrap();
        render(&path);
        assert!(svg.contains("Alternate on Above: UNSAFE"));
        assert_eq!(boxes_of(&svg, FIRST_MODE).len() + boxes_of(&svg, SECOND_MODE).len(), 3, "{n} panel(s)");
        // The counterexample on every panel, and its legend key.
        assert_eq!(svg.matches("stroke=\"#D62728\" stroke-width=\"3\"").count(), n + 1, "{n} panel(s)");
        assert!(svg.contains("counterexample: high"));
    }
}
