//! The figure of one verify block (`hnnc verify --plot DIR`, `docs/report.md`, "Plots"):
//! the flowpipe boxes projected on two axes, sampled trajectories, unsafe sets, goals,
//! reach targets and window ranges, as SVG text. Pure: no files, no sampling here.
//!
//! Text needs no font files: plotters is built without its `ttf`/`ab_glyph` features, so
//! text extents are estimated from the character count and the SVG carries `<text>`
//! elements that the viewer lays out.

use super::BlockReport;
use crate::plan::{ReachPlan, SetPlan};
use crate::sim::Sampled;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Figure size in pixels: the chart, then the legend panel on its right.
const CHART_W: u32 = 760;
const LEGEND_W: u32 = 300;
const HEIGHT: u32 = 560;
/// Legend labels longer than this are cut (the panel has a fixed width).
const LABEL_CHARS: usize = 32;

/// One axis of the figure: time in seconds or a state (index into `plan.system.states`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    Time,
    State(usize),
}

/// The two axes `--axes X,Y` names (`t` is time unless a state is named `t`); the default
/// is time horizontally and the first state vertically. The error lists the states.
pub fn parse_axes(plan: &ReachPlan, text: Option<&str>) -> Result<(Axis, Axis), String> {
    let states: Vec<&str> = plan.system.states.iter().map(|s| s.name.as_str()).collect();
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
            Err(format!(
                "--axes: `{name}` is not a state of `{}`; the states are {}{time}",
                plan.system.name,
                list.join(", ")
            ))
        }
    };
    let parts: Vec<&str> = text.split(',').collect();
    match parts.as_slice() {
        [x, y] => Ok((one(x)?, one(y)?)),
        _ => Err(format!("--axes takes two names separated by a comma (like `t,x`), got `{text}`")),
    }
}

/// The axis title: the state's name and unit, or `time (s)`.
fn axis_title(plan: &ReachPlan, a: Axis) -> String {
    match a {
        Axis::Time => "time (s)".into(),
        Axis::State(i) => match plan.system.states.get(i) {
            Some(s) => match &s.unit {
                Some(u) if !u.is_empty() => format!("{} ({u})", s.name),
                _ => s.name.clone(),
            },
            None => format!("state {i}"),
        },
    }
}

/// An axis-aligned rectangle in data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x: [f64; 2],
    y: [f64; 2],
}

/// A running range of finite values.
#[derive(Debug, Clone, Copy)]
struct Span(Option<[f64; 2]>);

impl Span {
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.0 = Some(match self.0 {
                Some([lo, hi]) => [lo.min(v), hi.max(v)],
                None => [v, v],
            });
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

/// The constraints of `set` that involve only the axes, as half-planes, and whether some
/// constraint was dropped (it involves another state). Interval coefficients are read at
/// their midpoints; the bound is its upper end for unsafe sets (`outer`), lower end else.
/// States whose value is known (`known[i]`) are substituted into the bound.
fn half_planes(set: &SetPlan, ax: (Axis, Axis), outer: bool, known: &[Option<f64>]) -> (Vec<HalfPlane>, bool) {
    let mut planes = Vec::new();
    let mut dropped = false;
    for c in &set.constraints {
        let (mut a, mut b, mut other) = (0.0, 0.0, false);
        let mut shift = 0.0;
        for (i, k) in c.coeffs.iter().enumerate() {
            if k.lo == 0.0 && k.hi == 0.0 {
                continue;
            }
            let mid = 0.5 * k.lo + 0.5 * k.hi;
            if ax.0 == Axis::State(i) {
                a += mid;
            } else if ax.1 == Axis::State(i) {
                b += mid;
            } else if let Some(Some(v)) = known.get(i) {
                shift += mid * v;
            } else {
                other = true;
            }
        }
        let bound = if outer { c.bound.hi } else { c.bound.lo } - shift;
        if other || !(a.is_finite() && b.is_finite()) || bound.is_nan() {
            dropped = true;
        } else if a == 0.0 && b == 0.0 {
            // A constant constraint: it holds everywhere or nowhere.
            if 0.0 > bound {
                planes.push(HalfPlane { a: 0.0, b: 0.0, c: -1.0 });
            }
        } else {
            planes.push(HalfPlane { a, b, c: bound });
        }
    }
    (planes, dropped)
}

/// The phases of the scenario's piecewise-constant states: a state with `der = 0`, a point
/// initial value and only constant updates has a known value between updates. Returns,
/// per phase, its first control step and the known value of every state (`None` for the
/// others); one phase when nothing changes.
fn phases(plan: &ReachPlan) -> Vec<(usize, Vec<Option<f64>>)> {
    use crate::check::model::Expr;
    let n = plan.system.states.len();
    let point = |e: &Expr| e.as_const().filter(|b| b.lo == b.hi).map(|b| b.lo);
    let mut known: Vec<Option<f64>> = (0..n)
        .map(|i| {
            let still = plan.system.flow.get(i).and_then(point) == Some(0.0);
            let init = plan.setup.initial.get(i).map(|r| r.outer()).filter(|b| b.lo == b.hi).map(|b| b.lo);
            let constant_updates =
                plan.setup.updates.iter().flat_map(|u| &u.assign).all(|a| a.state != i || point(&a.value).is_some());
            if still && constant_updates { init } else { None }
        })
        .collect();
    let mut out = vec![(0, known.clone())];
    let mut updates: Vec<&crate::plan::UpdatePlan> = plan.setup.updates.iter().collect();
    updates.sort_by_key(|u| u.step);
    for u in updates {
        let mut changed = false;
        for a in &u.assign {
            if let (Some(slot @ Some(_)), Some(v)) = (known.get_mut(a.state), point(&a.value)) {
                changed |= *slot != Some(v);
                *slot = Some(v);
            }
        }
        if changed {
            match out.last_mut() {
                Some(last) if last.0 == u.step => last.1 = known.clone(),
                _ => out.push((u.step, known.clone())),
            }
        }
    }
    out
}

/// Extends `plot` (one axis) so that the set's extent `q` inside the search range `e` is
/// visible: ends inside `e` are included, a set running off `e` shows at least `band`.
fn extend_for(plot: &mut [f64; 2], q: [f64; 2], e: [f64; 2], band: f64) {
    if q[0].is_nan() || q[1].is_nan() || q[0] > q[1] {
        return;
    }
    let lo_in = q[0] > e[0];
    let hi_in = q[1] < e[1];
    let inc = |plot: &mut [f64; 2], v: f64| {
        if v.is_finite() {
            plot[0] = plot[0].min(v);
            plot[1] = plot[1].max(v);
        }
    };
    match (lo_in, hi_in) {
        (true, true) => {
            inc(plot, q[0]);
            inc(plot, q[1]);
        }
        (true, false) => {
            inc(plot, q[0]);
            if plot[1] < q[0] + band {
                inc(plot, (q[0] + band).min(q[1]));
            }
        }
        (false, true) => {
            inc(plot, q[1]);
            if plot[0] > q[1] - band {
                inc(plot, (q[1] - band).max(q[0]));
            }
        }
        (false, false) => {}
    }
}

/// Makes a range finite and of positive width, with a margin.
fn finish_range(r: [f64; 2]) -> [f64; 2] {
    const CAP: f64 = 1e15;
    let lo = r[0].clamp(-CAP, CAP);
    let hi = r[1].clamp(-CAP, CAP).max(lo);
    let scale = lo.abs().max(hi.abs()).max(1e-6);
    let w = hi - lo;
    if w <= scale * 1e-9 {
        let pad = if scale > 1e-6 { scale * 0.05 } else { 1.0 };
        return [lo - pad, hi + pad];
    }
    [lo - 0.05 * w, hi + 0.05 * w]
}

/// Tick-label text with as many decimals as the axis width needs.
fn tick(v: f64, width: f64) -> String {
    let mut d = 0usize;
    let mut w = width;
    while w < 10.0 && d < 12 && w > 0.0 {
        w *= 10.0;
        d += 1;
    }
    let s = format!("{v:.d$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { "0".into() } else { s }
}

fn short(label: &str) -> String {
    if label.chars().count() <= LABEL_CHARS {
        label.to_string()
    } else {
        label.chars().take(LABEL_CHARS - 1).collect::<String>() + "…"
    }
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
const UNSAFE: RGBColor = RGBColor(214, 39, 40);
const GOAL: RGBColor = RGBColor(44, 160, 44);
const WINDOW: RGBColor = RGBColor(230, 171, 2);
const STOPPED: RGBColor = RGBColor(200, 0, 200);

/// What a legend entry shows next to its label.
enum Key {
    Fill(RGBAColor),
    Outline(RGBColor),
    Line(RGBAColor, u32),
}

/// The SVG figure of one block: `trajectories` are sampled runs (their records hold the
/// times and states at control steps). Errors only when plotters fails to draw.
pub fn svg(
    plan: &ReachPlan,
    block: &BlockReport,
    trajectories: &[Sampled],
    axes: (Axis, Axis),
) -> Result<String, String> {
    let (ax, ay) = axes;
    let at = |a: Axis, t: f64, s: &[f64]| -> Option<f64> {
        let v = match a {
            Axis::Time => t,
            Axis::State(i) => *s.get(i)?,
        };
        v.is_finite().then_some(v)
    };
    let span_of = |a: Axis, t: [f64; 2], b: &[[f64; 2]]| -> Option<[f64; 2]> {
        match a {
            Axis::Time => Some(t),
            Axis::State(i) => b.get(i).copied(),
        }
    };
    let paths = |times: &[f64], states: &[Vec<f64>]| -> Vec<(f64, f64)> {
        times.iter().zip(states).filter_map(|(t, s)| Some((at(ax, *t, s)?, at(ay, *t, s)?))).collect()
    };
    let mut runs: Vec<(Vec<(f64, f64)>, bool)> = trajectories
        .iter()
        .map(|s| {
            let mut p = paths(&s.record.times, &s.record.states);
            if let Some(v) = &s.violation
                && s.record.times.last().is_none_or(|t| *t < v.at)
                && let (Some(x), Some(y)) = (at(ax, v.at, &v.state), at(ay, v.at, &v.state))
            {
                p.push((x, y));
            }
            (p, s.violation.is_some())
        })
        .collect();
    runs.retain(|(p, _)| !p.is_empty());
    let cex: Option<Vec<(f64, f64)>> = block.counterexample.as_ref().map(|c| paths(&c.times, &c.states));

    // The data range: flowpipe, trajectories, counterexample, the stopped cell, the
    // initial set and (on a time axis) the horizon.
    let mut sx = Span(None);
    let mut sy = Span(None);
    for e in &block.flowpipe {
        for (s, a) in [(&mut sx, ax), (&mut sy, ay)] {
            if let Some(r) = span_of(a, e.t, &e.bounds) {
                s.add(r[0]);
                s.add(r[1]);
            }
        }
    }
    for (x, y) in runs.iter().flat_map(|(p, _)| p).chain(cex.iter().flatten()) {
        sx.add(*x);
        sy.add(*y);
    }
    if let Some(u) = &block.unknown {
        for (s, a) in [(&mut sx, ax), (&mut sy, ay)] {
            if let Some(r) = span_of(a, u.t, &u.cell) {
                s.add(r[0]);
                s.add(r[1]);
            }
        }
    }
    let initial: Vec<[f64; 2]> = plan.setup.initial.iter().map(|r| [r.lo.lo, r.hi.hi]).collect();
    let horizon = plan.setup.horizon_steps as f64 * plan.controller.period.hi;
    for (s, a) in [(&mut sx, ax), (&mut sy, ay)] {
        if let Some(r) = span_of(a, [0.0, 0.0], &initial) {
            s.add(r[0]);
            s.add(r[1]);
        }
        if a == Axis::Time {
            s.add(0.0);
            s.add(horizon);
        }
    }
    let data = Rect { x: sx.0.unwrap_or([0.0, 1.0]), y: sy.0.unwrap_or([0.0, 1.0]) };
    let size = |r: [f64; 2]| (r[1] - r[0]).max(r[0].abs().max(r[1].abs()) * 1e-3).max(1e-9);
    let (wx, wy) = (size(data.x), size(data.y));
    // Sets are searched for in the data range grown by its size on every side.
    let search = Rect { x: [data.x[0] - wx, data.x[1] + wx], y: [data.y[0] - wy, data.y[1] + wy] };

    struct Shape {
        label: String,
        poly: Vec<(f64, f64)>,
        planes: Vec<HalfPlane>,
        /// An earlier phase of a set that changes with the scenario's updates.
        dashed: bool,
    }
    let phases = phases(plan);
    let first_known = phases.first().map(|p| p.1.clone()).unwrap_or_default();
    let shape_with = |set: &SetPlan, outer: bool, what: &str, extra: &[HalfPlane], known: &[Option<f64>]| {
        let (mut planes, dropped) = half_planes(set, axes, outer, known);
        if planes.is_empty() && extra.is_empty() {
            return None;
        }
        planes.extend_from_slice(extra);
        let poly = clip_rect(search.x, search.y, &planes);
        let label = format!("{what} {}{}", set.name, if dropped { " (projected)" } else { "" });
        Some(Shape { label, poly, planes, dashed: false })
    };
    let shape = |set: &SetPlan, outer: bool, what: &str, extra: &[HalfPlane]| -> Option<Shape> {
        shape_with(set, outer, what, extra, &first_known)
    };
    // An unsafe set drawn once per phase in which it differs: earlier phases dashed, the
    // last one solid (as the paper draws its shrinking window).
    let unsafe_phases = |set: &SetPlan| -> Vec<Shape> {
        let mut shapes: Vec<Shape> = Vec::new();
        for (k, (step, known)) in phases.iter().enumerate() {
            let Some(mut sh) = shape_with(set, true, "unsafe", &[], known) else { continue };
            if shapes.last().is_some_and(|prev| prev.planes == sh.planes) {
                continue;
            }
            if phases.len() > 1 {
                let from = *step as f64 * plan.controller.period.hi;
                sh.label += &format!(" from {} s after the start", tick(from, size([0.0, from.max(1.0)])));
            }
            sh.dashed = k + 1 < phases.len();
            shapes.push(sh);
        }
        if let Some(last) = shapes.last_mut() {
            last.dashed = false;
        }
        shapes
    };
    let time_at = |t: f64| -> Vec<HalfPlane> {
        let mut v = Vec::new();
        if ax == Axis::Time {
            v.push(HalfPlane { a: 1.0, b: 0.0, c: t });
            v.push(HalfPlane { a: -1.0, b: 0.0, c: -t });
        }
        if ay == Axis::Time {
            v.push(HalfPlane { a: 0.0, b: 1.0, c: t });
            v.push(HalfPlane { a: 0.0, b: -1.0, c: -t });
        }
        v
    };
    let unsafe_shapes: Vec<Shape> = plan.setup.unsafe_sets.iter().flat_map(unsafe_phases).collect();
    let mut goal_shapes: Vec<Shape> = plan.setup.goals.iter().filter_map(|s| shape(s, false, "goal", &[])).collect();
    for r in &plan.setup.reach {
        let t = r.step as f64 * plan.controller.period.hi;
        if let Some(mut s) = shape(&r.set, false, "reach", &time_at(t)) {
            s.label += &format!(" at {} s", tick(t, size([0.0, t])));
            goal_shapes.push(s);
        }
    }
    // The sets windows avoid, inside the window's range (the paper's parallelogram).
    let mut avoid_shapes: Vec<Shape> = Vec::new();
    for w in &plan.setup.windows {
        let wr = w.range.outer();
        let mut range = Vec::new();
        for (axis, a, b) in [(ax, 1.0, 0.0), (ay, 0.0, 1.0)] {
            if axis == Axis::State(w.state) {
                range.push(HalfPlane { a, b, c: wr.hi });
                range.push(HalfPlane { a: -a, b: -b, c: -wr.lo });
                break;
            }
        }
        if let Some(mut s) = shape(&w.avoid, true, "avoided by window", &range) {
            s.label = s.label.replacen(&w.avoid.name, &w.name, 1);
            avoid_shapes.push(s);
        }
    }
    // Window ranges and certified safe windows, as bands across the other axis.
    let mut bands: Vec<(String, Axis, [f64; 2], RGBAColor)> = Vec::new();
    for w in &plan.setup.windows {
        let a = Axis::State(w.state);
        if a != ax && a != ay {
            continue;
        }
        let name = plan.system.states.get(w.state).map_or("?", |s| s.name.as_str());
        let wr = w.range.outer();
        bands.push((
            format!("window {}: {name} in [{}, {}]", w.name, wr.lo, wr.hi),
            a,
            [wr.lo, wr.hi],
            WINDOW.mix(0.12),
        ));
        if block.window.as_deref() == Some(w.name.as_str()) {
            for (k, s) in block.windows.iter().enumerate() {
                let label = if k == 0 { format!("safe windows of {}", w.name) } else { String::new() };
                bands.push((label, a, *s, GOAL.mix(0.18)));
            }
        }
    }

    // The plot range: the data, the sets near it, the window bands.
    let mut px = data.x;
    let mut py = data.y;
    for s in unsafe_shapes.iter().chain(&goal_shapes).chain(&avoid_shapes) {
        if s.poly.is_empty() {
            continue;
        }
        let mut qx = Span(None);
        let mut qy = Span(None);
        for (x, y) in &s.poly {
            qx.add(*x);
            qy.add(*y);
        }
        if let (Some(qx), Some(qy)) = (qx.0, qy.0) {
            extend_for(&mut px, qx, search.x, 0.15 * wx);
            extend_for(&mut py, qy, search.y, 0.15 * wy);
        }
    }
    for (_, a, r, _) in &bands {
        let (p, e, w) = if *a == ax { (&mut px, search.x, wx) } else { (&mut py, search.y, wy) };
        extend_for(p, [r[0].max(e[0]), r[1].min(e[1])], e, 0.15 * w);
    }
    let plot = Rect { x: finish_range(px), y: finish_range(py) };
    let inside = |r: [f64; 2], p: [f64; 2]| -> Option<[f64; 2]> {
        let lo = if r[0].is_nan() { p[0] } else { r[0].clamp(p[0], p[1]) };
        let hi = if r[1].is_nan() { p[1] } else { r[1].clamp(p[0], p[1]) };
        (lo <= hi).then_some([lo, hi])
    };

    let title = format!("{} on {}: {}", block.planner, block.scenario, super::answer_text(plan, block));
    let mut legend: Vec<(String, Key)> = Vec::new();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (CHART_W + LEGEND_W, HEIGHT)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (left, right) = root.split_horizontally(CHART_W);
        let mut chart = ChartBuilder::on(&left)
            .caption(&title, ("sans-serif", 26))
            .margin(12)
            .x_label_area_size(52)
            .y_label_area_size(76)
            .build_cartesian_2d(plot.x[0]..plot.x[1], plot.y[0]..plot.y[1])
            .map_err(|e| err(&e))?;
        let (tx, ty) = (plot.x[1] - plot.x[0], plot.y[1] - plot.y[0]);
        let fx = |v: &f64| tick(*v, tx);
        let fy = |v: &f64| tick(*v, ty);
        chart
            .configure_mesh()
            .x_desc(axis_title(plan, ax))
            .y_desc(axis_title(plan, ay))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 19))
            .light_line_style(RGBColor(242, 242, 242))
            .draw()
            .map_err(|e| err(&e))?;

        // Window bands under everything.
        for (label, a, r, colour) in &bands {
            let rect = if *a == ax {
                inside(*r, plot.x).map(|x| [(x[0], plot.y[0]), (x[1], plot.y[1])])
            } else {
                inside(*r, plot.y).map(|y| [(plot.x[0], y[0]), (plot.x[1], y[1])])
            };
            if let Some(rect) = rect {
                chart.draw_series([Rectangle::new(rect, colour.filled())]).map_err(|e| err(&e))?;
                if !label.is_empty() {
                    legend.push((label.clone(), Key::Fill(*colour)));
                }
            }
        }
        // Unsafe sets and the sets windows avoid, clipped to the plot rectangle.
        let reds = unsafe_shapes.iter().map(|s| (s, 0.25, 2)).chain(avoid_shapes.iter().map(|s| (s, 0.1, 1)));
        for (s, alpha, width) in reds {
            let poly = clip_rect(plot.x, plot.y, &s.planes);
            let alpha = if s.dashed { alpha * 0.3 } else { alpha };
            if poly.len() >= 3 {
                chart.draw_series([Polygon::new(poly.clone(), UNSAFE.mix(alpha).filled())]).map_err(|e| err(&e))?;
                let mut ring = poly.clone();
                ring.push(poly[0]);
                if s.dashed {
                    let dashes = plotters::element::DashedPathElement::new(ring, 6, 4, UNSAFE.stroke_width(width));
                    chart.draw_series([dashes]).map_err(|e| err(&e))?;
                } else {
                    chart.draw_series([PathElement::new(ring, UNSAFE.stroke_width(width))]).map_err(|e| err(&e))?;
                }
                legend.push((s.label.clone(), Key::Fill(UNSAFE.mix(alpha + 0.1))));
            } else {
                legend.push((format!("{} (outside the plot)", s.label), Key::Fill(UNSAFE.mix(alpha + 0.1))));
            }
        }
        // Flowpipe boxes, one colour per last mode.
        let colour_of = |branch: &[String]| -> RGBColor {
            let k = branch.last().and_then(|m| block.modes.iter().position(|x| x == m)).unwrap_or(0);
            PALETTE[k % PALETTE.len()]
        };
        let mut seen: Vec<String> = Vec::new();
        for e in &block.flowpipe {
            let (Some(x), Some(y)) = (span_of(ax, e.t, &e.bounds), span_of(ay, e.t, &e.bounds)) else {
                continue;
            };
            let (Some(x), Some(y)) = (inside(x, plot.x), inside(y, plot.y)) else {
                continue;
            };
            let c = colour_of(&e.branch);
            chart
                .draw_series([Rectangle::new([(x[0], y[0]), (x[1], y[1])], c.mix(0.22).filled())])
                .map_err(|e| err(&e))?;
            let key = e.branch.last().cloned().unwrap_or_default();
            if !seen.contains(&key) {
                let label =
                    if key.is_empty() { "reachable set".to_string() } else { format!("reachable set, mode {key}") };
                legend.push((label, Key::Fill(c.mix(0.45))));
                seen.push(key);
            }
        }
        // Where the analysis stopped.
        if let Some(u) = &block.unknown
            && let (Some(x), Some(y)) = (span_of(ax, u.t, &u.cell), span_of(ay, u.t, &u.cell))
            && let (Some(x), Some(y)) = (inside(x, plot.x), inside(y, plot.y))
        {
            chart
                .draw_series([Rectangle::new([(x[0], y[0]), (x[1], y[1])], STOPPED.stroke_width(2))])
                .map_err(|e| err(&e))?;
            legend.push((format!("analysis stopped (step {})", u.step), Key::Outline(STOPPED)));
        }
        // Goals and reach targets, outlined.
        for s in &goal_shapes {
            let poly = clip_rect(plot.x, plot.y, &s.planes);
            if poly.is_empty() {
                continue;
            }
            let mut ring = poly.clone();
            ring.push(poly[0]);
            chart.draw_series([PathElement::new(ring, GOAL.stroke_width(3))]).map_err(|e| err(&e))?;
            legend.push((s.label.clone(), Key::Outline(GOAL)));
        }
        // Sampled trajectories on top.
        let ok = BLACK.mix(0.55);
        let bad = RGBColor(150, 0, 0).mix(0.8);
        for (p, violated) in &runs {
            let c = if *violated { bad } else { ok };
            chart.draw_series([PathElement::new(p.clone(), c.stroke_width(1))]).map_err(|e| err(&e))?;
        }
        let (nv, n) = (runs.iter().filter(|r| r.1).count(), runs.len());
        if n > nv {
            legend.push((format!("{} sampled trajectories", n - nv), Key::Line(ok, 1)));
        }
        if nv > 0 {
            let what = if nv == 1 { "violating sample" } else { "violating samples" };
            legend.push((format!("{nv} {what}"), Key::Line(bad, 1)));
        }
        if let (Some(p), Some(c)) = (&cex, &block.counterexample)
            && let Some(last) = p.last()
        {
            chart.draw_series([PathElement::new(p.clone(), UNSAFE.stroke_width(3))]).map_err(|e| err(&e))?;
            chart.draw_series([Circle::new(*last, 5, UNSAFE.filled())]).map_err(|e| err(&e))?;
            legend.push((
                format!("counterexample: {} at {} s", c.unsafe_set, tick(c.at, size([0.0, c.at]))),
                Key::Line(UNSAFE.mix(1.0), 3),
            ));
        }
        draw_legend(&right, &legend).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(text)
}

/// The legend panel: one row per entry, a key then the label.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Key)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let x0 = 8;
    let mut y = 52;
    let font = ("sans-serif", 17).into_font().color(&BLACK);
    for (label, key) in entries {
        match key {
            Key::Fill(c) => area.draw(&Rectangle::new([(x0, y - 6), (x0 + 22, y + 6)], c.filled()))?,
            Key::Outline(c) => area.draw(&Rectangle::new([(x0, y - 6), (x0 + 22, y + 6)], c.stroke_width(2)))?,
            Key::Line(c, w) => area.draw(&PathElement::new(vec![(x0, y), (x0 + 22, y)], c.stroke_width(*w)))?,
        }
        area.draw(&Text::new(short(label), (x0 + 30, y - 7), font.clone()))?;
        y += 22;
    }
    Ok(())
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
    fn ranges_and_ticks_are_never_degenerate() {
        let r = finish_range([3.0, 3.0]);
        assert!(r[0] < 3.0 && 3.0 < r[1]);
        let r = finish_range([0.0, 0.0]);
        assert!(r[0] < 0.0 && 0.0 < r[1]);
        let r = finish_range([-1e300, 1e300]);
        assert!(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]);
        assert_eq!(tick(0.5, 2.0), "0.5");
        assert_eq!(tick(0.25, 0.5), "0.25");
        assert_eq!(tick(-0.0, 2.0), "0");
        assert_eq!(tick(120.0, 300.0), "120");
    }
}
