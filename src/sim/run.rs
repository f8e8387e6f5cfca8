//! Sampling a whole verify block in parallel, the `simulate` command, and the
//! trajectory file.

use super::closed::{DIVERGED, DONE, Kind, Loop, Record, Steps, VIOLATED, Violation};
use super::prog::LANES;
use super::sample::Sampler;
use crate::plan::ReachPlan;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::process::ExitCode;

/// Trajectories per block written to `--out`.
pub const MAX_WRITTEN: usize = 100;

/// A violating sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    pub index: u64,
    /// The sampled point: states then parameters.
    pub start: Vec<f64>,
    pub violation: Violation,
}

/// A sampled trajectory, for the trajectory file.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    pub index: u64,
    pub start: Vec<f64>,
    pub record: Record,
    pub violation: Option<Violation>,
    /// When the trajectory stopped as diverged, the time it did.
    pub diverged: Option<f64>,
}

/// What sampling one block found.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockStats {
    pub samples: u64,
    pub violations: u64,
    pub goals: u64,
    /// Trajectories stopped as diverged (never violations).
    pub diverged: u64,
    /// RK4 sub-steps taken (nothing for a flow polynomial in time).
    pub steps: Steps,
    /// The violating sample of smallest index.
    pub first: Option<Found>,
    /// Per mode: trajectories that used it at least once.
    pub modes: Vec<u64>,
    /// The first `keep` trajectories, by sample index.
    pub kept: Vec<Sampled>,
}

impl BlockStats {
    fn empty(modes: usize) -> BlockStats {
        BlockStats {
            samples: 0,
            violations: 0,
            goals: 0,
            diverged: 0,
            steps: Steps::default(),
            first: None,
            modes: vec![0; modes],
            kept: Vec::new(),
        }
    }

    fn merge(mut self, o: BlockStats) -> BlockStats {
        self.samples += o.samples;
        self.violations += o.violations;
        self.goals += o.goals;
        self.diverged += o.diverged;
        self.steps = self.steps.merge(o.steps);
        self.first = match (self.first, o.first) {
            (Some(a), Some(b)) => Some(if a.index <= b.index { a } else { b }),
            (a, b) => a.or(b),
        };
        self.modes.iter_mut().zip(&o.modes).for_each(|(a, b)| *a += b);
        self.kept.extend(o.kept);
        self.kept.sort_by_key(|s| s.index);
        self
    }
}

/// Simulates `samples` trajectories of the loop (sample order of [`Sampler`]), in
/// batches of [`LANES`] spread over rayon's threads. Deterministic for a seed: the result
/// does not depend on the thread count.
pub fn sample_block(lp: &Loop, samples: u64, seed: u64, keep: usize) -> BlockStats {
    let sampler = Sampler::new(lp.sample_box.clone(), seed);
    let dim = sampler.dim();
    let nb = samples.div_ceil(LANES as u64);
    let nmodes = lp.mode_names.len();
    (0..nb)
        .into_par_iter()
        .fold(
            || (lp.batch(), vec![0.0; LANES * dim], BlockStats::empty(nmodes)),
            |(mut b, mut starts, mut acc), bi| {
                let first = bi * LANES as u64;
                let n = ((samples - first) as usize).min(LANES);
                for l in 0..n {
                    sampler.point(first + l as u64, &mut starts[l * dim..(l + 1) * dim]);
                }
                let mut recs = if (first as usize) < keep { Some(vec![Record::default(); LANES]) } else { None };
                lp.run(&mut b, &starts[..n * dim], n, false, recs.as_deref_mut());
                acc.samples += n as u64;
                for l in 0..n {
                    match b.status[l] {
                        VIOLATED => {
                            acc.violations += 1;
                            let index = first + l as u64;
                            if acc.first.as_ref().is_none_or(|f| index < f.index) {
                                if let Some(v) = &b.violation[l] {
                                    acc.first = Some(Found {
                                        index,
                                        start: starts[l * dim..(l + 1) * dim].to_vec(),
                                        violation: v.clone(),
                                    });
                                }
                            }
                        }
                        DONE => acc.goals += 1,
                        DIVERGED => acc.diverged += 1,
                        _ => {}
                    }
                    acc.steps = acc.steps.merge(b.steps[l]);
                    for (m, c) in acc.modes.iter_mut().enumerate().take(64) {
                        *c += (b.used[l] >> m) & 1;
                    }
                }
                if let Some(recs) = recs {
                    for (l, record) in recs.into_iter().enumerate().take(n) {
                        let index = first + l as u64;
                        if (index as usize) < keep {
                            acc.kept.push(Sampled {
                                index,
                                start: starts[l * dim..(l + 1) * dim].to_vec(),
                                record,
                                violation: b.violation[l].clone(),
                                diverged: b.diverged[l],
                            });
                        }
                    }
                }
                (b, starts, acc)
            },
        )
        .map(|(_, _, acc)| acc)
        .reduce(|| BlockStats::empty(nmodes), BlockStats::merge)
}

/// Re-simulates one start alone, recording it.
pub fn replay(lp: &Loop, start: &[f64]) -> (Record, Option<Violation>) {
    let mut b = lp.batch();
    let mut rec = vec![Record::default(); LANES];
    lp.run(&mut b, start, 1, false, Some(&mut rec));
    let v = if b.status[0] == VIOLATED { b.violation[0].clone() } else { None };
    (rec.swap_remove(0), v)
}

/// The name of what a violation violated.
pub fn violated_set(lp: &Loop, k: Kind) -> (&'static str, String) {
    match k {
        Kind::Unsafe(i) => ("unsafe", lp.unsafe_sets.get(i).map_or_else(String::new, |s| s.name.clone())),
        Kind::Reach(i) => ("reach", lp.reach.get(i).map_or_else(String::new, |s| s.1.name.clone())),
    }
}

#[derive(Debug, Serialize)]
struct TrajFile {
    format: &'static str,
    version: u32,
    spec: String,
    blocks: Vec<TrajBlock>,
}

#[derive(Debug, Serialize)]
struct TrajBlock {
    planner: String,
    scenario: String,
    states: Vec<String>,
    params: Vec<String>,
    modes: Vec<String>,
    integration: String,
    samples: u64,
    seed: u64,
    violations: u64,
    diverged: u64,
    trajectories: Vec<TrajOut>,
}

#[derive(Debug, Serialize)]
struct TrajOut {
    sample: u64,
    initial: Vec<f64>,
    params: Vec<f64>,
    modes: Vec<String>,
    times: Vec<f64>,
    states: Vec<Vec<f64>>,
    violation: Option<ViolOut>,
    diverged: Option<DivOut>,
}

#[derive(Debug, Serialize)]
struct DivOut {
    at: f64,
}

#[derive(Debug, Serialize)]
struct ViolOut {
    kind: &'static str,
    set: String,
    at: f64,
    state: Vec<f64>,
}

fn viol_out(lp: &Loop, v: &Violation) -> ViolOut {
    let (kind, set) = violated_set(lp, v.kind);
    ViolOut { kind, set, at: v.at, state: v.state.clone() }
}

/// Networks of a plan, read from disk (paths are already resolved against the spec).
pub fn load_networks(plan: &ReachPlan) -> Result<Vec<crate::nn::Network>, String> {
    use crate::check::netfile::{NetFormat, ReachnnActivation, read_network};
    plan.networks
        .iter()
        .map(|n| {
            let bytes = std::fs::read(&n.path).map_err(|e| format!("cannot read network `{}`: {e}", n.path))?;
            let act = match (n.format, n.activations.first(), n.activations.last()) {
                (NetFormat::Reachnn, Some(h), Some(o)) => Some(ReachnnActivation { hidden: *h, output: *o }),
                _ => None,
            };
            let file = read_network(&bytes, n.format, act).map_err(|e| format!("network `{}`: {e}", n.path))?;
            Ok(crate::nn::Network::from(&file))
        })
        .collect()
}

fn fmt_point(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
    format!("[{}]", parts.join(", "))
}

/// `hnnc simulate SPEC --samples N [--seed S] [--only NAME] [--out FILE]`: samples every
/// verify block (or the one whose planner, scenario or `planner on scenario` is NAME).
/// Exit 1 when a block has a violation, 0 otherwise, 2 when the spec has errors or
/// cannot be simulated.
pub fn simulate_command(spec: &Path, samples: u64, seed: u64, only: Option<&str>, out: Option<&Path>) -> ExitCode {
    use crate::diag::render_terminal;
    use std::io::IsTerminal;
    const SPEC_ERRORS: u8 = 2;
    let checked = crate::check::check_file(spec, &crate::check::DiskFiles, &crate::check::Options::from_env());
    if !checked.diagnostics.is_empty() {
        let colour = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
        eprint!("{}", render_terminal(&checked.sources, &checked.diagnostics, colour));
    }
    if checked.has_errors() {
        let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        eprintln!("error: {errors} error(s), {} warning(s); nothing was simulated", checked.diagnostics.len() - errors);
        return ExitCode::from(SPEC_ERRORS);
    }
    let plans = crate::plan::build(&checked.model, &checked.sources, &spec.display().to_string());
    let selected = match crate::plan::select(&plans.plans, only, spec) {
        Ok(s) if !s.is_empty() => s,
        Ok(_) => {
            eprintln!("error: `{}` has no verify block", spec.display());
            return ExitCode::from(SPEC_ERRORS);
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(SPEC_ERRORS);
        }
    };
    let mut any = false;
    let mut blocks = Vec::new();
    for plan in selected {
        let name = format!("{} on {}", plan.planner, plan.scenario);
        let lp = match load_networks(plan).and_then(|n| Loop::new(plan, &n).map_err(|e| e.to_string())) {
            Ok(lp) => lp,
            Err(e) => {
                eprintln!("error: `{name}`: {e}");
                return ExitCode::from(SPEC_ERRORS);
            }
        };
        let keep = if out.is_some() { MAX_WRITTEN } else { 0 };
        let t0 = std::time::Instant::now();
        let stats = sample_block(&lp, samples, seed, keep);
        let secs = t0.elapsed().as_secs_f64();
        any |= stats.violations > 0;
        let sampler = Sampler::new(lp.sample_box.clone(), seed);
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
            let (initial, params) = f.start.split_at(lp.states);
            let p = if params.is_empty() { String::new() } else { format!(", parameters {}", fmt_point(params)) };
            println!(
                "  first counterexample: sample {}, initial {}{p}: {kind} `{set}` at t = {} s, state {}",
                f.index,
                fmt_point(initial),
                f.violation.at,
                fmt_point(&f.violation.state)
            );
        }
        if !lp.mode_names.is_empty() {
            let m: Vec<String> = lp.mode_names.iter().zip(&stats.modes).map(|(n, c)| format!("{n} {c}")).collect();
            println!("  modes (trajectories that used each): {}", m.join(", "));
        }
        println!(
            "  throughput: {:.3e} trajectories/s ({} in {:.3} s, {} threads)",
            stats.samples as f64 / secs.max(1e-9),
            stats.samples,
            secs,
            rayon::current_num_threads()
        );
        if out.is_some() {
            blocks.push(trajectory_block(&lp, plan, &stats, samples, seed));
        }
    }
    if let Some(path) = out {
        let file = TrajFile { format: "hnnc-trajectories", version: 1, spec: spec.display().to_string(), blocks };
        let text = match serde_json::to_string_pretty(&file) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: cannot serialise the trajectories: {e}");
                return ExitCode::from(SPEC_ERRORS);
            }
        };
        if let Err(e) = std::fs::write(path, text + "\n") {
            eprintln!("error: cannot write `{}`: {e}", path.display());
            return ExitCode::from(SPEC_ERRORS);
        }
    }
    if any { ExitCode::from(1) } else { ExitCode::SUCCESS }
}

fn trajectory_block(lp: &Loop, plan: &ReachPlan, stats: &BlockStats, samples: u64, seed: u64) -> TrajBlock {
    TrajBlock {
        planner: plan.planner.clone(),
        scenario: plan.scenario.clone(),
        states: lp.state_names.clone(),
        params: plan.system.params.iter().map(|p| p.name.clone()).collect(),
        modes: lp.mode_names.clone(),
        integration: lp.integration_used(&stats.steps),
        samples,
        seed,
        violations: stats.violations,
        diverged: stats.diverged,
        trajectories: stats
            .kept
            .iter()
            .map(|s| {
                let (initial, params) = s.start.split_at(lp.states.min(s.start.len()));
                TrajOut {
                    sample: s.index,
                    initial: initial.to_vec(),
                    params: params.to_vec(),
                    modes: s.record.modes.iter().map(|m| lp.mode_names.get(*m).cloned().unwrap_or_default()).collect(),
                    times: s.record.times.clone(),
                    states: s.record.states.clone(),
                    violation: s.violation.as_ref().map(|v| viol_out(lp, v)),
                    diverged: s.diverged.map(|at| DivOut { at }),
                }
            })
            .collect(),
    }
}
