//! `hnnc merge PART... [--report FILE] [--plot DIR]`: the parts of a sharded run
//! (`hnnc verify --shard K/N`) combined into one report, as if one run had verified the
//! whole sets (`docs/distributed.md`). Exit codes as `verify`; 2 when the parts do not
//! make one run (other plans or settings, a shard twice, a cell missing).

use super::EXIT_SPEC_ERRORS;
use super::verify::{VerifyArgs, exit_code, print_text, write_plots, write_report};
use crate::engine::shard::{owner, top_grid};
use crate::plan::ReachPlan;
use crate::report::shard::{Merged, MergedBlock, MergedCell, Missing, Shard, ShardCell, combine, digest, index_list};
use crate::report::{self, BlockReport, Report};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Default)]
pub struct MergeArgs {
    /// The merged report; `-` is standard output.
    pub report: Option<PathBuf>,
    /// Merge what is there: missing shards make their cells UNKNOWN instead of an error.
    pub partial: bool,
    /// Figures as `verify --plot` draws them (`axes`, `panels`, `jobs` as there).
    pub plot: Option<PathBuf>,
    pub axes: Option<String>,
    pub panels: report::plot::Panels,
    pub jobs: Option<usize>,
}

/// A part as read from its file.
struct Part {
    path: String,
    report: Report,
    shard: Shard,
}

pub fn merge(paths: &[PathBuf], args: &MergeArgs) -> ExitCode {
    let fail = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_SPEC_ERRORS)
    };
    let parts = match read_parts(paths) {
        Ok(p) => p,
        Err(m) => return fail(m),
    };
    let merged = guarded(|| {
        let (plans, doc) = combine_parts(&parts, args.partial)?;
        let run: Vec<(ReachPlan, BlockReport)> = plans.into_iter().zip(doc.results.iter().cloned()).collect();
        if let Some(dir) = &args.plot {
            let va = VerifyArgs {
                axes: args.axes.clone(),
                panels: args.panels,
                jobs: args.jobs,
                plot: Some(dir.clone()),
                ..VerifyArgs::default()
            };
            for (plan, _) in &run {
                report::plot::parse_axes(plan, args.axes.as_deref()).map_err(|e| format!("`{}`: {e}", plan.label()))?;
            }
            write_plots(run.iter(), dir, &va)?;
        }
        Ok((run, doc))
    });
    let (run, doc) = match merged {
        Ok(m) => m,
        Err(m) => return fail(m),
    };
    print_text(run.iter().collect(), args.report.as_deref());
    let code = exit_code(doc.results.iter());
    if let Some(path) = &args.report
        && let Err(m) = write_report(path, &doc)
    {
        return fail(m);
    }
    ExitCode::from(code)
}

/// Whether a part's cell box is exactly the grid's cell.
fn boxes_equal(a: &[[f64; 2]], b: &[crate::numeric::Interval]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x[0] == y.lo() && x[1] == y.hi())
}

/// Runs `f`; a panic (a part's plan that passed the checks of [`plan_shape_error`] and
/// is inconsistent all the same, which only a crafted file can be) becomes an error
/// instead of a backtrace.
fn guarded<T>(f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    std::panic::set_hook(hook);
    r.unwrap_or_else(|_| Err("a part holds a plan hnnc cannot use (was it written by another hnnc?)".into()))
}

/// Reads every part; each must be a report of a sharded run whose digest matches what
/// it holds.
fn read_parts(paths: &[PathBuf]) -> Result<Vec<Part>, String> {
    let mut parts = Vec::new();
    for p in paths {
        let path = p.display().to_string();
        let text = std::fs::read_to_string(p).map_err(|e| format!("cannot read `{path}`: {e}"))?;
        let report: Report =
            serde_json::from_str(&text).map_err(|e| format!("`{path}` is not an hnnc report (docs/report.md): {e}"))?;
        if report.format != "hnnc-report" || report.version != report::REPORT_VERSION {
            return Err(format!(
                "`{path}` is not an hnnc report of version {} (format `{}`, version {})",
                report::REPORT_VERSION,
                report.format,
                report.version
            ));
        }
        let Some(shard) = report.shard.clone() else {
            return Err(format!(
                "`{path}` is not a part of a sharded run (it has no `shard` field): write parts with \
                 `hnnc verify SPEC --shard K/N --report part-K.json`"
            ));
        };
        let own = digest(shard.cells, &shard.settings, &shard.plans)?;
        if own != shard.digest {
            return Err(format!("`{path}`: its digest does not match the plans it holds (the file was changed)"));
        }
        if shard.count == 0 || shard.index >= shard.count {
            return Err(format!("`{path}`: shard {} of {} does not exist", shard.index, shard.count));
        }
        if shard.count > super::shard::MAX_SHARD_CELLS {
            return Err(format!(
                "`{path}`: {} shards (hnnc makes at most {})",
                shard.count,
                super::shard::MAX_SHARD_CELLS
            ));
        }
        if !(1..=super::shard::MAX_SHARD_CELLS).contains(&shard.cells) {
            return Err(format!(
                "`{path}`: {} top-level cells per block (hnnc makes 1 to {})",
                shard.cells,
                super::shard::MAX_SHARD_CELLS
            ));
        }
        if let Some(bad) = shard.plans.iter().find_map(plan_shape_error) {
            return Err(format!("`{path}` holds a plan hnnc cannot use: {bad}"));
        }
        parts.push(Part { path, report, shard });
    }
    parts.sort_by_key(|p| p.shard.index);
    Ok(parts)
}

/// What makes a plan read from a part unusable: lengths and indices that a plan built by
/// hnnc always has consistent (a part is checked against its digest, but the digest
/// can be recomputed, so the plans are not trusted further than this).
fn plan_shape_error(plan: &ReachPlan) -> Option<String> {
    let ns = plan.system.states.len();
    let label = plan.label();
    if plan.setup.initial.len() != ns {
        return Some(format!("`{label}`: {} initial ranges for {ns} states", plan.setup.initial.len()));
    }
    if let Some(w) = plan.setup.windows.iter().find(|w| w.state >= ns) {
        return Some(format!("`{label}`: window `{}` is over state {} of {ns}", w.name, w.state));
    }
    let windows = plan.setup.windows.len();
    match &plan.settings.expect {
        Some(crate::check::model::Expectation::Window { window, .. })
        | Some(crate::check::model::Expectation::NoWindow { window, .. })
            if *window >= windows =>
        {
            Some(format!("`{label}`: its expectation names window {window} of {windows}"))
        }
        _ => None,
    }
}

/// Checks that the parts make one run and combines every block's cells; the plans and
/// the merged report.
fn combine_parts(parts: &[Part], partial: bool) -> Result<(Vec<ReachPlan>, Report), String> {
    let Some(first) = parts.first() else { return Err("no part given".into()) };
    for p in parts {
        if p.shard.digest != first.shard.digest || p.shard.count != first.shard.count {
            return Err(format!(
                "`{}` and `{}` are parts of different runs (other specs, blocks, networks or settings, or another \
                 number of shards): digests {} and {}, {} and {} shards",
                first.path, p.path, first.shard.digest, p.shard.digest, first.shard.count, p.shard.count
            ));
        }
    }
    for w in parts.windows(2) {
        if w[0].shard.index == w[1].shard.index {
            return Err(format!("`{}` and `{}` are both shard {}", w[0].path, w[1].path, w[0].shard.index));
        }
    }
    let count = first.shard.count;
    let given: Vec<usize> = parts.iter().map(|p| p.shard.index).collect();
    let absent: Vec<usize> = (0..count).filter(|k| !given.contains(k)).collect();
    if !absent.is_empty() && !partial {
        return Err(format!(
            "the parts of shard(s) {} of {count} are missing (give every part, or --partial to merge what is there)",
            index_list(&absent)
        ));
    }
    let mut results = Vec::new();
    let mut blocks = Vec::new();
    for (i, plan) in first.shard.plans.iter().enumerate() {
        let (report, block) = merge_block(parts, i, plan, &absent, partial)?;
        results.push(report);
        blocks.push(block);
    }
    let merged = Merged { count, parts: given, cells: first.shard.cells, digest: first.shard.digest.clone(), blocks };
    let doc = Report {
        format: "hnnc-report".into(),
        version: report::REPORT_VERSION,
        spec: first.report.spec.clone(),
        specs: first.report.specs.clone(),
        results,
        shard: None,
        merged: Some(merged),
    };
    Ok((first.shard.plans.clone(), doc))
}

/// One block: every cell of its grid from the part of the shard it belongs to, once.
fn merge_block(
    parts: &[Part],
    index: usize,
    plan: &ReachPlan,
    absent: &[usize],
    partial: bool,
) -> Result<(BlockReport, MergedBlock), String> {
    let shard = &parts[0].shard;
    let grid = top_grid(plan, shard.cells);
    let total = grid.cells.len();
    let name = plan.label();
    let mut found: BTreeMap<usize, (&ShardCell, usize)> = BTreeMap::new();
    for p in parts {
        // A block appears in a part only when the shard has cells of it.
        for sb in p.shard.blocks.iter().filter(|b| b.plan == index) {
            if sb.grid != grid.counts || sb.total != total {
                return Err(format!("`{}`: block `{name}` has another grid than its plan gives", p.path));
            }
            for c in &sb.cells {
                let Some(cell) = grid.cells.get(c.index) else {
                    return Err(format!("`{}`: block `{name}` has no cell {} (it has {total})", p.path, c.index));
                };
                if owner(c.index, shard.count) != p.shard.index || !boxes_equal(&c.bounds, cell) {
                    return Err(format!(
                        "`{}`: cell {} of block `{name}` is not shard {}'s cell (it belongs to shard {})",
                        p.path,
                        c.index,
                        p.shard.index,
                        owner(c.index, shard.count)
                    ));
                }
                if let Some((_, other)) = found.insert(c.index, (c, p.shard.index)) {
                    return Err(format!(
                        "cell {} of block `{name}` is in two parts (shards {other} and {})",
                        c.index, p.shard.index
                    ));
                }
            }
        }
    }
    let mut missing = Vec::new();
    for (i, cell) in grid.cells.iter().enumerate() {
        if found.contains_key(&i) {
            continue;
        }
        let k = owner(i, shard.count);
        let why = if absent.contains(&k) {
            format!("the part of shard {k} was not given")
        } else {
            format!("the part of shard {k} does not hold it (that run was interrupted)")
        };
        if !partial {
            return Err(format!("cell {i} of block `{name}` is missing: {why}"));
        }
        missing.push(Missing { index: i, bounds: cell.iter().map(|b| [b.lo(), b.hi()]).collect(), why });
    }
    let cells: Vec<&ShardCell> = found.values().map(|(c, _)| *c).collect();
    let mut report = combine(plan, total, &cells, &missing);
    if let Some(spec) =
        parts.iter().find_map(|p| p.shard.blocks.iter().find(|b| b.plan == index).map(|b| b.spec.clone()))
    {
        report.spec = spec;
    }
    let mut listed: Vec<MergedCell> = found
        .iter()
        .map(|(i, (c, k))| MergedCell { index: *i, shard: *k, verdict: c.report.verdict.clone() })
        .collect();
    listed.extend(missing.iter().map(|m| MergedCell {
        index: m.index,
        shard: owner(m.index, shard.count),
        verdict: "missing".into(),
    }));
    listed.sort_by_key(|c| c.index);
    let block = MergedBlock { spec: report.spec.clone(), name, total, cells: listed };
    Ok((report, block))
}
