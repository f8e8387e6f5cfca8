//! Sampling a whole verify block in parallel (with a sink per job for what needs every
//! trajectory, such as the density figure), and the trajectory file of `hnnc simulate`
//! (the command itself is `driver::simulate`).

use super::closed::{DIVERGED, DONE, Kind, Loop, Record, Signals, Steps, VIOLATED, Violation};
use super::prog::LANES;
use super::sample::Sampler;
use crate::plan::ReachPlan;
use rayon::prelude::*;
use serde::Serialize;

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

/// What a sampling pass does with each trajectory besides the statistics (the density
/// figure of `hnnc simulate --plot`): one sink per rayon job, combined by `merge`. For
/// the result to be the same with any thread count, `path` must depend on its arguments
/// only and `merge` must be order-independent (sums, minima, the smallest indices).
pub trait PathSink: Send + Sized {
    /// Whether the records are needed (trajectories are recorded only then).
    fn wants_paths(&self) -> bool;
    /// One trajectory: its sample index, its record (the state at every control step, then
    /// the last state: goal, horizon or violation point) and its violation.
    fn path(&mut self, index: u64, record: &Record, violation: Option<&Violation>);
    fn merge(self, other: Self) -> Self;
}

/// No sink: statistics only.
impl PathSink for () {
    fn wants_paths(&self) -> bool {
        false
    }
    fn path(&mut self, _: u64, _: &Record, _: Option<&Violation>) {}
    fn merge(self, _: ()) {}
}

/// Simulates `samples` trajectories of the loop (sample order of [`Sampler`]), in
/// batches of [`LANES`] spread over rayon's threads. Deterministic for a seed: the result
/// does not depend on the thread count.
pub fn sample_block(lp: &Loop, samples: u64, seed: u64, keep: usize) -> BlockStats {
    sample_block_into(lp, samples, seed, keep, &|| ()).0
}

/// [`sample_block`], also feeding every trajectory to a sink made by `sink` (one per
/// rayon job); memory does not grow with `samples` beyond what the sinks keep.
pub fn sample_block_into<S: PathSink>(
    lp: &Loop,
    samples: u64,
    seed: u64,
    keep: usize,
    sink: &(dyn Fn() -> S + Sync),
) -> (BlockStats, S) {
    let sampler = Sampler::with_signals(lp.sample_box.clone(), seed, lp.signals.offset);
    let dim = sampler.dim();
    let nb = samples.div_ceil(LANES as u64);
    let nmodes = lp.mode_names.len();
    (0..nb)
        .into_par_iter()
        .fold(
            || (lp.batch(), vec![0.0; LANES * dim], BlockStats::empty(nmodes), sink(), Vec::new()),
            |(mut b, mut starts, mut acc, mut out, mut recs), bi| {
                let first = bi * LANES as u64;
                let n = ((samples - first) as usize).min(LANES);
                for l in 0..n {
                    sampler.point(first + l as u64, &mut starts[l * dim..(l + 1) * dim]);
                }
                let record = (first as usize) < keep || out.wants_paths();
                if record && recs.is_empty() {
                    recs = vec![Record::default(); LANES];
                }
                lp.run(&mut b, &starts[..n * dim], n, false, if record { Some(&mut recs[..]) } else { None });
                acc.samples += n as u64;
                for l in 0..n {
                    match b.status[l] {
                        VIOLATED => {
                            acc.violations += 1;
                            let index = first + l as u64;
                            if acc.first.as_ref().is_none_or(|f| index < f.index)
                                && let Some(v) = &b.violation[l]
                            {
                                acc.first = Some(Found {
                                    index,
                                    start: starts[l * dim..(l + 1) * dim].to_vec(),
                                    violation: v.clone(),
                                });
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
                if record {
                    for (l, rec) in recs.iter().enumerate().take(n) {
                        let index = first + l as u64;
                        let violation = if b.status[l] == VIOLATED { b.violation[l].as_ref() } else { None };
                        if out.wants_paths() {
                            out.path(index, rec, violation);
                        }
                        if (index as usize) < keep {
                            acc.kept.push(Sampled {
                                index,
                                start: starts[l * dim..(l + 1) * dim].to_vec(),
                                record: rec.clone(),
                                violation: b.violation[l].clone(),
                                diverged: b.diverged[l],
                            });
                        }
                    }
                }
                (b, starts, acc, out, recs)
            },
        )
        .map(|(_, _, acc, out, _)| (acc, out))
        .reduce(|| (BlockStats::empty(nmodes), sink()), |(a, x), (b, y)| (a.merge(b), x.merge(y)))
}

/// Per control step `k` (0 to the horizon), the range of every state over `samples`
/// sampled trajectories at `t_k` (after the step's updates and the planner's resets),
/// `None` from the first step some trajectory does not reach (a goal, a violation or a
/// divergence stopped it), so that a range always holds every sample. Deterministic for a
/// seed. The engine reads it as the scale of the reachable set ([`crate::engine`]).
pub fn step_spread(lp: &Loop, samples: u64, seed: u64) -> Vec<Option<Vec<(f64, f64)>>> {
    let rows = lp.horizon_steps + 1;
    let sink = || Spread { period: lp.period, rows: vec![(0, Vec::new()); rows] };
    let (stats, spread) = sample_block_into(lp, samples, seed, 0, &sink);
    let mut out = Vec::with_capacity(rows);
    for (count, range) in spread.rows {
        // A step that one sample missed: so do all later steps of that sample.
        if count != stats.samples || out.last().is_some_and(Option::is_none) {
            out.push(None);
        } else {
            out.push(Some(range));
        }
    }
    out
}

/// The sink of [`step_spread`]: per control step, how many trajectories reached it and
/// their states' ranges (merged by minima and maxima, so independent of the threads).
struct Spread {
    period: f64,
    rows: Vec<(u64, Vec<(f64, f64)>)>,
}

impl PathSink for Spread {
    fn wants_paths(&self) -> bool {
        true
    }

    fn path(&mut self, _: u64, record: &Record, _: Option<&Violation>) {
        let mut last = None;
        for (t, x) in record.times.iter().zip(&record.states) {
            let k = (t / self.period).round();
            // Control steps only (not a violation's instant), each once (a goal reached at
            // a step is recorded at its time).
            if (t - k * self.period).abs() > 1e-9 * self.period || k < 0.0 || last == Some(k) {
                continue;
            }
            last = Some(k);
            let Some((count, range)) = self.rows.get_mut(k as usize) else { continue };
            *count += 1;
            if range.is_empty() {
                *range = x.iter().map(|v| (*v, *v)).collect();
            }
            for (r, v) in range.iter_mut().zip(x) {
                *r = (r.0.min(*v), r.1.max(*v));
            }
        }
    }

    fn merge(mut self, other: Spread) -> Spread {
        for ((c, r), (oc, or)) in self.rows.iter_mut().zip(other.rows) {
            *c += oc;
            if r.is_empty() {
                *r = or;
            } else {
                for (a, b) in r.iter_mut().zip(or) {
                    *a = (a.0.min(b.0), a.1.max(b.1));
                }
            }
        }
        self
    }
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
        Kind::ReachDuring(i) => ("reach", lp.reach_during.get(i).map_or_else(String::new, |s| s.name.clone())),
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
pub struct TrajBlock {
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
    #[serde(skip_serializing_if = "Signals::is_empty")]
    signals: Signals,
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

/// The trajectory file (`--out`, `docs/simulation.md`) of the blocks sampled from `spec`.
pub fn trajectory_file(spec: &str, blocks: Vec<TrajBlock>) -> Result<String, String> {
    let file = TrajFile { format: "hnnc-trajectories", version: 1, spec: spec.to_string(), blocks };
    serde_json::to_string_pretty(&file).map(|t| t + "\n").map_err(|e| format!("cannot serialise the trajectories: {e}"))
}

/// One block of the trajectory file: its names, counts and kept trajectories.
pub fn trajectory_block(lp: &Loop, plan: &ReachPlan, stats: &BlockStats, samples: u64, seed: u64) -> TrajBlock {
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
                let (initial, params, signals) = lp.split_start(&s.start);
                TrajOut {
                    sample: s.index,
                    initial: initial.to_vec(),
                    params: params.to_vec(),
                    signals,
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
