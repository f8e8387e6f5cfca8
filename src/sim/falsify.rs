//! Falsification for the engine: sampling of a cell, then coordinate descent on the
//! margin to the nearest unsafe set, a plain re-simulation of whatever it finds, and the
//! caller's validation of each candidate (the engine's validated replay: a simulated
//! trajectory is only a candidate).

use super::closed::{DIVERGED, Loop, Signals, VIOLATED};
use super::prog::{CompileError, LANES};
use super::run::{replay, violated_set};
use super::sample::Sampler;
use crate::plan::ReachPlan;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How hard to look.
#[derive(Debug, Clone, Copy)]
pub struct Budget<'a> {
    /// Points sampled in the cell (corners, centre, then uniform).
    pub samples: u64,
    /// Local-search starts: the samples of smallest margin.
    pub starts: usize,
    /// Coordinate-descent iterations per start.
    pub local_steps: usize,
    pub seed: u64,
    /// The search gives up (no counterexample) at this instant, checked per batch ...
    pub deadline: Option<std::time::Instant>,
    /// ... or once this flag is set (Ctrl-C, `engine::Options::interrupt`).
    pub stop: Option<&'a std::sync::atomic::AtomicBool>,
}

impl Default for Budget<'_> {
    fn default() -> Self {
        Budget { samples: 1024, starts: 4, local_steps: 40, seed: 0, deadline: None, stop: None }
    }
}

impl Budget<'_> {
    /// Whether the search must give up now.
    fn spent(&self) -> bool {
        self.deadline.is_some_and(|d| std::time::Instant::now() >= d)
            || self.stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// A trajectory that enters an unsafe set (or misses a reach target), confirmed by plain
/// re-simulation, with the validated replay's proof once the engine has one. Field names
/// follow the report format (`docs/report.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Counterexample {
    pub initial: Vec<f64>,
    /// Parameter values of the trajectory (omitted when the system has none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<f64>,
    /// The disturbance and noise signals of the trajectory (omitted when it has none).
    #[serde(default, skip_serializing_if = "Signals::is_empty")]
    pub signals: Signals,
    /// The whole start vector the simulator ran (initial state, parameters, signals).
    #[serde(skip)]
    pub start: Vec<f64>,
    pub times: Vec<f64>,
    pub states: Vec<Vec<f64>>,
    #[serde(rename = "unsafe")]
    pub unsafe_set: String,
    pub at: f64,
    /// The validated replay's evidence (`null` for a candidate it could not confirm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proof: Option<Proof>,
}

/// What the validated replay proved: every trajectory from `start` (per state, then per
/// parameter: a point, or the tightest interval around a decimal that no double equals)
/// is inside the unsafe set at every time of `entry` (or, for a reach target, outside it
/// at `entry`), with its state in `state` there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Proof {
    /// The set entered (or the reach target missed); it may differ from the simulation's.
    pub set: String,
    pub start: Vec<[f64; 2]>,
    pub entry: [f64; 2],
    pub state: Vec<[f64; 2]>,
}

/// Validates a candidate (`Err` says why it could not be confirmed).
pub type Validator<'a> = dyn Fn(&Counterexample) -> Result<Proof, String> + Sync + 'a;

/// What a search found: a validated counterexample, or else the first candidate that
/// could not be validated and why.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Search {
    pub found: Option<Counterexample>,
    pub unconfirmed: Option<(Counterexample, String)>,
}

/// Sample batches of [`LANES`] trajectories run in parallel between two reads of the
/// results (and checks of the deadline).
const SAMPLE_ROUND: usize = 8;

/// Candidates one search validates at most (each validation is a validated replay).
pub const MAX_VALIDATIONS: usize = 2;

/// Searches the box `cell` of initial states (parameters over their whole ranges) for a
/// counterexample of the plan, confirmed by plain re-simulation only. `None` also when
/// the plan cannot be compiled for simulation: callers that falsify many cells should
/// compile once with [`Loop::new`] (which reports why) and call [`falsify_loop`].
pub fn falsify(
    plan: &ReachPlan,
    nets: &[crate::nn::Network],
    cell: &[[f64; 2]],
    budget: Budget<'_>,
) -> Option<Counterexample> {
    let lp: Result<Loop, CompileError> = Loop::new(plan, nets);
    falsify_loop(&lp.ok()?, cell, budget, None).found
}

/// [`falsify`] on an already compiled loop. `cell` gives the states' box, optionally
/// followed by the parameters' (else their whole sampled ranges). With `validate`, a
/// candidate counts only once it validates; at most [`MAX_VALIDATIONS`] are tried.
pub fn falsify_loop(lp: &Loop, cell: &[[f64; 2]], budget: Budget<'_>, validate: Option<&Validator<'_>>) -> Search {
    let mut search = Search::default();
    let mut tried = 0usize;
    let mut bounds: Vec<(f64, f64)> = cell.iter().map(|c| (c[0], c[1])).collect();
    if bounds.len() < lp.states {
        return search;
    }
    if bounds.len() != lp.sample_box.len() {
        bounds.truncate(lp.states);
        bounds.extend_from_slice(&lp.sample_box[lp.states..]);
    }
    // One candidate: re-simulated, then validated. `Some(true)` ends the search.
    let mut consider = |p: &[f64], search: &mut Search| -> bool {
        let Some(mut c) = confirm(lp, p) else { return false };
        let Some(v) = validate else {
            search.found = Some(c);
            return true;
        };
        if tried >= MAX_VALIDATIONS {
            return false;
        }
        tried += 1;
        match v(&c) {
            Ok(proof) => {
                c.proof = Some(proof);
                search.found = Some(c);
                true
            }
            Err(why) => {
                if search.unconfirmed.is_none() {
                    search.unconfirmed = Some((c, why));
                }
                false
            }
        }
    };
    let sampler = Sampler::with_signals(bounds.clone(), budget.seed, lp.signals.offset);
    let dim = sampler.dim();
    // (margin, sample index, point) of the best samples.
    let mut best: Vec<(f64, u64, Vec<f64>)> = Vec::new();
    let mut first = 0u64;
    // The samples run in rounds of SAMPLE_ROUND batches, in parallel; each round's results
    // are then read in sample order, so the search does not depend on the threads.
    while first < budget.samples {
        if budget.spent() {
            return search;
        }
        let round = (budget.samples - first).min((SAMPLE_ROUND * LANES) as u64);
        let points: Vec<Vec<f64>> = (first..first + round)
            .map(|i| {
                let mut p = vec![0.0; dim];
                sampler.point(i, &mut p);
                p
            })
            .collect();
        for (l, (p, (status, m))) in points.iter().zip(run_all(lp, &points)).enumerate() {
            if status == VIOLATED && consider(p, &mut search) {
                return search;
            }
            // A diverged trajectory is neither a candidate nor a start (its margin means
            // nothing).
            if status == DIVERGED {
                continue;
            }
            if best.len() < budget.starts.max(1) || best.last().is_some_and(|w| m < w.0) {
                best.push((m, first + l as u64, p.clone()));
                best.sort_by(|a, c| a.0.total_cmp(&c.0).then(a.1.cmp(&c.1)));
                best.truncate(budget.starts.max(1));
            }
        }
        first += round;
    }
    let free: Vec<usize> = sampler.free_axes().to_vec();
    if free.is_empty() {
        return search;
    }
    // Coordinate descent from every start at once: one iteration runs the neighbours
    // x +- step_j e_j of every start together (a batch runs LANES trajectories whatever
    // their number), read start by start.
    struct Descent {
        x: Vec<f64>,
        margin: f64,
        step: Vec<f64>,
    }
    let mut descents: Vec<Descent> = best
        .into_iter()
        .take(budget.starts)
        .map(|(margin, _, x)| Descent { x, margin, step: bounds.iter().map(|b| 0.25 * (b.1 - b.0)).collect() })
        .collect();
    for _ in 0..budget.local_steps {
        if budget.spent() {
            return search;
        }
        let cands: Vec<Vec<f64>> = descents
            .iter()
            .flat_map(|d| {
                free.iter().flat_map(|&j| [-1.0, 1.0].map(|s| (j, s))).map(|(j, s)| {
                    let mut y = d.x.clone();
                    y[j] = (y[j] + s * d.step[j]).clamp(bounds[j].0, bounds[j].1);
                    y
                })
            })
            .collect();
        let ran = run_all(lp, &cands);
        let per = 2 * free.len();
        for (d, (ys, rs)) in descents.iter_mut().zip(cands.chunks(per).zip(ran.chunks(per))) {
            let mut improved: Option<(f64, &Vec<f64>)> = None;
            for (y, &(status, m)) in ys.iter().zip(rs) {
                if status == VIOLATED && consider(y, &mut search) {
                    return search;
                }
                if status == DIVERGED {
                    continue;
                }
                if m < improved.map_or(d.margin, |i| i.0) {
                    improved = Some((m, y));
                }
            }
            match improved {
                Some((m, y)) => {
                    d.margin = m;
                    d.x = y.clone();
                }
                None => d.step.iter_mut().for_each(|s| *s *= 0.5),
            }
        }
    }
    search
}

/// Runs every start (with robustness), in batches of [`LANES`] spread over the threads:
/// per start its status and margin, in the order of `points`.
fn run_all(lp: &Loop, points: &[Vec<f64>]) -> Vec<(u8, f64)> {
    let dim = points.first().map_or(0, Vec::len);
    points
        .par_chunks(LANES)
        .map_init(
            || (lp.batch(), vec![0.0; LANES * dim]),
            |(b, starts), chunk| {
                for (l, p) in chunk.iter().enumerate() {
                    starts[l * dim..(l + 1) * dim].copy_from_slice(p);
                }
                lp.run(b, &starts[..chunk.len() * dim], chunk.len(), true, None);
                (0..chunk.len()).map(|l| (b.status[l], b.rob[l])).collect::<Vec<_>>()
            },
        )
        .flatten()
        .collect()
}

/// Plain re-simulation of one start; the counterexample only if it violates again.
fn confirm(lp: &Loop, start: &[f64]) -> Option<Counterexample> {
    let (rec, v) = replay(lp, start);
    let v = v?;
    let (_, set) = violated_set(lp, v.kind);
    let (initial, params, signals) = lp.split_start(start);
    Some(Counterexample {
        initial: initial.to_vec(),
        params: params.to_vec(),
        signals,
        start: start.to_vec(),
        times: rec.times,
        states: rec.states,
        unsafe_set: set,
        at: v.at,
        proof: None,
    })
}
