//! The sampling-density figure of `hnnc simulate SPEC --samples N --plot DIR`
//! (`docs/simulation.md`, "Density figure"): every sampled trajectory rasterised onto a
//! grid over the plot (a cell counts the trajectories whose path passes through it), the
//! cells shaded by log-count, the violating trajectories on top, the sets as in the verify
//! figure. Memory does not grow with N: each rayon job fills its own grid and the grids
//! are added; integer counts make the figure the same for any thread count.

use super::frame::{Frame, Key, Legend, Span, value_at};
use super::{Axis, HEIGHT, LEGEND_W};
use crate::plan::ReachPlan;
use crate::sim::{BlockStats, Loop, PathSink, Record, Violation, sample_block_into};
use plotters::prelude::*;

/// Cells of the grid, across and up.
pub const GRID_W: usize = 400;
pub const GRID_H: usize = 300;
/// Violating trajectories drawn as lines (those of smallest sample index).
pub const MAX_VIOLATORS: usize = 200;
/// Samples of the first pass that sets the plot range (the first ones: corners, centre).
const PILOT: u64 = 4096;
/// Shades of the density, light to dark.
const LEVELS: u32 = 24;
const LIGHT: (f64, f64, f64) = (222.0, 235.0, 247.0);
const DARK: (f64, f64, f64) = (8.0, 48.0, 107.0);
/// The violating trajectories' colour: orange, against the blue density.
pub const VIOLATOR: RGBColor = RGBColor(255, 102, 0);
const CHART_W: u32 = 760;

/// Per cell, the number of trajectories whose path passes through it; cell `(i, j)` is
/// column `i` from the left, row `j` from the bottom, over the data rectangle `x` by `y`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub nx: usize,
    pub ny: usize,
    pub x: [f64; 2],
    pub y: [f64; 2],
    counts: Vec<u64>,
}

impl Grid {
    pub fn new(nx: usize, ny: usize, x: [f64; 2], y: [f64; 2]) -> Grid {
        let (nx, ny) = (nx.max(1), ny.max(1));
        Grid { nx, ny, x, y, counts: vec![0; nx * ny] }
    }

    /// The counts, row by row from the bottom.
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    pub fn count(&self, i: usize, j: usize) -> u64 {
        if i < self.nx && j < self.ny { self.counts[j * self.nx + i] } else { 0 }
    }

    pub fn max(&self) -> u64 {
        self.counts.iter().copied().max().unwrap_or(0)
    }
}

/// The part of segment `a`-`b` inside `[0, w] x [0, h]` (Liang-Barsky), if any.
fn clip_segment(a: (f64, f64), b: (f64, f64), w: f64, h: f64) -> Option<((f64, f64), (f64, f64))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0), (dx, w - a.0), (-dy, a.1), (dy, h - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    Some(((a.0 + t0 * dx, a.1 + t0 * dy), (a.0 + t1 * dx, a.1 + t1 * dy)))
}

/// Every cell the segment `a`-`b` (grid units, inside the grid) passes through, in order
/// (Amanatides and Woo's traversal); always ends in `b`'s cell.
fn segment_cells(a: (f64, f64), b: (f64, f64), nx: usize, ny: usize, mut visit: impl FnMut(usize, usize)) {
    // Points are inside the grid: truncation is the floor (and a rounding below 0 is 0).
    let cell = |v: f64, n: usize| (v as usize).min(n - 1);
    let (mut i, mut j) = (cell(a.0, nx), cell(a.1, ny));
    let (ie, je) = (cell(b.0, nx), cell(b.1, ny));
    visit(i, j);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    // Parameter of the next vertical (horizontal) grid line crossed, and between two.
    let next = |p: f64, k: usize, d: f64| {
        if d > 0.0 {
            ((k + 1) as f64 - p) / d
        } else if d < 0.0 {
            (p - k as f64) / -d
        } else {
            f64::INFINITY
        }
    };
    let (mut tx, mut ty) = (next(a.0, i, dx), next(a.1, j, dy));
    let (ddx, ddy) = (1.0 / dx.abs(), 1.0 / dy.abs());
    let (di, dj) = (if ie > i { 1 } else { usize::MAX }, if je > j { 1 } else { usize::MAX });
    for _ in 0..ie.abs_diff(i) + je.abs_diff(j) {
        if (tx < ty && i != ie) || j == je {
            i = i.wrapping_add(di);
            tx += ddx;
        } else {
            j = j.wrapping_add(dj);
            ty += ddy;
        }
        visit(i, j);
    }
}

/// The points of a record on the axes (records hold finite numbers only).
fn projected(axes: (Axis, Axis), record: &Record) -> impl Iterator<Item = (f64, f64)> + '_ {
    record
        .times
        .iter()
        .zip(&record.states)
        .filter_map(move |(t, s)| Some((value_at(axes.0, *t, s)?, value_at(axes.1, *t, s)?)))
}

/// The range of the trajectories on the axes (the first pass).
#[derive(Debug, Clone, PartialEq)]
struct Extent {
    axes: (Axis, Axis),
    x: Span,
    y: Span,
}

impl PathSink for Extent {
    fn wants_paths(&self) -> bool {
        true
    }
    fn path(&mut self, _: u64, record: &Record, _: Option<&Violation>) {
        for (x, y) in projected(self.axes, record) {
            self.x.add(x);
            self.y.add(y);
        }
    }
    fn merge(self, o: Extent) -> Extent {
        Extent { axes: self.axes, x: self.x.union(o.x), y: self.y.union(o.y) }
    }
}

/// One cell of a job's grid: the trajectory (its number in the job) last counted there,
/// and the job's count. Together, so that a cell is one memory access.
#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    stamp: u32,
    count: u32,
}

/// The density of one block: the grid, the data range its frame was built from, and the
/// violating trajectories drawn as lines.
#[derive(Debug, Clone)]
pub struct Density {
    axes: (Axis, Axis),
    /// The counts added so far (see [`Density::flush`]).
    grid: Grid,
    /// The job's own cells: each trajectory counts once per cell.
    cells: Vec<Cell>,
    /// The job's trajectories so far (stamps are 1, 2, ...).
    seq: u32,
    /// The data range the frame (and so the grid) was made from.
    basis: (Span, Span),
    /// The range of every point seen.
    extent: (Span, Span),
    /// Trajectories with a point in the grid, and with a point outside it.
    pub drawn: u64,
    pub escaped: u64,
    /// The violating trajectories of smallest sample index, at most [`MAX_VIOLATORS`].
    pub violators: Vec<(u64, Vec<(f64, f64)>)>,
    /// Sampling passes made, the first (range) pass included, and the trajectories they
    /// simulated in all.
    pub passes: u32,
    pub simulated: u64,
}

impl Density {
    fn new(axes: (Axis, Axis), grid: Grid, basis: (Span, Span)) -> Density {
        let n = grid.counts.len();
        Density {
            axes,
            grid,
            cells: vec![Cell::default(); n],
            seq: 0,
            basis,
            extent: (Span::default(), Span::default()),
            drawn: 0,
            escaped: 0,
            violators: Vec::new(),
            passes: 0,
            simulated: 0,
        }
    }

    /// The grid of every trajectory counted (of a density from [`sample`], or flushed).
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Adds the job's counts into the grid and starts its cells afresh.
    fn flush(&mut self) {
        for (g, c) in self.grid.counts.iter_mut().zip(&mut self.cells) {
            *g += u64::from(c.count);
            *c = Cell::default();
        }
        self.seq = 0;
    }
}

impl PathSink for Density {
    fn wants_paths(&self) -> bool {
        true
    }

    fn path(&mut self, index: u64, record: &Record, violation: Option<&Violation>) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let (w, h) = (nx as f64, ny as f64);
        if self.seq == u32::MAX {
            self.flush();
        }
        self.seq += 1;
        let id = self.seq;
        let (mut inside, mut outside) = (false, false);
        let (mut prev, mut points) = (None, 0usize);
        let to_grid = {
            let g = &self.grid;
            let (x0, y0, sx, sy) = (g.x[0], g.y[0], w / (g.x[1] - g.x[0]), h / (g.y[1] - g.y[0]));
            move |p: (f64, f64)| ((p.0 - x0) * sx, (p.1 - y0) * sy)
        };
        let cells = &mut self.cells;
        let mut mark = |i: usize, j: usize| {
            let c = &mut cells[j * nx + i];
            if c.stamp != id {
                c.stamp = id;
                c.count += 1;
            }
        };
        for p in projected(self.axes, record) {
            self.extent.0.add(p.0);
            self.extent.1.add(p.1);
            let q = to_grid(p);
            let fits = (0.0..=w).contains(&q.0) && (0.0..=h).contains(&q.1);
            inside |= fits;
            outside |= !fits;
            if let Some(a) = prev
                && let Some((a, b)) = clip_segment(a, q, w, h)
            {
                inside = true;
                segment_cells(a, b, nx, ny, &mut mark);
            }
            prev = Some(q);
            points += 1;
        }
        if points == 1
            && inside
            && let Some(q) = prev
        {
            segment_cells(q, q, nx, ny, &mut mark);
        }
        self.drawn += u64::from(inside);
        self.escaped += u64::from(outside);
        if violation.is_some() && points > 0 {
            let at = self.violators.partition_point(|(k, _)| *k < index);
            if at < MAX_VIOLATORS {
                self.violators.insert(at, (index, projected(self.axes, record).collect()));
                self.violators.truncate(MAX_VIOLATORS);
            }
        }
    }

    fn merge(mut self, mut o: Density) -> Density {
        self.flush();
        o.flush();
        self.grid.counts.iter_mut().zip(&o.grid.counts).for_each(|(a, b)| *a += b);
        self.extent = (self.extent.0.union(o.extent.0), self.extent.1.union(o.extent.1));
        self.drawn += o.drawn;
        self.escaped += o.escaped;
        self.violators.extend(o.violators);
        self.violators.sort_by_key(|v| v.0);
        self.violators.truncate(MAX_VIOLATORS);
        self
    }
}

/// The frame of a density: the plot range around `basis` and the plan's sets.
fn frame_of(plan: &ReachPlan, axes: (Axis, Axis), basis: (Span, Span)) -> Frame {
    Frame::new(plan, axes, basis.0, basis.1, None)
}

/// Samples the block for its density figure: a first pass over the first samples sets
/// the plot range, then every sample is rasterised onto a grid over it; if a trajectory
/// left that range, once more over the range of everything seen (so the grid holds every
/// trajectory, unless one goes beyond the figure's 1e15 cap). Returns the statistics of
/// the last pass (those of [`crate::sim::sample_block`]) and the density.
pub fn sample(
    plan: &ReachPlan,
    lp: &Loop,
    axes: (Axis, Axis),
    samples: u64,
    seed: u64,
    keep: usize,
) -> (BlockStats, Density) {
    sample_on(plan, lp, axes, (samples, seed, keep), (GRID_W, GRID_H))
}

/// [`sample`] on a grid of `grid.0 x grid.1` cells; `run` is (samples, seed, keep).
pub fn sample_on(
    plan: &ReachPlan,
    lp: &Loop,
    axes: (Axis, Axis),
    run: (u64, u64, usize),
    grid: (usize, usize),
) -> (BlockStats, Density) {
    let (samples, seed, keep) = run;
    let empty = || Extent { axes, x: Span::default(), y: Span::default() };
    let pilot_n = samples.min(PILOT);
    let pilot = sample_block_into(lp, pilot_n, seed, 0, &empty).1;
    let mut basis = (pilot.x, pilot.y);
    let mut pass = 0u32;
    loop {
        let plot = frame_of(plan, axes, basis).plot;
        let make = || Density::new(axes, Grid::new(grid.0, grid.1, plot.x, plot.y), basis);
        let (stats, mut d) = sample_block_into(lp, samples, seed, keep, &make);
        d.flush();
        let wider = (basis.0.union(d.extent.0), basis.1.union(d.extent.1));
        pass += 1;
        if d.escaped == 0 || wider == basis || pass == 2 {
            d.passes = pass + 1;
            d.simulated = pilot_n + u64::from(pass) * samples;
            return (stats, d);
        }
        basis = wider;
    }
}

/// An approximation of log2 (exact at powers of two, increasing): the shade of a count.
fn log2_approx(c: u64) -> f64 {
    if c == 0 {
        return 0.0;
    }
    let e = 63 - c.leading_zeros();
    e as f64 + (c as f64 / (1u64 << e) as f64 - 1.0)
}

/// The shade (1 to [`LEVELS`]) of a count of at most `max`; 0 for an empty cell.
fn level(c: u64, max: u64) -> u32 {
    if c == 0 {
        return 0;
    }
    let f = (1.0 + log2_approx(c)) / (1.0 + log2_approx(max.max(c)));
    ((f * LEVELS as f64).ceil() as u32).clamp(1, LEVELS)
}

fn shade(level: u32) -> RGBColor {
    let f = level as f64 / LEVELS as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(mix(LIGHT.0, DARK.0), mix(LIGHT.1, DARK.1), mix(LIGHT.2, DARK.2))
}

/// The cells as rectangles, a run of equal shade in a row as one.
fn shaded_cells(g: &Grid, max: u64) -> Vec<Rectangle<(f64, f64)>> {
    let (dx, dy) = ((g.x[1] - g.x[0]) / g.nx as f64, (g.y[1] - g.y[0]) / g.ny as f64);
    let mut rects = Vec::new();
    for j in 0..g.ny {
        let mut i = 0;
        while i < g.nx {
            let (l, start) = (level(g.count(i, j), max), i);
            while i < g.nx && level(g.count(i, j), max) == l {
                i += 1;
            }
            if l > 0 {
                let (x0, x1) = (g.x[0] + start as f64 * dx, g.x[0] + i as f64 * dx);
                let (y0, y1) = (g.y[0] + j as f64 * dy, g.y[0] + (j + 1) as f64 * dy);
                rects.push(Rectangle::new([(x0, y0), (x1, y1)], shade(l).filled()));
            }
        }
    }
    rects
}

/// The density's legend: what was drawn, then the shade of 1, 10, 100, ... trajectories
/// per cell and of the largest count.
fn scale_legend(legend: &mut Legend, drawn: u64, max: u64) {
    legend.add(format!("density of {drawn} trajectories"), Key::Fill(shade(LEVELS * 2 / 3).mix(1.0)));
    let mut c = 1u64;
    while c <= max {
        let label = if c == 1 { "1 trajectory per cell".to_string() } else { format!("{c} per cell") };
        legend.add(label, Key::Fill(shade(level(c, max)).mix(1.0)));
        c = c.saturating_mul(10);
    }
    if c / 10 != max {
        legend.add(format!("{max} per cell (most)"), Key::Fill(shade(LEVELS).mix(1.0)));
    }
}

/// The SVG figure of a block's density: `samples` trajectories, `violations` of them
/// violating. Errors only when plotters fails to draw.
pub fn svg(plan: &ReachPlan, d: &Density, samples: u64, violations: u64) -> Result<String, String> {
    let frame = frame_of(plan, d.axes, d.basis);
    let g = &d.grid;
    let title = format!(
        "{} on {}: {samples} samples, {violations} violation{}",
        plan.planner,
        plan.scenario,
        if violations == 1 { "" } else { "s" }
    );
    let mut legend = Legend::default();
    let max = g.max();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (CHART_W + LEGEND_W, HEIGHT)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| format!("cannot draw the figure: {e}");
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (left, right) = root.split_horizontally(CHART_W);
        let mut chart = frame.chart(plan, &left, &title, 24)?;
        scale_legend(&mut legend, d.drawn, max);
        frame.draw_bands(&mut chart, &mut legend)?;
        chart.draw_series(shaded_cells(g, max)).map_err(|e| err(&e))?;
        frame.draw_unsafe(&mut chart, &mut legend)?;
        frame.draw_goals(&mut chart, &mut legend)?;
        for (_, p) in &d.violators {
            chart.draw_series([PathElement::new(p.clone(), VIOLATOR.stroke_width(1))]).map_err(|e| err(&e))?;
        }
        if violations > 0 {
            let n = d.violators.len() as u64;
            let label = if n == violations {
                format!("{n} violating trajector{}", if n == 1 { "y" } else { "ies" })
            } else {
                format!("{n} of {violations} violating (first)")
            };
            legend.add(label, Key::Line(VIOLATOR.mix(1.0), 2));
        }
        if d.escaped > 0 {
            legend.add(format!("{} leave the plot", d.escaped), Key::Outline(VIOLATOR));
        }
        legend.draw(&right)?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(a: (f64, f64), b: (f64, f64), nx: usize, ny: usize) -> Vec<(usize, usize)> {
        let mut v = Vec::new();
        segment_cells(a, b, nx, ny, |i, j| v.push((i, j)));
        v
    }

    #[test]
    fn a_segment_visits_the_cells_it_crosses() {
        // Horizontal, vertical, a point, a diagonal through corners, a shallow slope.
        assert_eq!(cells((0.5, 0.5), (3.5, 0.5), 4, 4), vec![(0, 0), (1, 0), (2, 0), (3, 0)]);
        assert_eq!(cells((2.5, 3.9), (2.5, 1.1), 4, 4), vec![(2, 3), (2, 2), (2, 1)]);
        assert_eq!(cells((1.2, 1.2), (1.2, 1.2), 4, 4), vec![(1, 1)]);
        let d = cells((0.0, 0.0), (4.0, 4.0), 4, 4);
        assert_eq!((d.first(), d.last()), (Some(&(0, 0)), Some(&(3, 3))));
        assert!(d.windows(2).all(|w| w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1) == 1), "{d:?}");
        assert_eq!(cells((0.1, 0.2), (3.9, 0.9), 4, 1), vec![(0, 0), (1, 0), (2, 0), (3, 0)]);
        // The far edge belongs to the last cell.
        assert_eq!(cells((4.0, 4.0), (4.0, 4.0), 4, 4), vec![(3, 3)]);
    }

    #[test]
    fn segments_are_clipped_to_the_grid() {
        assert_eq!(clip_segment((-1.0, 1.0), (5.0, 1.0), 4.0, 4.0), Some(((0.0, 1.0), (4.0, 1.0))));
        assert_eq!(clip_segment((-1.0, 5.0), (-2.0, 6.0), 4.0, 4.0), None);
        assert_eq!(clip_segment((1.0, 1.0), (2.0, 2.0), 4.0, 4.0), Some(((1.0, 1.0), (2.0, 2.0))));
        assert_eq!(clip_segment((f64::NAN, 1.0), (2.0, 2.0), 4.0, 4.0), None);
    }

    #[test]
    fn shades_grow_with_the_count() {
        assert_eq!(level(0, 100), 0);
        assert_eq!(level(1, 1), LEVELS);
        assert_eq!(level(1_000_000, 1_000_000), LEVELS);
        let ls: Vec<u32> = (1..=1000).map(|c| level(c, 1000)).collect();
        assert!(ls.windows(2).all(|w| w[0] <= w[1]) && ls[0] >= 1);
        assert_eq!((log2_approx(1), log2_approx(8)), (0.0, 3.0));
    }

    /// A trajectory counts once per cell, however often it passes.
    #[test]
    fn a_trajectory_counts_once_per_cell() {
        let grid = Grid::new(4, 4, [0.0, 4.0], [0.0, 4.0]);
        let mut d = Density::new((Axis::State(0), Axis::State(1)), grid, (Span::default(), Span::default()));
        let rec = Record {
            times: vec![0.0, 1.0, 2.0],
            states: vec![vec![0.5, 0.5], vec![3.5, 0.5], vec![0.5, 0.5]],
            modes: Vec::new(),
        };
        d.path(0, &rec, None);
        d.flush();
        assert_eq!(d.grid.counts().iter().sum::<u64>(), 4);
        d.path(1, &rec, None);
        d.flush();
        assert_eq!((0..4).map(|i| d.grid.count(i, 0)).collect::<Vec<_>>(), vec![2, 2, 2, 2]);
        assert_eq!((d.drawn, d.escaped), (2, 0));
        // Leaving the grid: clipped and counted as escaped.
        let out = Record { times: vec![0.0, 1.0], states: vec![vec![2.5, 2.5], vec![9.0, 2.5]], modes: Vec::new() };
        d.path(2, &out, None);
        d.flush();
        assert_eq!((d.grid.count(2, 2), d.grid.count(3, 2), d.escaped), (1, 1, 1));
    }
}
