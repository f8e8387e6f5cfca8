//! `hnnc verify --plot DIR [--axes X,Y]`: one SVG per block that parses, holds the title and
//! a rectangle per flowpipe entry, and renders (with resvg, no fonts needed) to a PNG with
//! the flowpipe, the unsafe set and the trajectories in it.

mod common;

use common::hnnc;
use hnnc::plan::PlanFile;
use hnnc::report::Report;
use hnnc::report::plot::{self, Axis};
use resvg::{tiny_skia, usvg};
use std::path::{Path, PathBuf};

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

/// The first two colours of the palette: the first and second mode name in sorted order.
const FIRST_MODE: &str = "#1F77B4";
const SECOND_MODE: &str = "#FF7F0E";

/// `Alternate` switches flip, hold, flip at steps 0, 1, 2: each box takes the colour of
/// the mode in force at its step (colours by sorted name: flip first, then hold).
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
    assert_eq!((boxes_of(&svg, FIRST_MODE).len(), boxes_of(&svg, SECOND_MODE).len()), (2, 1), "flip twice, hold once");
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

/// The sets spec of the tests below: a clock `t` from 2 s, `g` set from 50 to 0 at
/// t = 3 (1 s after the start), `y` never on the axes; two planners with the same modes
/// declared in opposite orders.
fn sets_spec(dir: &Path) -> PathBuf {
    let nets = common::root().join("tests/engine/nets");
    let net = |name: &str| nets.join(name).display().to_string();
    let ramp = "initial { x in [0, 0.1]; g = 50; y in [0, 1]; t = 2 }\n    at t = 3 { g = 0 }";
    let flat = "initial { x in [0, 0.1]; g = 0; y in [0, 1]; t = 2 }";
    let text = format!(
        r#"system Ramp {{
    state x: m
    state g: m
    state y: m
    state t: s
    input u: m/s in [-2, 2]
    der x = u
    der g = 0
    der y = 0
    der t = 1
}}
network one = "{one}"
planner Push for Ramp {{
    every 0.5 s
    u = one(x)
}}
scenario Target for Ramp {{
    {ramp}
    reach there {{ x <= g + 2.5 }} at 2 s
    horizon 3 s
}}
scenario Phased for Ramp {{
    {ramp}
    unsafe hot {{ x >= g + 3.5 }}
    horizon 3 s
}}
scenario Windowed for Ramp {{
    {flat}
    unsafe late {{ x >= 3.5 }} during [0.5 s, 1 s]
    horizon 3 s
}}
scenario Elsewhere for Ramp {{
    {flat}
    unsafe far {{ y >= 5 }} during [0.5 s, 1 s]
    window w over x in [0, 10] avoiding {{ y >= 5 }}
    horizon 3 s
}}
verify Push on Target {{ expect safe }}
verify Push on Phased {{ expect safe }}
verify Push on Windowed {{ expect safe }}
verify Push on Elsewhere {{ }}

system Line {{
    state y: m
    input u: m/s in [-2, 2]
    der y = u
}}
network side = "{side}"
network go_left = "{left}"
network go_right = "{right}"
planner LeftFirst for Line {{
    every 0.5 s
    behavior side(y) {{
        left if side < 0
        right otherwise
    }}
    trigger once
    mode left {{ u = go_left(y) }}
    mode right {{ u = go_right(y) }}
}}
planner RightFirst for Line {{
    every 0.5 s
    behavior side(y) {{
        right if side >= 0
        left otherwise
    }}
    trigger once
    mode right {{ u = go_right(y) }}
    mode left {{ u = go_left(y) }}
}}
scenario Apart for Line {{
    initial {{ y in [-1, 0.5] }}
    horizon 1 s
}}
verify LeftFirst on Apart {{ }}
verify RightFirst on Apart {{ }}
"#,
        one = net("const_one.json"),
        side = net("identity.json"),
        left = net("const_minus_one.json"),
        right = net("const_one.json"),
    );
    let path = dir.join("sets.hnn");
    std::fs::write(&path, text).unwrap();
    path
}

/// The plans and report entries of the sets spec, by `PLANNER on SCENARIO`.
struct SetsRun {
    dir: PathBuf,
    plans: Vec<hnnc::plan::ReachPlan>,
    report: Report,
}

impl SetsRun {
    fn new(name: &str) -> SetsRun {
        let dir = out_dir(name);
        let spec = sets_spec(&dir).display().to_string();
        let (plan, report) = (dir.join("plan.json"), dir.join("report.json"));
        let out = hnnc(&["plan", &spec, "-o", &plan.display().to_string()]);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let out = hnnc(&["verify", &spec, "--quiet", "--report", &report.display().to_string()]);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let file: PlanFile = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
        let report: Report = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        SetsRun { dir, plans: file.plans, report }
    }

    fn block(&self, name: &str) -> (&hnnc::plan::ReachPlan, hnnc::report::BlockReport) {
        let plan = self.plans.iter().find(|p| format!("{} on {}", p.planner, p.scenario) == name).unwrap();
        let block = self.report.results.iter().find(|b| format!("{} on {}", b.planner, b.scenario) == name).unwrap();
        (plan, block.clone())
    }

    /// The figure of `block` on `axes`, written and rendered: its SVG and its pixels.
    fn figure(
        &self,
        plan: &hnnc::plan::ReachPlan,
        block: &hnnc::report::BlockReport,
        axes: (Axis, Axis),
        file: &str,
    ) -> (String, tiny_skia::Pixmap) {
        let svg = match plot::svg(plan, block, &[], axes) {
            Ok(s) => s,
            Err(e) => panic!("{file}: {e}"),
        };
        let path = self.dir.join(file);
        std::fs::write(&path, &svg).unwrap();
        render(&path);
        (svg, pixmap(&path))
    }
}

/// The rendered figure's pixels.
fn pixmap(svg_path: &Path) -> tiny_skia::Pixmap {
    let tree = usvg::Tree::from_str(&std::fs::read_to_string(svg_path).unwrap(), &usvg::Options::default()).unwrap();
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap
}

/// The pixels of the chart (left of the legend, 760 pixels wide) whose colour passes `keep`.
fn chart_pixels(p: &tiny_skia::Pixmap, keep: impl Fn(i32, i32, i32) -> bool) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for (k, px) in p.pixels().iter().enumerate() {
        let (x, y) = (k as u32 % p.width(), k as u32 / p.width());
        let c = px.demultiply();
        if x < 760 && keep(c.red() as i32, c.green() as i32, c.blue() as i32) {
            out.push((x, y));
        }
    }
    out
}

/// The columns and rows a set of pixels spans.
fn extent(px: &[(u32, u32)]) -> Option<([u32; 2], [u32; 2])> {
    let xs = px.iter().map(|p| p.0);
    let ys = px.iter().map(|p| p.1);
    Some(([xs.clone().min()?, xs.max()?], [ys.clone().min()?, ys.max()?]))
}

/// Red tints of any opacity (unsafe sets), not magenta, orange or yellow.
fn reddish(r: i32, g: i32, b: i32) -> bool {
    r > g + 10 && r > b + 10 && (g - b).abs() < 12
}
fn greenish(r: i32, g: i32, b: i32) -> bool {
    g > r + 60 && g > b + 60
}
fn bluish(r: i32, g: i32, b: i32) -> bool {
    b > r + 20 && b >= g
}
fn magenta(r: i32, g: i32, b: i32) -> bool {
    r > g + 80 && b > g + 80
}

/// A reach target over `g` (50 until the update 1 s after the start, then 0) at 2 s is
/// drawn at its instant, read with g = 0: on the clock axis a segment at t = 4, below the
/// flowpipe's top (x <= 2.5, the flowpipe reaches 3.1).
#[test]
fn a_reach_target_follows_the_updates() {
    let run = SetsRun::new("reach-phase");
    let (plan, block) = run.block("Push on Target");
    let (svg, px) = run.figure(plan, &block, (Axis::State(3), Axis::State(0)), "target.svg");
    assert!(svg.contains("reach there at 2.0 s"), "{:?}", texts(&svg));
    let green = chart_pixels(&px, greenish);
    let Some((gx, gy)) = extent(&green) else { panic!("no reach target drawn") };
    assert!(gx[1] - gx[0] <= 8, "drawn over {gx:?}, not at its instant");
    let Some((_, by)) = extent(&chart_pixels(&px, bluish)) else { panic!("no flowpipe") };
    assert!(gy[0] > by[0] + 20, "the target's top {gy:?} should be below the flowpipe's {by:?} (read at g = 0)");
    // On the time axis too: at its instant, read at g = 0.
    let (_, px) = run.figure(plan, &block, (Axis::Time, Axis::State(0)), "target_time.svg");
    let (gx, gy) = extent(&chart_pixels(&px, greenish)).unwrap();
    let (_, by) = extent(&chart_pixels(&px, bluish)).unwrap();
    assert!(gx[1] - gx[0] <= 8 && gy[0] > by[0] + 20, "{gx:?} {gy:?} {by:?}");
}

/// The stopped cell of an UNKNOWN block spans its step on a time axis (the report's
/// time is a point, the clock in the cell too).
#[test]
fn the_stopped_cell_is_visible_on_a_time_axis() {
    let run = SetsRun::new("stopped");
    let (plan, mut block) = run.block("Push on Target");
    block.verdict = "unknown".into();
    block.unknown = Some(hnnc::report::UnknownReport {
        step: 2,
        t: [1.0, 1.0],
        branch: Vec::new(),
        cell: vec![[1.0, 1.1], [0.0, 0.0], [0.0, 1.0], [3.0, 3.0]],
        params: Vec::new(),
        why: "test".into(),
        stopped: "the time limit was reached".into(),
    });
    let flow_w = |px: &tiny_skia::Pixmap| extent(&chart_pixels(px, bluish)).map_or(0, |(x, _)| x[1] - x[0]);
    for (axes, file) in [((Axis::Time, Axis::State(0)), "time.svg"), ((Axis::State(3), Axis::State(0)), "clock.svg")] {
        let (svg, px) = run.figure(plan, &block, axes, file);
        assert!(svg.contains("analysis stopped (step 2)"));
        let Some((mx, _)) = extent(&chart_pixels(&px, magenta)) else {
            panic!("{file}: the stopped cell is invisible")
        };
        // One step of six: a sixth of the flowpipe's width, at least half of it.
        assert!(f64::from(mx[1] - mx[0]) >= f64::from(flow_w(&px)) / 12.0, "{file}: {mx:?}");
    }
}

/// A set valid from an update on, and a `during` window, are drawn over their times only.
#[test]
fn phases_and_windows_are_clipped_in_time() {
    let run = SetsRun::new("clipped");
    let (plan, block) = run.block("Push on Phased");
    let (_, px) = run.figure(plan, &block, (Axis::Time, Axis::State(0)), "phased.svg");
    let (fx, _) = extent(&chart_pixels(&px, bluish)).unwrap();
    let Some((rx, _)) = extent(&chart_pixels(&px, reddish)) else { panic!("the set from 1 s on is missing") };
    // The flowpipe spans 0 to 3 s: the set starts a third of the way.
    let third = fx[0] + (fx[1] - fx[0]) / 3;
    assert!(rx[0] + 3 >= third, "the set starts at column {} before 1 s (column {third})", rx[0]);
    let (plan, block) = run.block("Push on Windowed");
    let (svg, px) = run.figure(plan, &block, (Axis::State(3), Axis::State(0)), "windowed.svg");
    let (fx, _) = extent(&chart_pixels(&px, bluish)).unwrap();
    let Some((rx, _)) = extent(&chart_pixels(&px, reddish)) else { panic!("the windowed set is missing") };
    let col = |s: f64| f64::from(fx[0]) + s / 3.0 * f64::from(fx[1] - fx[0]);
    assert!(f64::from(rx[0]) >= col(0.5) - 3.0 && f64::from(rx[1]) <= col(1.0) + 3.0, "{rx:?} not in [0.5, 1] s");
    assert!(texts(&svg).join(" ").contains("unsafe late during [0.5, 1.0] s"));
}

/// Sets with no constraint on the axes are named in the legend, not drawn over the plot.
#[test]
fn a_set_off_the_axes_does_not_flood_the_figure() {
    let run = SetsRun::new("off-axes");
    let (plan, block) = run.block("Push on Elsewhere");
    let (svg, px) = run.figure(plan, &block, (Axis::Time, Axis::State(0)), "elsewhere.svg");
    let red = chart_pixels(&px, reddish);
    assert!(red.len() < 50, "{} red pixels", red.len());
    let legend = texts(&svg).join(" ");
    assert!(legend.contains("unsafe far during [0.5, 1.0] s (not on these axes)"), "{legend}");
    assert!(legend.contains("avoided by window w (not on these axes)"), "{legend}");
}

/// Two planners with the modes `left` and `right` declared in opposite orders: each mode
/// has one colour in both figures (they render alike).
#[test]
fn a_mode_has_one_colour_in_every_figure() {
    let run = SetsRun::new("mode-colours");
    let orders: Vec<Vec<String>> =
        run.report.results.iter().filter(|b| b.scenario == "Apart").map(|b| b.modes.clone()).collect();
    assert_eq!(orders, [["left", "right"], ["right", "left"]], "the planners' orders differ");
    let mut counts = Vec::new();
    for name in ["LeftFirst on Apart", "RightFirst on Apart"] {
        let (plan, block) = run.block(name);
        let (svg, px) = run.figure(plan, &block, (Axis::Time, Axis::State(0)), &format!("{}.svg", block.planner));
        let (blue, orange) = (boxes_of(&svg, FIRST_MODE).len(), boxes_of(&svg, SECOND_MODE).len());
        let orange_px = chart_pixels(&px, |r, g, b| r > b + 60 && g > b + 20 && r > g).len();
        counts.push((blue, orange, chart_pixels(&px, bluish).len(), orange_px));
    }
    assert_eq!(counts[0], counts[1], "blue, orange boxes and pixels of each figure");
}

/// Legend labels are wrapped to the panel, never cut.
#[test]
fn legend_labels_are_whole() {
    let run = SetsRun::new("legend");
    let (plan, block) = run.block("Push on Phased");
    let (svg, _) = run.figure(plan, &block, (Axis::Time, Axis::State(0)), "legend.svg");
    let all = texts(&svg);
    assert!(!all.iter().any(|t| t.ends_with('…')), "{all:?}");
    let joined = all.join(" ");
    assert!(joined.contains("unsafe hot from 1.0 s after the start"), "{all:?}");
    // Too long for one line of the 300-pixel panel at 17 pixels: wrapped.
    assert!(!all.iter().any(|t| t.contains("unsafe hot from 1.0 s after the start")), "{all:?}");
}
