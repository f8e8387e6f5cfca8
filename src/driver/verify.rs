//! `hnnc verify`: check, plan, run the engine on every selected block of every spec, print
//! the table, write the report. Exit codes (architecture.md): 0 every block SAFE (a window
//! query: its window found), 1 some block UNSAFE, 3 some block UNKNOWN (a window query: NO
//! WINDOW; an interrupted block) and none UNSAFE, 2 a spec has errors.

use super::progress::{Display, ProgressMode};
use super::shard::ShardArg;
use super::stdio::{is_dash, spec_name, write_document};
use super::{EXIT_SPEC_ERRORS, Format, interrupt, print_diagnostics};
use crate::engine::{self, Progress, Verdict};
use crate::nn::Network;
use crate::plan::ReachPlan;
use crate::report::shard::ShardBlock;
use crate::report::{self, BlockReport, Report, num};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Exit code: some block is UNSAFE.
pub const EXIT_UNSAFE: u8 = 1;
/// Exit code: some block is UNKNOWN and none is UNSAFE.
pub const EXIT_UNKNOWN: u8 = 3;

/// Seconds per block when neither the block's `time limit` nor `--time-limit` says.
pub const DEFAULT_TIME_LIMIT_S: f64 = 300.0;

/// `--time-limit`: seconds per block, or `none`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeLimit {
    Seconds(f64),
    None,
}

/// Reads `--time-limit`: a positive number of seconds, or `none`.
pub fn parse_time_limit(s: &str) -> Result<TimeLimit, String> {
    if s == "none" {
        return Ok(TimeLimit::None);
    }
    match s.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(TimeLimit::Seconds(t)),
        _ => Err(format!("--time-limit takes a positive number of seconds or `none`, got {s}")),
    }
}

#[derive(Debug, Clone, Default)]
pub struct VerifyArgs {
    /// The report file; `-` is standard output (the human text then goes to standard error).
    pub report: Option<PathBuf>,
    pub only: Option<String>,
    pub jobs: Option<usize>,
    /// Overrides the block's `time limit` (default [`DEFAULT_TIME_LIMIT_S`]).
    pub time_limit: Option<TimeLimit>,
    pub progress: ProgressMode,
    /// Write one SVG figure per block into this folder (`docs/report.md`, "Plots").
    pub plot: Option<PathBuf>,
    /// The figure's axes, `X,Y` (states or `t`); default time and the first state.
    pub axes: Option<String>,
    /// After a counterexample, compute the reach sets anyway (`engine::Options`).
    pub flowpipe_always: bool,
    /// One figure, or one panel per mode (`--panels`).
    pub panels: report::plot::Panels,
    /// Run only this shard's top-level cells (`docs/distributed.md`).
    pub shard: Option<ShardArg>,
    /// Top-level cells per block of a sharded run (default: one per shard).
    pub shard_cells: Option<usize>,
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

/// A checked spec with the blocks to run and their networks.
pub(super) struct Prepared {
    /// As the output names it (`<stdin>` for `-`).
    pub name: String,
    pub blocks: Vec<(ReachPlan, Vec<Network>)>,
    /// Why no block was selected (`--only` matched none here), when none was.
    pub unmatched: Option<String>,
}

/// What a run produced for one spec, in source order: the blocks' reports, and in a
/// sharded run the cells this shard ran (a block with none of them is left out of both).
#[derive(Default)]
pub(super) struct Ran {
    pub blocks: Vec<(ReachPlan, BlockReport)>,
    pub shards: Vec<ShardBlock>,
}

/// How human text names a block (the table's `block` column).
pub fn display_name(plan: &ReachPlan) -> String {
    report::title(plan)
}

/// Checks `spec` and selects the blocks `args` asks for; no block is run yet.
pub(super) fn prepare(spec: &Path, args: &VerifyArgs) -> Result<Prepared, RunError> {
    if args.jobs == Some(0) {
        return Err(RunError::Message("--jobs takes a positive number of threads".into()));
    }
    let checked = super::run_check(spec);
    if !checked.diagnostics.is_empty() {
        print_diagnostics(&checked, Format::Human, true);
    }
    if checked.has_errors() {
        return Err(RunError::Spec);
    }
    let name = spec_name(spec);
    let file = crate::plan::build(&checked.model, &checked.sources, &name);
    let (selected, unmatched) = match crate::plan::select(&file.plans, args.only.as_deref(), Path::new(&name)) {
        Ok(s) => (s, None),
        Err(m) => (Vec::new(), Some(m)),
    };
    let mut blocks = Vec::new();
    for plan in selected {
        if args.plot.is_some() || args.axes.is_some() {
            report::plot::parse_axes(plan, args.axes.as_deref())
                .map_err(|e| RunError::Message(format!("`{}`: {e}", plan.label())))?;
        }
        let nets =
            crate::sim::load_networks(plan).map_err(|e| RunError::Message(format!("`{}`: {e}", plan.label())))?;
        blocks.push((plan.clone(), nets));
    }
    Ok(Prepared { name, blocks, unmatched })
}

/// The time limit a block runs with: `--time-limit`, else its `time limit`, else the
/// default; `None` for no limit.
pub(super) fn limit_of(plan: &ReachPlan, args: &VerifyArgs) -> Option<f64> {
    match args.time_limit {
        Some(TimeLimit::Seconds(s)) => Some(s),
        Some(TimeLimit::None) => None,
        None => Some(plan.settings.time_limit_s.unwrap_or(DEFAULT_TIME_LIMIT_S)),
    }
}

/// Runs one block, with its progress shown on `display`.
fn run_block(plan: &ReachPlan, nets: &[Network], args: &VerifyArgs, display: &Display) -> BlockReport {
    let (result, wall) = run_engine(plan, nets, args, display, limit_of(plan, args), None);
    report::block(plan, &result, wall)
}

/// The engine on one block (on the top-level cell `region` only, when given) with
/// `limit` seconds (`None`: no limit); the result and its wall-clock seconds.
pub(super) fn run_engine(
    plan: &ReachPlan,
    nets: &[Network],
    args: &VerifyArgs,
    display: &Display,
    limit: Option<f64>,
    region: Option<engine::Region<'_>>,
) -> (engine::BlockResult, f64) {
    let progress = Progress::default();
    let t0 = Instant::now();
    let done = AtomicBool::new(false);
    let result = std::thread::scope(|s| {
        if display.shows() {
            s.spawn(|| display.follow(plan, &progress, &done));
        }
        let opts = engine::Options {
            // Infinite: no deadline, whatever the block says (`--time-limit none`).
            time_limit_s: Some(limit.unwrap_or(f64::INFINITY)),
            progress: Some(&progress),
            interrupt: Some(&interrupt::INTERRUPTED),
            flowpipe_always: args.flowpipe_always,
            region,
        };
        let r = engine::verify(plan, nets, opts);
        done.store(true, Ordering::Relaxed);
        r
    });
    (result, t0.elapsed().as_secs_f64())
}

/// The blocks of one spec in source order; after Ctrl-C the blocks not yet started are
/// left out (the running one ends UNKNOWN, interrupted).
/// `first` is the index of the spec's first block among every spec's blocks (a sharded
/// run's parts number the plans so).
fn run_spec(prep: &Prepared, first: usize, args: &VerifyArgs, display: &Display) -> Ran {
    let mut out = Ran::default();
    for (j, (plan, nets)) in prep.blocks.iter().enumerate() {
        if interrupt::interrupted() {
            break;
        }
        match args.shard {
            None => out.blocks.push((plan.clone(), run_block(plan, nets, args, display))),
            Some(shard) => {
                let at = super::shard::Placed { spec: &prep.name, plan: first + j };
                if let Some((block, cells)) = super::shard::run_block(plan, nets, args, display, shard, at) {
                    out.blocks.push((plan.clone(), block));
                    out.shards.push(cells);
                }
            }
        }
    }
    out
}

/// Runs every spec, blocks of different specs in parallel on `--jobs` threads (the engine
/// shares the pool inside each block), and hands each spec's results to `done` in the
/// order of `preps` as soon as it and every earlier one have finished. `None` entries
/// (specs that could not be prepared) are handed on as `None`.
pub(super) fn run_all(
    preps: &[Option<Prepared>],
    args: &VerifyArgs,
    mut done: impl FnMut(usize, Option<Ran>),
) -> Result<(), String> {
    use rayon::prelude::*;
    interrupt::install();
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        builder = builder.num_threads(j);
    }
    let pool = builder.build().map_err(|e| format!("cannot start the worker threads: {e}"))?;
    let display = Display::new(args.progress);
    let (tx, rx) = std::sync::mpsc::channel::<(usize, Option<Ran>)>();
    std::thread::scope(|s| {
        let display = &display;
        s.spawn(move || {
            pool.install(|| {
                preps.par_iter().enumerate().for_each_with(tx, |tx, (i, p)| {
                    let first = preps[..i].iter().flatten().map(|p| p.blocks.len()).sum();
                    let _ = tx.send((i, p.as_ref().map(|p| run_spec(p, first, args, display))));
                })
            })
        });
        // In order: a finished spec waits for the earlier ones.
        let mut waiting: std::collections::BTreeMap<usize, Option<Ran>> = Default::default();
        let mut next = 0;
        for (i, r) in rx {
            waiting.insert(i, r);
            while let Some(r) = waiting.remove(&next) {
                done(next, r);
                next += 1;
            }
        }
    });
    Ok(())
}

/// The `.hnn` files of the path arguments: files as given, folders searched recursively
/// (in name order); `-` is standard input.
pub(super) fn spec_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    for p in paths {
        if is_dash(p) {
            files.push(p.clone());
            continue;
        }
        if !p.exists() {
            return Err(format!("`{}` does not exist", p.display()));
        }
        super::test::collect(p, 0, &mut files).map_err(|e| format!("cannot read `{}`: {e}", p.display()))?;
    }
    Ok(files)
}

pub fn verify(specs: &[PathBuf], args: &VerifyArgs) -> ExitCode {
    let fail = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_SPEC_ERRORS)
    };
    let files = match spec_files(specs) {
        Ok(f) if f.is_empty() => return fail("no .hnn file in the paths given".into()),
        Ok(f) => f,
        Err(m) => return fail(m),
    };
    let mut preps = Vec::new();
    for f in &files {
        match prepare(f, args) {
            Ok(p) => preps.push(Some(p)),
            Err(RunError::Spec) => return ExitCode::from(EXIT_SPEC_ERRORS),
            Err(RunError::Message(m)) => return fail(m),
        }
    }
    if preps.iter().flatten().all(|p| p.blocks.is_empty()) {
        let why = match (&preps[..], args.only.as_deref()) {
            ([Some(p)], _) => p.unmatched.clone().unwrap_or_else(|| format!("`{}` has no verify block", p.name)),
            (_, Some(o)) => format!("no verify block of the specs matches `{o}`"),
            (_, None) => "the specs have no verify block".into(),
        };
        return fail(why);
    }
    if args.shard.is_some() && args.report.is_none() {
        return fail("--shard needs --report FILE: the part's report is what `hnnc merge` reads".into());
    }
    let mut run: Vec<(String, Ran)> = Vec::new();
    let collected = run_all(&preps, args, |i, r| {
        if let (Some(Some(p)), Some(r)) = (preps.get(i), r) {
            run.push((p.name.clone(), r));
        }
    });
    if let Err(m) = collected {
        return fail(m);
    }
    // Every block names the spec as `specs` does.
    for (spec, r) in &mut run {
        for (_, b) in &mut r.blocks {
            b.spec = spec.clone();
        }
    }
    if let Some(dir) = &args.plot
        && let Err(m) = write_plots(run.iter().flat_map(|(_, r)| &r.blocks), dir, args)
    {
        return fail(m);
    }
    print_text(run.iter().flat_map(|(_, r)| &r.blocks).collect(), args.report.as_deref());
    if let Some(s) = args.shard {
        for sb in run.iter().flat_map(|(_, r)| &r.shards) {
            let cells: Vec<usize> = sb.cells.iter().map(|c| c.index).collect();
            let list = report::shard::index_list(&cells);
            eprintln!("shard {}/{}: `{}`: cells {list} of {}", s.index, s.count, sb.name, sb.total);
        }
    }
    let code = exit_code(run.iter().flat_map(|(_, r)| r.blocks.iter().map(|(_, b)| b)));
    if let Some(path) = &args.report {
        let specs: Vec<String> = preps.iter().flatten().map(|p| p.name.clone()).collect();
        let mut results = Vec::new();
        let mut cells = Vec::new();
        for (_, r) in run {
            results.extend(r.blocks.into_iter().map(|(_, b)| b));
            cells.extend(r.shards);
        }
        let shard = match args.shard {
            Some(s) => match super::shard::section(&preps, args, s, cells) {
                Ok(section) => Some(section),
                Err(m) => return fail(m),
            },
            None => None,
        };
        let doc = Report {
            format: "hnnc-report".into(),
            version: report::REPORT_VERSION,
            spec: specs.first().cloned().unwrap_or_default(),
            specs,
            results,
            shard,
            merged: None,
        };
        if let Err(m) = write_report(path, &doc) {
            return fail(m);
        }
    }
    ExitCode::from(code)
}

/// The exit code of a run from its blocks: [`EXIT_UNSAFE`] if one is UNSAFE, else
/// [`EXIT_UNKNOWN`] if one is UNKNOWN, else 0.
pub(super) fn exit_code<'a>(blocks: impl Iterator<Item = &'a BlockReport>) -> u8 {
    let verdicts: Vec<&str> = blocks.map(|b| b.verdict.as_str()).collect();
    let any = |v: Verdict| verdicts.contains(&v.to_string().as_str());
    if any(Verdict::Unsafe) {
        EXIT_UNSAFE
    } else if any(Verdict::Unknown) {
        EXIT_UNKNOWN
    } else {
        0
    }
}

/// Prints the table and the blocks' lines: on standard output, or on standard error when
/// the report goes there (`--report -`).
pub(super) fn print_text(run: Vec<&(ReachPlan, BlockReport)>, report: Option<&Path>) {
    let text = human_text(run);
    if report.is_some_and(is_dash) {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
}

/// Writes a report document to `path` (`-`: standard output).
pub(super) fn write_report(path: &Path, doc: &Report) -> Result<(), String> {
    let text = serde_json::to_string_pretty(doc).map_err(|e| format!("cannot serialise the report: {e}"))?;
    write_document(Some(path), &text)
}

/// The table, then per block its answer and reason, counterexample and windows.
fn human_text(run: Vec<&(ReachPlan, BlockReport)>) -> String {
    use std::fmt::Write as _;
    let owned: Vec<(ReachPlan, BlockReport)> = run.iter().map(|r| (*r).clone()).collect();
    let mut out = report::table(&owned);
    for (plan, b) in run {
        let _ = writeln!(out, "{}: {}: {}", report::title(plan), report::answer_text(plan, b), b.reason);
        if let Some(c) = &b.counterexample {
            let _ = writeln!(
                out,
                "  counterexample: initial {}, violates `{}` at t = {} s",
                num::values(&c.initial),
                c.unsafe_set,
                num::value(c.at)
            );
        }
        if let Some(w) = &b.window {
            // Certified windows print rounded inward: no more than the proof.
            let list = if b.windows.is_empty() { "none certified".into() } else { num::inward_list(&b.windows) };
            let _ = writeln!(out, "  safe windows of `{w}`: {list}");
        }
    }
    out
}

/// The figure file of a block: `DIR/NAME.svg` for a named block, else
/// `DIR/<planner>_on_<scenario>.svg` (`..._2.svg` for the second unnamed block of the pair).
pub fn plot_path(dir: &Path, plan: &ReachPlan) -> PathBuf {
    dir.join(format!("{}.svg", file_stem(plan)))
}

/// The block's name for file names: its name, or `<planner>_on_<scenario>[_k]`.
pub fn file_stem(plan: &ReachPlan) -> String {
    match (&plan.name, plan.index) {
        (Some(n), _) => n.clone(),
        (None, 1) => format!("{}_on_{}", plan.planner, plan.scenario),
        (None, k) => format!("{}_on_{}_{k}", plan.planner, plan.scenario),
    }
}

/// Samples [`PLOT_SAMPLES`] trajectories of every block (seed 0) and writes its figure.
pub(super) fn write_plots<'a>(
    blocks: impl Iterator<Item = &'a (ReachPlan, BlockReport)>,
    dir: &Path,
    args: &VerifyArgs,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        builder = builder.num_threads(j);
    }
    let pool = builder.build().map_err(|e| format!("cannot start the worker threads: {e}"))?;
    let blocks: Vec<&(ReachPlan, BlockReport)> = blocks.collect();
    // Every block's mode names: one colour per mode name across the figures.
    let modes: Vec<String> = blocks.iter().flat_map(|(_, b)| b.modes.iter().cloned()).collect();
    for (plan, block) in blocks {
        let name = format!("`{}`", plan.label());
        let axes = report::plot::parse_axes(plan, args.axes.as_deref()).map_err(|e| format!("{name}: {e}"))?;
        let nets = crate::sim::load_networks(plan).map_err(|e| format!("{name}: {e}"))?;
        let lp = crate::sim::Loop::new(plan, &nets).map_err(|e| format!("{name}: cannot simulate: {}", e.0))?;
        let keep = PLOT_SAMPLES as usize;
        let stats = pool.install(|| crate::sim::sample_block(&lp, PLOT_SAMPLES, 0, keep));
        let svg = report::plot::svg_in_spec(plan, block, &stats.kept, axes, args.panels, &modes)
            .map_err(|e| format!("{name}: {e}"))?;
        let path = plot_path(dir, plan);
        std::fs::write(&path, svg).map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
    }
    Ok(())
}
