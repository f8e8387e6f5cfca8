//! `hnnc verify`: check, plan, run the engine on every selected block, print the table,
//! write the report. Exit codes (architecture.md): 0 every block SAFE (a window query:
//! its window found), 1 some block UNSAFE, 3 some block UNKNOWN (a window query: NO
//! WINDOW) and none UNSAFE, 2 the spec has errors.

use super::{EXIT_SPEC_ERRORS, Format, print_diagnostics, run_check};
use crate::engine::{self, Progress, Verdict};
use crate::plan::ReachPlan;
use crate::report::{self, BlockReport, Report, num};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Exit code: some block is UNSAFE.
pub const EXIT_UNSAFE: u8 = 1;
/// Exit code: some block is UNKNOWN and none is UNSAFE.
pub const EXIT_UNKNOWN: u8 = 3;

#[derive(Debug, Clone, Default)]
pub struct VerifyArgs {
    pub report: Option<PathBuf>,
    pub only: Option<String>,
    pub jobs: Option<usize>,
    pub time_limit_s: Option<f64>,
    pub quiet: bool,
    /// Write one SVG figure per block into this folder (`docs/report.md`, "Plots").
    pub plot: Option<PathBuf>,
    /// The figure's axes, `X,Y` (states or `t`); default time and the first state.
    pub axes: Option<String>,
    /// After a counterexample, compute the reach sets anyway (`engine::Options`).
    pub flowpipe_always: bool,
    /// One figure, or one panel per mode (`--panels`).
    pub panels: report::plot::Panels,
}

/// Trajectories sampled for each figure (seed 0, the first ones kept).
pub const PLOT_SAMPLES: u64 = 100;

/// Why a spec could not be run.
pub(super) enum RunError {
    /// The spec has errors (already printed).
    Spec,
    /// Anything else: bad arguments, unreadable networks, no block selected.
    Message(String),
}

/// Checks `spec` and runs the blocks `args` selects, in source order.
pub(super) fn run_blocks(spec: &Path, args: &VerifyArgs) -> Result<Vec<(ReachPlan, BlockReport)>, RunError> {
    if let Some(t) = args.time_limit_s
        && !(t.is_finite() && t > 0.0)
    {
        return Err(RunError::Message(format!("--time-limit takes a positive number of seconds, got {t}")));
    }
    if args.jobs == Some(0) {
        return Err(RunError::Message("--jobs takes a positive number of threads".into()));
    }
    let checked = run_check(spec);
    if !checked.diagnostics.is_empty() {
        print_diagnostics(&checked, Format::Human, true);
    }
    if checked.has_errors() {
        return Err(RunError::Spec);
    }
    let file = crate::plan::build(&checked.model, &checked.sources, &spec.display().to_string());
    let selected = crate::plan::select(&file.plans, args.only.as_deref(), spec).map_err(RunError::Message)?;
    if args.plot.is_some() || args.axes.is_some() {
        for plan in &selected {
            report::plot::parse_axes(plan, args.axes.as_deref())
                .map_err(|e| RunError::Message(format!("`{} on {}`: {e}", plan.planner, plan.scenario)))?;
        }
    }
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        builder = builder.num_threads(j);
    }
    let pool = builder.build().map_err(|e| RunError::Message(format!("cannot start the worker threads: {e}")))?;
    let mut blocks = Vec::new();
    for plan in selected {
        let nets = crate::sim::load_networks(plan)
            .map_err(|e| RunError::Message(format!("`{} on {}`: {e}", plan.planner, plan.scenario)))?;
        let progress = Progress::default();
        let t0 = Instant::now();
        let done = AtomicBool::new(false);
        let result = std::thread::scope(|s| {
            if !args.quiet && std::io::stderr().is_terminal() {
                s.spawn(|| show_progress(plan, &progress, &done));
            }
            let opts = engine::Options {
                time_limit_s: args.time_limit_s,
                progress: Some(&progress),
                flowpipe_always: args.flowpipe_always,
            };
            let r = pool.install(|| engine::verify(plan, &nets, opts));
            done.store(true, Ordering::Relaxed);
            r
        });
        blocks.push((plan.clone(), report::block(plan, &result, t0.elapsed().as_secs_f64())));
    }
    Ok(blocks)
}

pub fn verify(spec: &Path, args: &VerifyArgs) -> ExitCode {
    let fail = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_SPEC_ERRORS)
    };
    let run = match run_blocks(spec, args) {
        Ok(b) => b,
        Err(RunError::Spec) => return ExitCode::from(EXIT_SPEC_ERRORS),
        Err(RunError::Message(m)) => return fail(m),
    };
    if let Some(dir) = &args.plot
        && let Err(m) = write_plots(&run, dir, args)
    {
        return fail(m);
    }
    if run.is_empty() {
        return fail(format!("`{}` has no verify block", spec.display()));
    }
    print!("{}", report::table(&run));
    for (plan, b) in &run {
        println!("{} on {}: {}: {}", b.planner, b.scenario, report::answer_text(plan, b), b.reason);
        if let Some(c) = &b.counterexample {
            println!(
                "  counterexample: initial {}, violates `{}` at t = {} s",
                num::values(&c.initial),
                c.unsafe_set,
                num::value(c.at)
            );
        }
        if let Some(w) = &b.window {
            // Certified windows print rounded inward: no more than the proof.
            let list = if b.windows.is_empty() { "none certified".into() } else { num::inward_list(&b.windows) };
            println!("  safe windows of `{w}`: {list}");
        }
    }
    let blocks: Vec<BlockReport> = run.into_iter().map(|(_, r)| r).collect();
    let any = |v: &str| blocks.iter().any(|b| b.verdict == v);
    let code = if any(&Verdict::Unsafe.to_string()) {
        EXIT_UNSAFE
    } else if any(&Verdict::Unknown.to_string()) {
        EXIT_UNKNOWN
    } else {
        0
    };
    if let Some(path) = &args.report {
        let doc = Report {
            format: "hnnc-report".into(),
            version: report::REPORT_VERSION,
            spec: spec.display().to_string(),
            results: blocks,
        };
        let text = match serde_json::to_string_pretty(&doc) {
            Ok(t) => t,
            Err(e) => return fail(format!("cannot serialise the report: {e}")),
        };
        if let Err(e) = std::fs::write(path, text + "\n") {
            return fail(format!("cannot write `{}`: {e}", path.display()));
        }
    }
    ExitCode::from(code)
}

/// The figure file of a block: `DIR/<planner>_on_<scenario>.svg`.
pub fn plot_path(dir: &Path, plan: &ReachPlan) -> PathBuf {
    dir.join(format!("{}_on_{}.svg", plan.planner, plan.scenario))
}

/// Samples [`PLOT_SAMPLES`] trajectories of every block (seed 0) and writes its figure.
fn write_plots(blocks: &[(ReachPlan, BlockReport)], dir: &Path, args: &VerifyArgs) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        builder = builder.num_threads(j);
    }
    let pool = builder.build().map_err(|e| format!("cannot start the worker threads: {e}"))?;
    for (plan, block) in blocks {
        let name = format!("`{} on {}`", plan.planner, plan.scenario);
        let axes = report::plot::parse_axes(plan, args.axes.as_deref()).map_err(|e| format!("{name}: {e}"))?;
        let nets = crate::sim::load_networks(plan).map_err(|e| format!("{name}: {e}"))?;
        let lp = crate::sim::Loop::new(plan, &nets).map_err(|e| format!("{name}: cannot simulate: {}", e.0))?;
        let keep = PLOT_SAMPLES as usize;
        let stats = pool.install(|| crate::sim::sample_block(&lp, PLOT_SAMPLES, 0, keep));
        let svg =
            report::plot::svg_with(plan, block, &stats.kept, axes, args.panels).map_err(|e| format!("{name}: {e}"))?;
        let path = plot_path(dir, plan);
        std::fs::write(&path, svg).map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
    }
    Ok(())
}

/// A progress bar on standard error, shown once a block runs for more than a second.
fn show_progress(plan: &ReachPlan, p: &Progress, done: &AtomicBool) {
    let start = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    while !done.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
        if bar.is_none() && start.elapsed() > Duration::from_secs(1) {
            let b = indicatif::ProgressBar::new(plan.setup.horizon_steps as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(&super::progress_template(
                "{prefix} [{bar:30}] step {pos}/{len} {msg} ({elapsed})",
            )) {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(format!("{} on {}", plan.planner, plan.scenario));
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position(p.step.load(Ordering::Relaxed) as u64);
            b.set_message(format!("{} cells", p.cells.load(Ordering::Relaxed)));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
}
