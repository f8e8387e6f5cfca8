//! The figure of one verify block (`hnnc verify --plot DIR`, `docs/report.md`, "Plots"):
//! the flowpipe boxes projected on two axes, coloured by the mode in force at their step,
//! sampled trajectories, unsafe sets, goals, reach targets and window ranges, as SVG text;
//! with `--panels modes`, one panel per mode side by side. Pure: no files, no sampling
//! here. The sets and the plot range are in `plot/frame.rs`, the sampling-density figure
//! of `hnnc simulate --plot` in `plot/density.rs`.
//!
//! Text needs no font files: plotters is built without its `ttf`/`ab_glyph` features, so
//! text extents are estimated from the character count and the SVG carries `<text>`
//! elements that the viewer lays out.

pub mod density;
mod frame;
mod phase;

use super::BlockReport;
use crate::plan::ReachPlan;
use crate::sim::Sampled;
use frame::{Chart, Frame, Key, Legend, Span, UNSAFE, inside, size, span_of, tick, value_at};
use plotters::prelude::*;

/// Figure size in pixels: the chart (or each panel), then the legend panel on its right.
const CHART_W: u32 = 760;
const PANEL_W: u32 = 560;
const LEGEND_W: u32 = 300;
const HEIGHT: u32 = 560;

/// One axis of the figure: time in seconds or a state (index into `plan.system.states`;
/// index `states + j` is parameter `j`, read from the boxes' and samples' parameters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    Time,
    State(usize),
}

/// The two axes `--axes X,Y` names (`t` is time unless a state is named `t`; a parameter
/// name is that parameter); the default is time horizontally and the first state
/// vertically. The error lists the states and parameters.
pub fn parse_axes(plan: &ReachPlan, text: Option<&str>) -> Result<(Axis, Axis), String> {
    let states: Vec<&str> = plan
        .system
        .states
        .iter()
        .map(|s| s.name.as_str())
        .chain(plan.system.params.iter().map(|p| p.name.as_str()))
        .collect();
    let time = states.iter().position(|s| *s == "t").map_or(Axis::Time, Axis::State);
    let Some(text) = text else {
        return Ok((time, if states.is_empty() { Axis::Time } else { Axis::State(0) }));
    };
    let one = |name: &str| -> Result<Axis, String> {
        let name = name.trim();
        if let Some(i) = states.iter().position(|s| *s == name) {
            Ok(Axis::State(i))
        } else if name == "t" {
            Ok(Axis::Time)
        } else {
            let list: Vec<String> = states.iter().map(|s| format!("`{s}`")).collect();
            let time = if states.contains(&"t") { "" } else { " (or `t` for time)" };
            let what = if plan.system.params.is_empty() { "the states are" } else { "the states and parameters are" };
            Err(format!("--axes: `{name}` is not a state of `{}`; {what} {}{time}", plan.system.name, list.join(", ")))
        }
    };
    let parts: Vec<&str> = text.split(',').collect();
    match parts.as_slice() {
        [x, y] => Ok((one(x)?, one(y)?)),
        _ => Err(format!("--axes takes two names separated by a comma (like `t,x`), got `{text}`")),
    }
}

/// A box over the states followed by its parameters' ranges (the axes' indexing).
fn boxed(states: &[[f64; 2]], params: &[[f64; 2]]) -> Vec<[f64; 2]> {
    states.iter().chain(params).copied().collect()
}

/// The axis title: the state's (or parameter's) name and unit, or `time (s)`.
fn axis_title(plan: &ReachPlan, a: Axis) -> String {
    match a {
        Axis::Time => "time (s)".into(),
        Axis::State(i) => {
            let ns = plan.system.states.len();
            let named = match plan.system.states.get(i) {
                Some(s) => Some((&s.name, &s.unit)),
                None => plan.system.params.get(i - ns).map(|p| (&p.name, &p.unit)),
            };
            match named {
                Some((n, Some(u))) if !u.is_empty() => format!("{n} ({u})"),
                Some((n, _)) => n.clone(),
                None => format!("state {i}"),
            }
        }
    }
}

/// The half-plane `a x + b y <= c` (x horizontal, y vertical).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

/// Clips a convex polygon by a half-plane (Sutherland-Hodgman); the result may be empty.
pub fn clip(poly: &[(f64, f64)], h: HalfPlane) -> Vec<(f64, f64)> {
    let val = |p: (f64, f64)| h.a * p.0 + h.b * p.1 - h.c;
    let mut out = Vec::with_capacity(poly.len() + 1);
    for (k, &p) in poly.iter().enumerate() {
        let q = poly[(k + 1) % poly.len()];
        let (vp, vq) = (val(p), val(q));
        if vp <= 0.0 {
            out.push(p);
        }
        if (vp < 0.0 && vq > 0.0) || (vp > 0.0 && vq < 0.0) {
            let s = vp / (vp - vq);
            out.push((p.0 + s * (q.0 - p.0), p.1 + s * (q.1 - p.1)));
        }
    }
    if out.iter().all(|p| p.0.is_finite() && p.1.is_finite()) { out } else { Vec::new() }
}

/// The rectangle clipped by every half-plane.
pub fn clip_rect(x: [f64; 2], y: [f64; 2], planes: &[HalfPlane]) -> Vec<(f64, f64)> {
    let mut poly = vec![(x[0], y[0]), (x[1], y[0]), (x[1], y[1]), (x[0], y[1])];
    for h in planes {
        if poly.is_empty() {
            break;
        }
        poly = clip(&poly, *h);
    }
    poly
}

/// Colours of the flowpipe, by mode (the paper's blue first).
const PALETTE: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
];
const STOPPED: RGBColor = RGBColor(200, 0, 200);

/// One colour per mode name: the name's place among the mode names sorted (the spec's
/// when the caller knows them, else the planner's), so that every figure of the same
/// modes colours them alike, whatever order a planner declares them in.
struct ModeColours(Vec<String>);

impl ModeColours {
    fn new<'a>(names: impl IntoIterator<Item = &'a String>) -> ModeColours {
        let mut v: Vec<String> = names.into_iter().cloned().collect();
        v.sort();
        v.dedup();
        ModeColours(v)
    }

    /// The colour of a mode's boxes (`None`: a single planner, blue).
    fn of(&self, name: Option<&str>) -> RGBColor {
        let k = name.and_then(|n| self.0.binary_search_by(|x| x.as_str().cmp(n)).ok()).unwrap_or(0);
        PALETTE[k % PALETTE.len()]
    }
}

/// The stopped cell's range on axis `a`. On an axis that reads time it spans the control
/// step where the analysis stopped: the report's `t` is that step's start, a point, and
/// a clock state in the cell reads the start of the cell's run, both of zero width.
fn stopped_span(plan: &ReachPlan, a: Axis, u: &super::UnknownReport) -> Option<[f64; 2]> {
    let Some(off) = phase::clock_offset(plan, a) else {
        return span_of(a, u.t, &boxed(&u.cell, &u.params));
    };
    let p = plan.controller.period.hi;
    let start = u.step as f64 * p;
    // A failure at the horizon (a reach target there) is at the end of the last step.
    let (lo, hi) =
        if u.step >= plan.setup.horizon_steps && u.step > 0 { (start - p, start) } else { (start, start + p) };
    let r = [lo.min(u.t[0]) + off, hi.max(u.t[1]) + off];
    r.iter().all(|v| v.is_finite()).then_some(r)
}

/// How `--panels` lays out the verify figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Panels {
    /// One chart with every box.
    #[default]
    None,
    /// One chart per mode of the planner, side by side (one chart for a single planner).
    Modes,
}

/// A sampled trajectory on the axes: its points (`None` where not finite), the mode of the
/// step from each point to the next (empty for a single planner), whether it violated.
struct Run {
    points: Vec<Option<(f64, f64)>>,
    modes: Vec<usize>,
    violated: bool,
}

impl Run {
    /// The polylines of the steps in mode `only` (all of it for `None`).
    fn pieces(&self, only: Option<usize>) -> Vec<Vec<(f64, f64)>> {
        // A mode's piece needs a step; the whole run may be a single point.
        let keep = |c: &[(f64, f64)]| c.len() >= 2 || (only.is_none() && !c.is_empty());
        let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut cur: Vec<(f64, f64)> = Vec::new();
        for (k, p) in self.points.iter().enumerate() {
            if let Some(p) = p {
                cur.push(*p);
            }
            // The step from point k on is in the mode (or a gap ends the piece).
            let next_in = only.is_none_or(|m| self.modes.get(k) == Some(&m));
            if p.is_none() || !next_in {
                let piece = std::mem::take(&mut cur);
                if keep(&piece) {
                    out.push(piece);
                }
            }
        }
        if keep(&cur) {
            out.push(cur);
        }
        out
    }
}

/// The SVG figure of one block: `trajectories` are sampled runs (their records hold the
/// times and states at control steps). Errors only when plotters fails to draw.
pub fn svg(
    plan: &ReachPlan,
    block: &BlockReport,
    trajectories: &[Sampled],
    axes: (Axis, Axis),
) -> Result<String, String> {
    svg_with(plan, block, trajectories, axes, Panels::None)
}

/// The figure of one block, laid out as `panels` says.
pub fn svg_with(
    plan: &ReachPlan,
    block: &BlockReport,
    trajectories: &[Sampled],
    axes: (Axis, Axis),
    panels: Panels,
) -> Result<String, String> {
    svg_in_spec(plan, block, trajectories, axes, panels, &[])
}

/// The figure of one block, its mode colours taken from `spec_modes`, the mode names of
/// every planner of the spec (with the block's own): then a mode has one colour in every
/// figure of the spec, even among planners whose sets of modes differ.
pub fn svg_in_spec(
    plan: &ReachPlan,
    block: &BlockReport,
    trajectories: &[Sampled],
    axes: (Axis, Axis),
    panels: Panels,
    spec_modes: &[String],
) -> Result<String, String> {
    let (ax, ay) = axes;
    let (ns, np) = (plan.system.states.len(), plan.system.params.len());
    // A state followed by the trajectory's parameters, so parameter axes read them too.
    let point = |t: f64, s: &[f64], p: &[f64]| {
        let x: Vec<f64> = s.iter().take(ns).chain(p).copied().collect();
        Some((value_at(ax, t, &x)?, value_at(ay, t, &x)?))
    };
    let paths = |times: &[f64], states: &[Vec<f64>], p: &[f64]| -> Vec<(f64, f64)> {
        times.iter().zip(states).filter_map(|(t, s)| point(*t, s, p)).collect()
    };
    let mut runs: Vec<Run> = trajectories
        .iter()
        .map(|s| {
            let p = s.start.get(ns..ns + np).unwrap_or(&[]);
            let mut points: Vec<Option<(f64, f64)>> =
                s.record.times.iter().zip(&s.record.states).map(|(t, x)| point(*t, x, p)).collect();
            if let Some(v) = &s.violation
                && s.record.times.last().is_none_or(|t| *t < v.at)
                && let Some(p) = point(v.at, &v.state, p)
            {
                points.push(Some(p));
            }
            Run { points, modes: s.record.modes.clone(), violated: s.violation.is_some() }
        })
        .collect();
    runs.retain(|r| r.points.iter().any(Option::is_some));
    let cex: Option<Vec<(f64, f64)>> = block.counterexample.as_ref().map(|c| paths(&c.times, &c.states, &c.params));

    // The data range: flowpipe, trajectories, counterexample, the stopped cell (the frame
    // adds the initial set and the horizon).
    let mut sx = Span(None);
    let mut sy = Span(None);
    for e in &block.flowpipe {
        for (s, a) in [(&mut sx, ax), (&mut sy, ay)] {
            if let Some(r) = span_of(a, e.t, &boxed(&e.bounds, &e.params)) {
                s.add_range(r);
            }
        }
    }
    for (x, y) in runs.iter().flat_map(|r| r.points.iter().flatten()).chain(cex.iter().flatten()) {
        sx.add(*x);
        sy.add(*y);
    }
    if let Some(u) = &block.unknown {
        for (s, a) in [(&mut sx, ax), (&mut sy, ay)] {
            if let Some(r) = stopped_span(plan, a, u) {
                s.add_range(r);
            }
        }
    }
    let certified = block.window.as_deref().map(|w| (w, block.windows.as_slice()));
    let frame = Frame::new(plan, axes, sx, sy, certified);
    let colours = ModeColours::new(spec_modes.iter().chain(&block.modes));
    let fig = Figure { plan, block, frame: &frame, runs: &runs, cex: cex.as_deref(), colours };

    let title = format!("{} on {}: {}", block.planner, block.scenario, super::answer_text(plan, block));
    let shown: Vec<usize> = match panels {
        Panels::Modes => (0..block.modes.len()).collect(),
        Panels::None => Vec::new(),
    };
    let width = if shown.is_empty() { CHART_W } else { PANEL_W * shown.len() as u32 };
    let mut legend = Legend::default();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (width + LEGEND_W, HEIGHT)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (left, right) = root.split_horizontally(width);
        if shown.is_empty() {
            let mut chart = frame.chart(plan, &left, &title, 26)?;
            fig.draw(&mut chart, None, &mut legend)?;
        } else {
            let inner = left.titled(&title, ("sans-serif", 26)).map_err(|e| err(&e))?;
            for (area, m) in inner.split_evenly((1, shown.len())).iter().zip(&shown) {
                let name = block.modes.get(*m).map_or("?", String::as_str);
                let has = block.flowpipe.iter().any(|e| fig.mode_of(&e.branch) == Some(*m));
                let caption = format!("mode {name}{}", if has { "" } else { " (no reachable set)" });
                let mut chart = frame.chart(plan, area, &caption, 20)?;
                fig.draw(&mut chart, Some(*m), &mut legend)?;
            }
        }
        legend.draw(&right)?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(text)
}

/// What the verify figure draws on each chart.
struct Figure<'a> {
    plan: &'a ReachPlan,
    block: &'a BlockReport,
    frame: &'a Frame,
    runs: &'a [Run],
    cex: Option<&'a [(f64, f64)]>,
    colours: ModeColours,
}

impl Figure<'_> {
    /// The mode in force at a flowpipe entry's step: the last of its branch (the engine
    /// keys each box by the branch as it was at its step).
    fn mode_of(&self, branch: &[String]) -> Option<usize> {
        branch.last().and_then(|m| self.block.modes.iter().position(|x| x == m))
    }

    /// One chart: every box for `only == None`, else the boxes and trajectory steps of
    /// that mode; the sets and the counterexample on every chart.
    fn draw(&self, chart: &mut Chart<'_, '_>, only: Option<usize>, legend: &mut Legend) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        let (block, plot) = (self.block, self.frame.plot);
        let (ax, ay) = self.frame.axes;
        self.frame.draw_under(chart, legend)?;
        // Flowpipe boxes, one colour per mode, modes in the planner's order (on a panel,
        // its mode's boxes, with every mode in the legend).
        let mut modes: Vec<Option<usize>> = block.flowpipe.iter().map(|e| self.mode_of(&e.branch)).collect();
        modes.sort();
        modes.dedup();
        for mode in modes {
            let name = mode.and_then(|m| block.modes.get(m));
            let c = self.colours.of(name.map(String::as_str));
            let shown = if only.is_some() && mode != only { None } else { Some(mode) };
            for e in block.flowpipe.iter().filter(|e| Some(self.mode_of(&e.branch)) == shown) {
                let b = boxed(&e.bounds, &e.params);
                let (Some(x), Some(y)) = (span_of(ax, e.t, &b), span_of(ay, e.t, &b)) else {
                    continue;
                };
                let (Some(x), Some(y)) = (inside(x, plot.x), inside(y, plot.y)) else {
                    continue;
                };
                chart
                    .draw_series([Rectangle::new([(x[0], y[0]), (x[1], y[1])], c.mix(0.22).filled())])
                    .map_err(|e| err(&e))?;
            }
            let label = match name {
                Some(name) => format!("reachable set, mode {name}"),
                None => "reachable set".to_string(),
            };
            legend.add(label, Key::Fill(c.mix(0.45)));
        }
        // Where the analysis stopped (on the panel of its branch's mode).
        if let Some(u) = &block.unknown
            && (only.is_none() || u.branch.is_empty() || self.mode_of(&u.branch) == only)
            && let (Some(x), Some(y)) = (stopped_span(self.plan, ax, u), stopped_span(self.plan, ay, u))
            && let (Some(x), Some(y)) = (inside(x, plot.x), inside(y, plot.y))
        {
            chart
                .draw_series([Rectangle::new([(x[0], y[0]), (x[1], y[1])], STOPPED.stroke_width(2))])
                .map_err(|e| err(&e))?;
            legend.add(format!("analysis stopped (step {})", u.step), Key::Outline(STOPPED));
        }
        self.frame.draw_goals(chart, legend)?;
        // Sampled trajectories on top (on a mode's panel, their steps in that mode).
        let ok = BLACK.mix(0.55);
        let bad = RGBColor(150, 0, 0).mix(0.8);
        for r in self.runs {
            let c = if r.violated { bad } else { ok };
            for p in r.pieces(only) {
                chart.draw_series([PathElement::new(p, c.stroke_width(1))]).map_err(|e| err(&e))?;
            }
        }
        let (nv, n) = (self.runs.iter().filter(|r| r.violated).count(), self.runs.len());
        if n > nv {
            legend.add(format!("{} sampled trajectories", n - nv), Key::Line(ok, 1));
        }
        if nv > 0 {
            let what = if nv == 1 { "violating sample" } else { "violating samples" };
            legend.add(format!("{nv} {what}"), Key::Line(bad, 1));
        }
        if let (Some(p), Some(c)) = (self.cex, &block.counterexample)
            && let Some(last) = p.last()
        {
            chart.draw_series([PathElement::new(p.to_vec(), UNSAFE.stroke_width(3))]).map_err(|e| err(&e))?;
            chart.draw_series([Circle::new(*last, 5, UNSAFE.filled())]).map_err(|e| err(&e))?;
            legend.add(
                format!("counterexample: {} at {} s", c.unsafe_set, tick(c.at, size([0.0, c.at]))),
                Key::Line(UNSAFE.mix(1.0), 3),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(p: &[(f64, f64)]) -> f64 {
        let n = p.len();
        (0..n).map(|k| p[k].0 * p[(k + 1) % n].1 - p[(k + 1) % n].0 * p[k].1).sum::<f64>() / 2.0
    }

    #[test]
    fn clipping_a_rectangle_by_half_planes() {
        // The square [0, 4]^2 with x + y <= 4: the lower-left triangle, area 8.
        let tri = clip_rect([0.0, 4.0], [0.0, 4.0], &[HalfPlane { a: 1.0, b: 1.0, c: 4.0 }]);
        assert_eq!(tri.len(), 3);
        assert!((area(&tri) - 8.0).abs() < 1e-12, "{tri:?}");
        // A band -1 <= y <= 1 of [-2, 2]^2: a rectangle of area 8.
        let band = clip_rect(
            [-2.0, 2.0],
            [-2.0, 2.0],
            &[HalfPlane { a: 0.0, b: 1.0, c: 1.0 }, HalfPlane { a: 0.0, b: -1.0, c: 1.0 }],
        );
        assert_eq!(band.len(), 4);
        assert!((area(&band) - 8.0).abs() < 1e-12);
        assert!(band.iter().all(|p| p.1.abs() <= 1.0));
        // Disjoint: x >= 5 misses the square.
        assert!(clip_rect([0.0, 4.0], [0.0, 4.0], &[HalfPlane { a: -1.0, b: 0.0, c: -5.0 }]).is_empty());
        // The empty constant constraint 0 <= -1 removes everything; no planes keep it all.
        assert!(clip_rect([0.0, 1.0], [0.0, 1.0], &[HalfPlane { a: 0.0, b: 0.0, c: -1.0 }]).is_empty());
        assert_eq!(clip_rect([0.0, 1.0], [0.0, 1.0], &[]).len(), 4);
        // The |p1 - p2| <= 1 parallelogram of the merging figure, in [0, 4]^2.
        let para = clip_rect(
            [0.0, 4.0],
            [0.0, 4.0],
            &[HalfPlane { a: 1.0, b: -1.0, c: 1.0 }, HalfPlane { a: -1.0, b: 1.0, c: 1.0 }],
        );
        assert!((area(&para) - (16.0 - 9.0)).abs() < 1e-12, "{para:?}");
    }

    #[test]
    fn a_run_splits_into_the_steps_of_one_mode() {
        let p = |v: f64| Some((v, v));
        // Steps 0 and 1 in mode 0, step 2 in mode 1, step 3 in mode 0; five points.
        let r = Run { points: vec![p(0.0), p(1.0), p(2.0), p(3.0), p(4.0)], modes: vec![0, 0, 1, 0], violated: false };
        let xs = |pieces: Vec<Vec<(f64, f64)>>| -> Vec<Vec<f64>> {
            pieces.into_iter().map(|q| q.into_iter().map(|v| v.0).collect()).collect()
        };
        assert_eq!(xs(r.pieces(None)), vec![vec![0.0, 1.0, 2.0, 3.0, 4.0]]);
        assert_eq!(xs(r.pieces(Some(0))), vec![vec![0.0, 1.0, 2.0], vec![3.0, 4.0]]);
        assert_eq!(xs(r.pieces(Some(1))), vec![vec![2.0, 3.0]]);
        assert!(r.pieces(Some(2)).is_empty());
        // A point that is not finite breaks the line.
        let gap = Run { points: vec![p(0.0), p(1.0), None, p(3.0), p(4.0)], modes: vec![], violated: false };
        assert_eq!(xs(gap.pieces(None)), vec![vec![0.0, 1.0], vec![3.0, 4.0]]);
    }
}
