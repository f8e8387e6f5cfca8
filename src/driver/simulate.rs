//! `hnnc simulate`: sample every selected verify block, print what the samples found,
//! write the trajectory file (`--out`) and the density figures (`--plot`). Exit 1 when a
//! block has a violation, 0 otherwise, 2 when the spec has errors or cannot be simulated.

use super::EXIT_SPEC_ERRORS;
use crate::plan::ReachPlan;
use crate::report::plot::{self, density};
use crate::sim::{Loop, MAX_WRITTEN, Sampler, load_networks, sample_block, trajectory_block, violated_set};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Clone, Default)]
pub struct SimulateArgs {
    pub samples: u64,
    pub seed: u64,
    pub only: Option<String>,
    /// Write the first trajectories of every block to this JSON file.
    pub out: Option<PathBuf>,
    /// Write one density figure per block into this folder.
    pub plot: Option<PathBuf>,
    /// The figure's axes, `X,Y` (states or `t`); default time and the first state.
    pub axes: Option<String>,
}

/// The density figure of a block: `DIR/<planner>_on_<scenario>_density.svg` (the verify
/// figure's name with `_density`).
pub fn density_path(dir: &Path, plan: &ReachPlan) -> PathBuf {
    dir.join(format!("{}_on_{}_density.svg", plan.planner, plan.scenario))
}

fn fmt_point(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
    format!("[{}]", parts.join(", "))
}

/// How many of the block's sampled trajectories (the same starts) meet window `i`'s
/// avoided set with its state in `[lo, hi]`: the samples that refute `expect window [lo,
/// hi]` (and support `expect no window [lo, hi]`), checked as an unsafe set is.
fn window_hits(plan: &ReachPlan, i: usize, lo: f64, hi: f64, samples: u64, seed: u64) -> Result<u64, String> {
    let mut query = plan.clone();
    query.setup.unsafe_sets = vec![plan.setup.windows[i].avoided_within(lo, hi, plan.system.states.len())];
    let lp = load_networks(&query).and_then(|n| Loop::new(&query, &n).map_err(|e| e.to_string()))?;
    Ok(sample_block(&lp, samples, seed, 0).violations)
}

pub fn simulate(spec: &Path, args: &SimulateArgs) -> ExitCode {
    use crate::diag::render_terminal;
    use std::io::IsTerminal;
    let fail = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_SPEC_ERRORS)
    };
    let checked = crate::check::check_file(spec, &crate::check::DiskFiles, &crate::check::Options::from_env());
    if !checked.diagnostics.is_empty() {
        let colour = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
        eprint!("{}", render_terminal(&checked.sources, &checked.diagnostics, colour));
    }
    if checked.has_errors() {
        let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        eprintln!("error: {errors} error(s), {} warning(s); nothing was simulated", checked.diagnostics.len() - errors);
        return ExitCode::from(EXIT_SPEC_ERRORS);
    }
    let plans = crate::plan::build(&checked.model, &checked.sources, &spec.display().to_string());
    let selected = match crate::plan::select(&plans.plans, args.only.as_deref(), spec) {
        Ok(s) if !s.is_empty() => s,
        Ok(_) => return fail(format!("`{}` has no verify block", spec.display())),
        Err(e) => return fail(e),
    };
    // Every block's axes are checked before any block is sampled.
    let mut axes = Vec::new();
    for plan in &selected {
        let ns = plan.system.states.len();
        match plot::parse_axes(plan, args.axes.as_deref()) {
            Ok(a) if [a.0, a.1].iter().any(|x| matches!(x, plot::Axis::State(i) if *i >= ns)) => {
                return fail(format!(
                    "`{} on {}`: --axes: a parameter is drawn by `hnnc verify --plot`; density figures are over                      states and time",
                    plan.planner, plan.scenario
                ));
            }
            Ok(a) => axes.push(a),
            Err(e) => return fail(format!("`{} on {}`: {e}", plan.planner, plan.scenario)),
        }
    }
    if let Some(dir) = &args.plot
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        return fail(format!("cannot create `{}`: {e}", dir.display()));
    }
    let (samples, seed) = (args.samples, args.seed);
    let mut any = false;
    let mut blocks = Vec::new();
    for (plan, axes) in selected.into_iter().zip(axes) {
        let name = format!("{} on {}", plan.planner, plan.scenario);
        let lp = match load_networks(plan).and_then(|n| Loop::new(plan, &n).map_err(|e| e.to_string())) {
            Ok(lp) => lp,
            Err(e) => return fail(format!("`{name}`: {e}")),
        };
        let keep = if args.out.is_some() { MAX_WRITTEN } else { 0 };
        let t0 = std::time::Instant::now();
        let (stats, dens) = match &args.plot {
            Some(_) => {
                let (s, d) = density::sample(plan, &lp, axes, samples, seed, keep);
                (s, Some(d))
            }
            None => (sample_block(&lp, samples, seed, keep), None),
        };
        let secs = t0.elapsed().as_secs_f64();
        any |= stats.violations > 0;
        let sampler = Sampler::with_signals(lp.sample_box.clone(), seed, lp.signals.offset);
        println!("{name}");
        println!("  integration: {}", lp.integration_used(&stats.steps));
        println!(
            "  samples: {} (corners {}, then the centre, then uniform with seed {seed})",
            stats.samples,
            sampler.corners.min(stats.samples)
        );
        println!("  violations: {}; goals reached: {}; diverged: {}", stats.violations, stats.goals, stats.diverged);
        if let Some(f) = &stats.first {
            let (kind, set) = violated_set(&lp, f.violation.kind);
            let (initial, params, _) = lp.split_start(&f.start);
            let p = if params.is_empty() { String::new() } else { format!(", parameters {}", fmt_point(params)) };
            println!(
                "  first counterexample: sample {}, initial {}{p}: {kind} `{set}` at t = {} s, state {}",
                f.index,
                fmt_point(initial),
                f.violation.at,
                fmt_point(&f.violation.state)
            );
        }
        if let Some((i, lo, hi)) = plan.queried_window() {
            match window_hits(plan, i, lo, hi, samples, seed) {
                Ok(n) => println!(
                    "  window `{}` [{lo}, {hi}]: {n} trajectories meet its avoided set there",
                    plan.setup.windows[i].name
                ),
                Err(e) => return fail(format!("`{name}`: {e}")),
            }
        }
        if !lp.mode_names.is_empty() {
            let m: Vec<String> = lp.mode_names.iter().zip(&stats.modes).map(|(n, c)| format!("{n} {c}")).collect();
            println!("  modes (trajectories that used each): {}", m.join(", "));
        }
        // With a density figure, every pass counts (the range pass and the grid passes).
        let (simulated, passes) = match &dens {
            Some(d) => (d.simulated, format!("; {} passes for the density figure", d.passes)),
            None => (stats.samples, String::new()),
        };
        println!(
            "  throughput: {:.3e} trajectories/s ({simulated} in {secs:.3} s, {} threads{passes})",
            simulated as f64 / secs.max(1e-9),
            rayon::current_num_threads()
        );
        if let (Some(dir), Some(d)) = (&args.plot, &dens) {
            let path = density_path(dir, plan);
            let text = match density::svg(plan, d, stats.samples, stats.violations) {
                Ok(t) => t,
                Err(e) => return fail(format!("`{name}`: {e}")),
            };
            if let Err(e) = std::fs::write(&path, text) {
                return fail(format!("cannot write `{}`: {e}", path.display()));
            }
            println!(
                "  density figure: {} ({} x {} cells, {} trajectories drawn, {} violating as lines)",
                path.display(),
                d.grid().nx,
                d.grid().ny,
                d.drawn,
                d.violators.len()
            );
        }
        if args.out.is_some() {
            blocks.push(trajectory_block(&lp, plan, &stats, samples, seed));
        }
    }
    if let Some(path) = &args.out {
        let text = match crate::sim::trajectory_file(&spec.display().to_string(), blocks) {
            Ok(t) => t,
            Err(e) => return fail(e),
        };
        if let Err(e) = std::fs::write(path, text) {
            return fail(format!("cannot write `{}`: {e}", path.display()));
        }
    }
    if any { ExitCode::from(1) } else { ExitCode::SUCCESS }
}
