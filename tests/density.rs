//! `hnnc simulate SPEC --samples N --plot DIR [--axes X,Y]`: the sampling-density figure.
//! The grid counts what was sampled (each trajectory once per cell it passes), violating
//! trajectories appear in their colour exactly when there are violations, the figure is
//! the same with 1 and 2 threads, and the SVG parses.

mod common;

use common::hnnc;
use hnnc::plan::ReachPlan;
use hnnc::report::plot::density::{self, Density, VIOLATOR};
use hnnc::report::plot::{self, Axis};
use hnnc::sim::{BlockStats, Loop, Sampler, load_networks};
use resvg::{tiny_skia, usvg};
use std::path::{Path, PathBuf};

/// x stays where it starts (a horizontal line over time); y drifts into `beyond` for half
/// of the samples.
const SPEC: &str = "
system Still { state x: m; input u in [-1, 1]; der x = 0 * u }
planner Hold for Still { every 0.5 s; u = 0 }
scenario Line for Still { initial { x in [0, 1] } horizon 2 s }
verify Hold on Line {}
system Drift { state y: m; input u in [-1, 1]; der y = u }
planner Push for Drift { every 0.5 s; u = 1 }
scenario Edge for Drift { initial { y in [0, 1] } unsafe beyond { y >= 1.5 } horizon 1 s }
verify Push on Edge {}
";

fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("density").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The plans of a spec file.
fn plans(path: &Path) -> Vec<ReachPlan> {
    let checked = hnnc::check::check_file(path, &hnnc::check::DiskFiles, &common::options());
    assert!(!checked.has_errors(), "{}", common::rendered(&checked));
    hnnc::plan::build(&checked.model, &checked.sources, &path.display().to_string()).plans
}

fn spec_plans() -> Vec<ReachPlan> {
    let dir = out_dir("spec");
    let path = dir.join("spec.hnn");
    std::fs::write(&path, SPEC).unwrap();
    plans(&path)
}

fn compile(plan: &ReachPlan) -> Loop {
    Loop::new(plan, &load_networks(plan).unwrap()).unwrap()
}

fn sample(plan: &ReachPlan, axes: (Axis, Axis), n: u64, grid: (usize, usize), threads: usize) -> (BlockStats, Density) {
    let lp = compile(plan);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| density::sample_on(plan, &lp, axes, (n, 7, 0), grid))
}

/// Parses the SVG (an XML parse) and writes a PNG next to it, to look at.
fn parse_and_render(svg: &str, path: &Path) {
    std::fs::write(path, svg).unwrap();
    let tree = match usvg::Tree::from_str(svg, &usvg::Options::default()) {
        Ok(t) => t,
        Err(e) => panic!("{}: not a valid SVG: {e}", path.display()),
    };
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    std::fs::write(path.with_extension("png"), pixmap.encode_png().unwrap()).unwrap();
}

fn violator_colour() -> String {
    format!("stroke=\"#{:02X}{:02X}{:02X}\"", VIOLATOR.0, VIOLATOR.1, VIOLATOR.2)
}

/// Every trajectory of `Still` is the line x = x0 from t = 0 to 2 s: each column of the
/// grid over that time holds one count per sample, in the row of its x0.
#[test]
fn the_grid_counts_every_sampled_trajectory() {
    let plans = spec_plans();
    let plan = &plans[0];
    let n = 5000;
    let (nx, ny) = (40, 30);
    let (stats, d) = sample(plan, (Axis::Time, Axis::State(0)), n, (nx, ny), 2);
    assert_eq!((stats.samples, stats.violations, d.drawn, d.escaped), (n, 0, n, 0));
    let g = d.grid();
    assert_eq!((g.nx, g.ny, g.counts().len()), (nx, ny, nx * ny));
    let cell = |v: f64, r: [f64; 2], k: usize| (((v - r[0]) * (k as f64 / (r[1] - r[0]))).floor() as usize).min(k - 1);
    let mut rows = vec![0u64; ny];
    let sampler = Sampler::new(compile(plan).sample_box.clone(), 7);
    let mut x0 = [0.0];
    for i in 0..n {
        sampler.point(i, &mut x0);
        rows[cell(x0[0], g.y, ny)] += 1;
    }
    let (c0, c1) = (cell(0.0, g.x, nx), cell(2.0, g.x, nx));
    assert!(c0 > 0 && c1 < nx - 1, "the time axis has a margin: {c0}..{c1}");
    for i in 0..nx {
        let column: Vec<u64> = (0..ny).map(|j| g.count(i, j)).collect();
        if (c0..=c1).contains(&i) {
            assert_eq!(column, rows, "column {i}");
        } else {
            assert!(column.iter().all(|c| *c == 0), "column {i} is outside the horizon: {column:?}");
        }
    }
    assert_eq!(g.counts().iter().sum::<u64>(), n * (c1 - c0 + 1) as u64);
    assert_eq!(g.max(), *rows.iter().max().unwrap());
}

#[test]
fn violating_trajectories_are_drawn_exactly_when_there_are_some() {
    let dir = out_dir("violations");
    let plans = spec_plans();
    let axes = (Axis::Time, Axis::State(0));
    // `Push on Edge`: y0 >= 0.5 reaches 1.5 within the second.
    let (stats, d) = sample(&plans[1], axes, 1000, (density::GRID_W, density::GRID_H), 2);
    assert!(stats.violations > density::MAX_VIOLATORS as u64 && stats.violations < 1000, "{}", stats.violations);
    assert_eq!(d.violators.len(), density::MAX_VIOLATORS);
    assert!(d.violators.windows(2).all(|w| w[0].0 < w[1].0), "the first violators by sample index");
    let svg = density::svg(&plans[1], &d, stats.samples, stats.violations).unwrap();
    parse_and_render(&svg, &dir.join("edge.svg"));
    // One line per violator, and the legend's key.
    assert_eq!(svg.matches(&violator_colour()).count(), density::MAX_VIOLATORS + 1);
    let legend = format!("{} of {} violating", density::MAX_VIOLATORS, stats.violations);
    assert!(svg.contains(&legend), "legend `{legend}` missing");
    assert!(svg.contains(&format!("Push on Edge: 1000 samples, {} violations", stats.violations)));
    assert!(svg.contains("unsafe beyond"));
    // Fewer violations than the cap: all of them, said so.
    let (few, fd) = sample(&plans[1], axes, 100, (density::GRID_W, density::GRID_H), 1);
    let svg = density::svg(&plans[1], &fd, few.samples, few.violations).unwrap();
    assert_eq!(svg.matches(&violator_colour()).count() as u64, few.violations + 1);
    assert!(svg.contains(&format!("{} violating trajectories", few.violations)));
    // `Hold on Line` violates nothing: no line in that colour.
    let (calm, cd) = sample(&plans[0], axes, 1000, (density::GRID_W, density::GRID_H), 2);
    assert_eq!(calm.violations, 0);
    let svg = density::svg(&plans[0], &cd, calm.samples, 0).unwrap();
    parse_and_render(&svg, &dir.join("line.svg"));
    assert!(cd.violators.is_empty() && !svg.contains(&violator_colour()));
    assert!(svg.contains("Hold on Line: 1000 samples, 0 violations") && svg.contains("density of 1000 trajectories"));
}

/// Integer counts added in any order: the same grid, lines and SVG with 1 and 2 threads.
#[test]
fn the_figure_does_not_depend_on_the_thread_count() {
    let dir = out_dir("threads");
    let root = common::root();
    let left_turn = plans(&root.join("specs/left_turn.hnn"));
    let fixed = left_turn.iter().find(|p| p.scenario == "FixedWindow").unwrap();
    let edge = &spec_plans()[1];
    for (plan, axes, n) in
        [(fixed, plot::parse_axes(fixed, Some("p1,t")).unwrap(), 3000), (edge, (Axis::Time, Axis::State(0)), 3000)]
    {
        let grid = (density::GRID_W, density::GRID_H);
        let (s1, d1) = sample(plan, axes, n, grid, 1);
        let (s2, d2) = sample(plan, axes, n, grid, 2);
        assert_eq!(s1, s2);
        assert_eq!(d1.grid(), d2.grid());
        assert_eq!(d1.violators, d2.violators);
        assert!(d1.grid().max() > 1 && d1.drawn == n);
        let a = density::svg(plan, &d1, s1.samples, s1.violations).unwrap();
        let b = density::svg(plan, &d2, s2.samples, s2.violations).unwrap();
        assert!(a == b, "{} on {}: the SVG differs", plan.planner, plan.scenario);
        parse_and_render(&a, &dir.join(format!("{}_on_{}.svg", plan.planner, plan.scenario)));
    }
}

#[test]
fn the_command_writes_one_figure_per_block() {
    let dir = out_dir("command");
    let figs = dir.join("figs");
    let f = figs.display().to_string();
    let out = hnnc(&["simulate", "specs/left_turn.hnn", "--samples", "2000", "--plot", &f, "--axes", "p1,t"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    // Exit 1: the single planner collides on the common set (by design, docs/case-studies.md).
    assert_eq!(out.status.code(), Some(1), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    let common = std::fs::read_to_string(figs.join("Single_on_CommonFixed_density.svg")).unwrap_or_default();
    assert!(common.contains("Single on CommonFixed: 2000 samples") && !common.contains(", 0 violations"));
    for name in ["Single_on_SingleWindow", "Hierarchical_on_FixedWindow", "Hierarchical_on_ShrinkingWindow"] {
        let path = figs.join(format!("{name}_density.svg"));
        let svg = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        parse_and_render(&svg, &path);
        assert!(svg.contains(&format!("{}: 2000 samples, 0 violations", name.replace('_', " "))), "{name}");
        assert!(svg.contains("unsafe collision") && svg.contains("goal passed"), "{name}: the sets");
        assert!(svg.contains("p1 (m)") && svg.contains("t (s)"), "{name}: the axes");
        assert!(stdout.contains(&format!("{name}_density.svg")), "{stdout}");
    }
    // An unknown axis stops before anything is sampled or written; --axes needs --plot.
    let bad = dir.join("bad").display().to_string();
    let out = hnnc(&["simulate", "specs/left_turn.hnn", "--samples", "10", "--plot", &bad, "--axes", "p1,speed"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`speed`") && out.stdout.is_empty());
    assert!(!dir.join("bad").exists());
    let out = hnnc(&["simulate", "specs/left_turn.hnn", "--samples", "10", "--axes", "p1,t"]);
    assert_eq!(out.status.code(), Some(2));
}
