//! What every figure shares: the plot range around the data, the unsafe sets, goals,
//! reach targets and window bands projected on the axes, the chart with its mesh, and the
//! legend panel. The verify figure (`plot.rs`) and the density figure (`density.rs`) add
//! their data on top.

use super::phase::{self, Clocks, Phase};
use super::{Axis, HalfPlane, axis_title, clip_rect};
use crate::plan::{ReachPlan, SetPlan};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// The legend's text size in pixels, and the gap between its key and its text.
const LEGEND_FONT: u32 = 17;
const KEY_W: i32 = 30;

pub(super) const UNSAFE: RGBColor = RGBColor(214, 39, 40);
pub(super) const GOAL: RGBColor = RGBColor(44, 160, 44);
const WINDOW: RGBColor = RGBColor(230, 171, 2);

/// A chart drawn on an SVG string, in data coordinates.
pub(super) type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// An axis-aligned rectangle in data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rect {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

/// A running range of finite values.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Span(pub Option<[f64; 2]>);

impl Span {
    pub fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.0 = Some(match self.0 {
                Some([lo, hi]) => [lo.min(v), hi.max(v)],
                None => [v, v],
            });
        }
    }

    pub fn add_range(&mut self, r: [f64; 2]) {
        self.add(r[0]);
        self.add(r[1]);
    }

    /// Both ranges (order-independent).
    pub fn union(self, o: Span) -> Span {
        let mut s = self;
        if let Some(r) = o.0 {
            s.add_range(r);
        }
        s
    }
}

/// The value of axis `a` at time `t` and state `s`, when finite.
pub(super) fn value_at(a: Axis, t: f64, s: &[f64]) -> Option<f64> {
    let v = match a {
        Axis::Time => t,
        Axis::State(i) => *s.get(i)?,
    };
    v.is_finite().then_some(v)
}

/// The range of axis `a` over a box at times `t`.
pub(super) fn span_of(a: Axis, t: [f64; 2], b: &[[f64; 2]]) -> Option<[f64; 2]> {
    match a {
        Axis::Time => Some(t),
        Axis::State(i) => b.get(i).copied(),
    }
}

/// `r` clamped into the plot range `p` (a NaN end takes the range's end), if not empty.
pub(super) fn inside(r: [f64; 2], p: [f64; 2]) -> Option<[f64; 2]> {
    let lo = if r[0].is_nan() { p[0] } else { r[0].clamp(p[0], p[1]) };
    let hi = if r[1].is_nan() { p[1] } else { r[1].clamp(p[0], p[1]) };
    (lo <= hi).then_some([lo, hi])
}

/// A width that is never zero, for ranges and tick decimals.
pub(super) fn size(r: [f64; 2]) -> f64 {
    (r[1] - r[0]).max(r[0].abs().max(r[1].abs()) * 1e-3).max(1e-9)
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
pub(super) fn finish_range(r: [f64; 2]) -> [f64; 2] {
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
pub(super) fn tick(v: f64, width: f64) -> String {
    let mut d = 0usize;
    let mut w = width;
    while w < 10.0 && d < 12 && w > 0.0 {
        w *= 10.0;
        d += 1;
    }
    let s = format!("{v:.d$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { "0".into() } else { s }
}

/// A width in pixels that `text` at `font` pixels does not exceed in common sans-serif
/// fonts (no font is loaded: the viewer lays the text out). The widths per character
/// class are DejaVu Sans's, the widest usual fallback, rounded up; Arial, Helvetica and
/// Liberation Sans are narrower.
pub(super) fn text_px(text: &str, font: f64) -> f64 {
    let em: f64 = text
        .chars()
        .map(|c| match c {
            'i' | 'j' | 'l' => 0.3,
            '.' | ',' | ':' | ';' | '|' | '!' | '\'' | ' ' => 0.34,
            'f' | 'r' | 't' | '(' | ')' | '[' | ']' | '-' => 0.42,
            'm' | 'w' => 0.98,
            'M' | 'W' => 1.0,
            'A'..='Z' => 0.8,
            c if c.is_ascii() => 0.64,
            _ => 1.0,
        })
        .sum();
    em * font
}

/// `label` in lines no wider than `max` pixels, broken between words (a word too long
/// for a line is broken inside).
pub(super) fn wrap(label: &str, font: f64, max: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in label.split(' ') {
        let joined = if cur.is_empty() { word.to_string() } else { format!("{cur} {word}") };
        if text_px(&joined, font) <= max {
            cur = joined;
            continue;
        }
        if !cur.is_empty() {
            lines.push(std::mem::take(&mut cur));
        }
        for c in word.chars() {
            if !cur.is_empty() && text_px(&format!("{cur}{c}"), font) > max {
                lines.push(std::mem::take(&mut cur));
            }
            cur.push(c);
        }
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

/// What a legend entry shows next to its label.
#[derive(Debug, Clone, Copy)]
pub(super) enum Key {
    Fill(RGBAColor),
    Outline(RGBColor),
    Line(RGBAColor, u32),
}

/// The legend's entries, each label once (panels draw the same sets again).
#[derive(Default)]
pub(super) struct Legend(Vec<(String, Key)>);

impl Legend {
    pub fn add(&mut self, label: String, key: Key) {
        if !self.0.iter().any(|(l, _)| *l == label) {
            self.0.push((label, key));
        }
    }

    /// The legend panel: one row per entry, a key then the label, wrapped to the panel.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        let x0 = 8;
        let max = (f64::from(area.dim_in_pixel().0) - f64::from(x0 + KEY_W) - 4.0).max(40.0);
        let mut y = 52;
        let font = ("sans-serif", LEGEND_FONT).into_font().color(&BLACK);
        for (label, key) in &self.0 {
            let drawn = match key {
                Key::Fill(c) => area.draw(&Rectangle::new([(x0, y - 6), (x0 + 22, y + 6)], c.filled())),
                Key::Outline(c) => area.draw(&Rectangle::new([(x0, y - 6), (x0 + 22, y + 6)], c.stroke_width(2))),
                Key::Line(c, w) => area.draw(&PathElement::new(vec![(x0, y), (x0 + 22, y)], c.stroke_width(*w))),
            };
            drawn.map_err(|e| err(&e))?;
            for line in wrap(label, f64::from(LEGEND_FONT), max) {
                area.draw(&Text::new(line, (x0 + KEY_W, y - 7), font.clone())).map_err(|e| err(&e))?;
                y += 20;
            }
            y += 2;
        }
        Ok(())
    }
}

/// A set projected on the axes.
struct Shape {
    label: String,
    poly: Vec<(f64, f64)>,
    planes: Vec<HalfPlane>,
    /// An earlier phase of a set that changes with the scenario's updates.
    dashed: bool,
    /// No constraint on the axes: named in the legend, not drawn.
    off_axes: bool,
    /// Empty over the times it holds (a phase or window), though not without them.
    empty_in_time: bool,
}

/// The plot range and the sets of a figure.
pub(super) struct Frame {
    pub axes: (Axis, Axis),
    pub plot: Rect,
    unsafe_shapes: Vec<Shape>,
    goal_shapes: Vec<Shape>,
    avoid_shapes: Vec<Shape>,
    /// Window ranges and certified safe windows, as bands across the other axis.
    bands: Vec<(String, Axis, [f64; 2], RGBAColor)>,
}

/// The certified safe windows of a block: the window's name and its intervals.
pub(super) type Certified<'a> = Option<(&'a str, &'a [[f64; 2]])>;

impl Frame {
    /// The frame around the data (`sx`, `sy`: what the figure draws), to which the initial
    /// set and (on a time axis) the horizon are added; sets near the data widen it.
    pub fn new(plan: &ReachPlan, axes: (Axis, Axis), mut sx: Span, mut sy: Span, certified: Certified) -> Frame {
        let (ax, ay) = axes;
        let ranges = plan.setup.initial.iter().chain(plan.system.params.iter().map(|p| &p.range));
        let initial: Vec<[f64; 2]> = ranges.map(|r| [r.lo.lo, r.hi.hi]).collect();
        let horizon = plan.setup.horizon_steps as f64 * plan.controller.period.hi;
        for (s, a) in [(&mut sx, ax), (&mut sy, ay)] {
            if let Some(r) = span_of(a, [0.0, 0.0], &initial) {
                s.add_range(r);
            }
            if a == Axis::Time {
                s.add_range([0.0, horizon]);
            }
        }
        let data = Rect { x: sx.0.unwrap_or([0.0, 1.0]), y: sy.0.unwrap_or([0.0, 1.0]) };
        let (wx, wy) = (size(data.x), size(data.y));
        // Sets are searched for in the data range grown by its size on every side.
        let search = Rect { x: [data.x[0] - wx, data.x[1] + wx], y: [data.y[0] - wy, data.y[1] + wy] };

        let phases = phase::phases(plan);
        let clocks = Clocks::new(plan, axes);
        let period = plan.controller.period.hi;
        let secs = |step: usize| step as f64 * period;
        // A set read with the states `known`, clipped by `extra`, its label `what NAME`
        // then `words`; `None` for a set with no constraint and no `extra` (no region).
        let shape_with =
            |set: &SetPlan, outer: bool, what: &str, extra: &[HalfPlane], known: &[Option<f64>], words: &str| {
                let (mut planes, dropped) = half_planes(set, axes, outer, known);
                let label = format!("{what} {}{words}", set.name);
                if planes.is_empty() && dropped {
                    // Nothing on these axes: filled, it would cover the whole plot and hide
                    // the data, so only the legend names it.
                    let label = label + " (not on these axes)";
                    return Some(Shape {
                        label,
                        poly: Vec::new(),
                        planes,
                        dashed: false,
                        off_axes: true,
                        empty_in_time: false,
                    });
                }
                if planes.is_empty() && extra.is_empty() {
                    return None;
                }
                let untimed = clip_rect(search.x, search.y, &planes);
                planes.extend_from_slice(extra);
                let poly = clip_rect(search.x, search.y, &planes);
                let empty_in_time = poly.is_empty() && !untimed.is_empty();
                let label = label + if dropped { " (projected)" } else { "" };
                Some(Shape { label, poly, planes, dashed: false, off_axes: false, empty_in_time })
            };
        // A set drawn once per run of phases in which it reads the same. With an axis that
        // reads time each piece is clipped to its phase's times; without one the pieces
        // overlap, so earlier ones are dashed (as the paper draws its shrinking window).
        let phased = |set: &SetPlan, outer: bool, what: &str, window: &[HalfPlane], words: &str| -> Vec<Shape> {
            let mut pieces: Vec<(&Phase, Option<usize>, Vec<HalfPlane>)> = Vec::new();
            for p in &phases {
                let planes = half_planes(set, axes, outer, &p.known).0;
                match pieces.last_mut() {
                    Some(last) if last.2 == planes => last.1 = p.until,
                    _ => pieces.push((p, p.until, planes)),
                }
            }
            let n = pieces.len();
            let timed = n > 1 && clocks.any();
            let mut out = Vec::new();
            for (k, (p, until, _)) in pieces.iter().enumerate() {
                let mut extra = window.to_vec();
                if timed {
                    extra.extend(clocks.within(secs(p.from), until.map_or(f64::INFINITY, secs)));
                }
                let mut words = words.to_string();
                if n > 1 {
                    let from = secs(p.from);
                    words += &format!(" from {} s after the start", tick(from, size([0.0, from.max(1.0)])));
                }
                if let Some(mut sh) = shape_with(set, outer, what, &extra, &p.known, &words) {
                    sh.dashed = !timed && k + 1 < n;
                    out.push(sh);
                }
            }
            out
        };
        // A `during` window: its half-planes on the axes that read time, and its words.
        let window_of = |set: &SetPlan| -> (Vec<HalfPlane>, String) {
            let Some(w) = set.during else { return (Vec::new(), String::new()) };
            let o = w.outer();
            let width = size([0.0, o.hi.max(o.lo)]);
            (clocks.within(o.lo, o.hi), format!(" during [{}, {}] s", tick(o.lo, width), tick(o.hi, width)))
        };
        let mut unsafe_shapes: Vec<Shape> = Vec::new();
        for set in &plan.setup.unsafe_sets {
            let (window, words) = window_of(set);
            unsafe_shapes.extend(phased(set, true, "unsafe", &window, &words));
        }
        let mut goal_shapes: Vec<Shape> =
            plan.setup.goals.iter().flat_map(|s| phased(s, false, "goal", &[], "")).collect();
        for r in &plan.setup.reach {
            // At its instant, read with the states of that time (before the step's updates).
            let t = secs(r.step);
            let known = phase::before_step(&phases, r.step).map_or(&[][..], |p| p.known.as_slice());
            let words = format!(" at {} s", tick(t, size([0.0, t])));
            goal_shapes.extend(shape_with(&r.set, false, "reach", &clocks.within(t, t), known, &words));
        }
        for r in &plan.setup.reach_during {
            let (window, words) = window_of(r);
            goal_shapes.extend(phased(r, false, "reach", &window, &words));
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
            for mut s in phased(&w.avoid, true, "avoided by window", &range, "") {
                s.label = s.label.replacen(&w.avoid.name, &w.name, 1);
                avoid_shapes.push(s);
            }
        }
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
            if let Some((window, safe)) = certified
                && window == w.name
            {
                for (k, s) in safe.iter().enumerate() {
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
        Frame { axes, plot, unsafe_shapes, goal_shapes, avoid_shapes, bands }
    }

    /// A chart of the plot range on `area`, with its caption, mesh and axis titles.
    pub fn chart<'a, 'b>(
        &self,
        plan: &ReachPlan,
        area: &'a DrawingArea<SVGBackend<'b>, Shift>,
        caption: &str,
        caption_px: u32,
    ) -> Result<Chart<'a, 'b>, String> {
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        let plot = self.plot;
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", caption_px))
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
            .x_desc(axis_title(plan, self.axes.0))
            .y_desc(axis_title(plan, self.axes.1))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 19))
            .light_line_style(RGBColor(242, 242, 242))
            .draw()
            .map_err(|e| err(&e))?;
        Ok(chart)
    }

    /// Window bands, then unsafe sets and the sets windows avoid: what goes under the data.
    pub fn draw_under(&self, chart: &mut Chart<'_, '_>, legend: &mut Legend) -> Result<(), String> {
        self.draw_bands(chart, legend)?;
        self.draw_unsafe(chart, legend)
    }

    /// Window ranges and certified safe windows, as bands across the other axis.
    pub fn draw_bands(&self, chart: &mut Chart<'_, '_>, legend: &mut Legend) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        let plot = self.plot;
        let ax = self.axes.0;
        for (label, a, r, colour) in &self.bands {
            let rect = if *a == ax {
                inside(*r, plot.x).map(|x| [(x[0], plot.y[0]), (x[1], plot.y[1])])
            } else {
                inside(*r, plot.y).map(|y| [(plot.x[0], y[0]), (plot.x[1], y[1])])
            };
            if let Some(rect) = rect {
                chart.draw_series([Rectangle::new(rect, colour.filled())]).map_err(|e| err(&e))?;
                if !label.is_empty() {
                    legend.add(label.clone(), Key::Fill(*colour));
                }
            }
        }
        Ok(())
    }

    /// Unsafe sets and the sets windows avoid, clipped to the plot rectangle.
    pub fn draw_unsafe(&self, chart: &mut Chart<'_, '_>, legend: &mut Legend) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        let plot = self.plot;
        let reds = self.unsafe_shapes.iter().map(|s| (s, 0.25, 2)).chain(self.avoid_shapes.iter().map(|s| (s, 0.1, 1)));
        for (s, alpha, width) in reds {
            if s.off_axes {
                legend.add(s.label.clone(), Key::Outline(UNSAFE));
                continue;
            }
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
                legend.add(s.label.clone(), Key::Fill(UNSAFE.mix(alpha + 0.1)));
            } else {
                let why = if s.empty_in_time { "empty over its times" } else { "outside the plot" };
                legend.add(format!("{} ({why})", s.label), Key::Fill(UNSAFE.mix(alpha + 0.1)));
            }
        }
        Ok(())
    }

    /// Goals and reach targets, outlined.
    pub fn draw_goals(&self, chart: &mut Chart<'_, '_>, legend: &mut Legend) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        for s in &self.goal_shapes {
            if s.off_axes {
                legend.add(s.label.clone(), Key::Outline(GOAL));
                continue;
            }
            let poly = clip_rect(self.plot.x, self.plot.y, &s.planes);
            if poly.is_empty() {
                continue;
            }
            let mut ring = poly.clone();
            ring.push(poly[0]);
            chart.draw_series([PathElement::new(ring, GOAL.stroke_width(3))]).map_err(|e| err(&e))?;
            legend.add(s.label.clone(), Key::Outline(GOAL));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn spans_grow_and_join() {
        let mut a = Span::default();
        a.add(f64::NAN);
        a.add(f64::INFINITY);
        assert_eq!(a, Span(None));
        a.add_range([2.0, 3.0]);
        let mut b = Span::default();
        b.add(-1.0);
        assert_eq!(a.union(b), Span(Some([-1.0, 3.0])));
        assert_eq!(a.union(Span(None)), a);
    }
}
