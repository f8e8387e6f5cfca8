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
    /// Replay the counterexamples of this report instead of sampling.
    pub replay: Option<PathBuf>,
}

/// The density figure of a block: `DIR/<planner>_on_<scenario>_density.svg` (the verify
/// figure's name with `_density`).
pub fn density_path(dir: &Path, plan: &ReachPlan) -> PathBuf {
    dir.join(format!("{}_density.svg", super::verify::file_stem(plan)))
}

/// A point in human text: rounded like every number there (`numeric::show`).
fn fmt_point(v: &[f64]) -> String {
    crate::numeric::show::values(v)
}

/// `--replay REPORT`: each selected block's counterexample in the report, simulated from
/// its initial state, parameters and signals exactly as recorded; exit 1 when one
/// violates again, 0 when none does, 2 when the report cannot be read or does not fit.
fn replay_report(report: &Path, selected: &[&ReachPlan]) -> ExitCode {
    let fail = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_SPEC_ERRORS)
    };
    let text = match std::fs::read_to_string(report) {
        Ok(t) => t,
        Err(e) => return fail(format!("cannot read `{}`: {e}", report.display())),
    };
    let doc: serde_json::Value = match serde_json::from_str(&text) {
        Ok(d) => d,
        Err(e) => return fail(format!("`{}` is not a report: {e}", report.display())),
    };
    let mut any = false;
    for plan in selected {
        let name = format!("{} on {}", plan.planner, plan.scenario);
        let result = doc["results"].as_array().into_iter().flatten().find(|r| {
            r["planner"].as_str() == Some(plan.planner.as_str())
                && r["scenario"].as_str() == Some(plan.scenario.as_str())
        });
        let Some(c) = result.and_then(|r| r.get("counterexample")).filter(|c| c.is_object()) else {
            println!("{name}\n  no counterexample in the report");
            continue;
        };
        let lp = match load_networks(plan).and_then(|n| Loop::new(plan, &n).map_err(|e| e.to_string())) {
            Ok(lp) => lp,
            Err(e) => return fail(format!("`{name}`: {e}")),
        };
        let start = match start_of(&lp, c) {
            Ok(s) => s,
            Err(e) => return fail(format!("`{name}`: the report's counterexample {e}")),
        };
        let (_, violation) = crate::sim::replay(&lp, &start);
        println!("{name}");
        match violation {
            Some(v) => {
                any = true;
                let (kind, set) = violated_set(&lp, v.kind);
                let at = crate::numeric::show::value(v.at);
                println!("  replayed: {kind} `{set}` at t = {at} s, state {}", fmt_point(&v.state));
            }
            None => println!("  replayed: no violation"),
        }
    }
    if any { ExitCode::from(1) } else { ExitCode::SUCCESS }
}

/// The simulator's start vector of a report's counterexample: initial state, parameters,
/// then its signals in the loop's layout.
fn start_of(lp: &Loop, c: &serde_json::Value) -> Result<Vec<f64>, String> {
    let numbers = |v: &serde_json::Value, what: &str| -> Result<Vec<f64>, String> {
        v.as_array()
            .map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect::<Vec<f64>>())
            .filter(|a: &Vec<f64>| v.as_array().is_some_and(|b| b.len() == a.len()))
            .ok_or_else(|| format!("has no numbers for {what}"))
    };
    let initial = numbers(&c["initial"], "`initial`")?;
    let params = if c["params"].is_null() { Vec::new() } else { numbers(&c["params"], "`params`")? };
    let sig = &lp.signals;
    if initial.len() != lp.states || params.len() != sig.real_params {
        return Err(format!(
            "has {} states and {} parameters, the block {} and {}",
            initial.len(),
            params.len(),
            lp.states,
            sig.real_params
        ));
    }
    let mut start = initial;
    start.extend(params);
    start.resize(lp.sample_box.len(), 0.0);
    let pieces = c["signals"]["pieces"].as_u64().unwrap_or(1) as usize;
    if sig.disturbances > 0 && pieces != sig.pieces {
        return Err(format!("has {pieces} pieces per period, the simulator {}", sig.pieces));
    }
    for (q, n) in lp.noise_names.iter().enumerate() {
        let v = numbers(&c["signals"]["noise"][n], &format!("noise `{n}`"))?;
        for k in 0..sig.steps {
            start[sig.noise(k, q)] = *v.get(k).ok_or_else(|| format!("has too few values of noise `{n}`"))?;
        }
    }
    for (j, n) in lp.disturbance_names.iter().enumerate() {
        let v = numbers(&c["signals"]["disturbance"][n], &format!("disturbance `{n}`"))?;
        for i in 0..sig.steps * sig.pieces {
            let x = *v.get(i).ok_or_else(|| format!("has too few values of disturbance `{n}`"))?;
            start[sig.disturbance(i / sig.pieces, i % sig.pieces, j)] = x;
        }
    }
    Ok(start)
}

/// How many of the block's sampled trajectories (the same starts) meet window `i`'s
/// avoided set with its state in `[lo, hi]`: the samples that refute `expect window [lo,
/// hi]` (and support `expect no window [lo, hi]`), checked as an unsafe set is.
fn window_hits(
    plan: &ReachPlan,
    nets: &[crate::nn::Network],
    i: usize,
    lo: f64,
    hi: f64,
    samples: u64,
    seed: u64,
) -> Result<u64, String> {
    let mut query = plan.clone();
    query.setup.unsafe_sets = vec![plan.setup.windows[i].avoided_within(lo, hi, plan.system.states.len())];
    let lp = Loop::new(&query, nets).map_err(|e| e.to_string())?;
    Ok(sample_block(&lp, samples, seed, 0).violations)
}

pub fn simulate(spec: &Path, args: &SimulateArgs) -> ExitCode {
    use crate::diag::render_terminal;
    let fail = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_SPEC_ERRORS)
    };
    let checked = crate::check::check_file(spec, &crate::check::DiskFiles, &super::check_options());
    if !checked.diagnostics.is_empty() {
        let colour = super::colour_stderr();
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
    if let Some(report) = &args.replay {
        return replay_report(report, &selected);
    }
    let (samples, seed) = (args.samples, args.seed);
    let mut any = false;
    let mut blocks = Vec::new();
    for (plan, axes) in selected.into_iter().zip(axes) {
        let name = format!("{} on {}", plan.planner, plan.scenario);
        // Read once: the window query below compiles a second loop from the same networks.
        let loaded = load_networks(plan).and_then(|n| Loop::new(plan, &n).map(|lp| (n, lp)).map_err(|e| e.to_string()));
        let (nets, lp) = match loaded {
            Ok(l) => l,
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
                crate::numeric::show::value(f.violation.at),
                fmt_point(&f.violation.state)
            );
        }
        if let Some((i, lo, hi)) = plan.queried_window() {
            match window_hits(plan, &nets, i, lo, hi, samples, seed) {
                Ok(n) => println!(
                    "  window `{}` [{}, {}]: {n} trajectories meet its avoided set there",
                    plan.setup.windows[i].name,
                    crate::numeric::show::written(lo),
                    crate::numeric::show::written(hi)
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
