//! The differential harness: a generated (or saved) spec is checked, planned and verified
//! by `hnnc::engine::verify`; the independent simulator ([`super::sim`]) then tests the
//! answer, and `hnnc::sim` is compared with it on the same starts.
//!
//! Per verify block:
//! - SAFE: every simulated state (control steps, the states around the updates, every
//!   RK4 sub-step) lies in the union of the flowpipe entries of its step whose time
//!   interval holds its time; no state enters an unsafe set; every reach obligation is
//!   met; no state in a window's avoided set has its window state in a certified window.
//! - UNSAFE: the counterexample starts in the initial set (and parameter ranges), and the
//!   independent simulation from it violates the set it names.
//! - UNKNOWN: counted.
//!
//! Tolerances: the independent simulation approximates decimals by doubles and
//! integrates with RK4, so containment allows `1e-9` of the trajectory's scale plus
//! `1e-12`; set memberships allow `1e-9` of the constraint's terms. A violation of a check
//! is reported only beyond the tolerance (a point "definitely" outside).

use super::generate::{self, Draft, Probe};
use super::rng::Rng;
use super::sim::{SUBSTEPS, Side, Sim, Traj, sample_range, side};
use hnnc::engine::{self, BlockResult, Entry, Verdict};
use hnnc::plan::ReachPlan;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Relative tolerance of containment and set membership.
pub const REL: f64 = 1e-9;
/// Relative tolerance of the comparison of `hnnc::sim` with the independent simulator
/// (both integrate with RK4 at [`SUBSTEPS`] or exactly).
pub const REL_SIM: f64 = 1e-8;
/// Findings reported per block and kind at most (the rest are counted).
const MAX_FINDINGS: usize = 3;

#[derive(Debug, Clone)]
pub struct Config {
    /// Independent trajectories per verify block.
    pub samples: usize,
    /// Of which this many are also replayed by `hnnc::sim`.
    pub compare: usize,
    /// Engine time limit per block.
    pub time_limit_s: f64,
    /// Where case folders are written.
    pub root: PathBuf,
}

impl Config {
    pub fn new(tag: &str) -> Config {
        Config {
            samples: 200,
            compare: 48,
            time_limit_s: 3.0,
            root: std::env::temp_dir().join(format!("hnnc-differential-{tag}-{}", std::process::id())),
        }
    }
}

#[derive(Debug, Clone)]
pub struct Finding {
    /// `flowpipe`, `unsafe`, `reach`, `window`, `counterexample`, `sim`, `plan`, `generator`.
    pub kind: &'static str,
    pub block: String,
    pub detail: String,
}

#[derive(Debug, Clone, Default)]
pub struct Outcome {
    pub blocks: usize,
    pub safe: usize,
    pub unsafe_: usize,
    pub unknown: usize,
    pub findings: Vec<Finding>,
    /// Findings beyond [`MAX_FINDINGS`] per block and kind.
    pub more: usize,
    pub trajectories: usize,
    pub compared: usize,
    pub engine_s: f64,
    pub features: Vec<&'static str>,
}

impl Outcome {
    pub fn add(&mut self, o: &Outcome) {
        self.blocks += o.blocks;
        self.safe += o.safe;
        self.unsafe_ += o.unsafe_;
        self.unknown += o.unknown;
        self.findings.extend(o.findings.iter().cloned());
        self.more += o.more;
        self.trajectories += o.trajectories;
        self.compared += o.compared;
        self.engine_s += o.engine_s;
    }
}

/// Writes `files` into a fresh folder.
pub fn write_files(dir: &Path, files: &[(String, String)]) -> Result<(), String> {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for (name, text) in files {
        std::fs::write(dir.join(name), text).map_err(|e| format!("{name}: {e}"))?;
    }
    Ok(())
}

/// Checks `spec` and builds its plans; `Err` with the rendered diagnostics on errors.
pub fn plans_of(spec: &Path) -> Result<Vec<ReachPlan>, String> {
    let checked = hnnc::check::check_file(spec, &hnnc::check::DiskFiles, &hnnc::check::Options::from_env());
    if checked.has_errors() {
        return Err(hnnc::diag::render_terminal(&checked.sources, &checked.diagnostics, false));
    }
    Ok(hnnc::plan::build(&checked.model, &checked.sources, &spec.display().to_string()).plans)
}

/// The spec of `seed`, its sets placed from a probe of its draft, written to `dir`, with
/// its plans. `Err` when a generated text does not check (a generator bug).
pub fn prepare(seed: u64, dir: &Path) -> Result<(Draft, Vec<ReachPlan>), String> {
    // A draft whose trajectories diverge (a quadratic plant) is replaced by another.
    let mut last = None;
    for attempt in 0..8u64 {
        let draft_seed = if attempt == 0 { seed } else { seed ^ attempt.wrapping_mul(0x2545_f491_4f6c_dd1d) };
        match prepare_draft(seed, draft_seed, dir)? {
            Some(ok) => return Ok(ok),
            None => last = Some(draft_seed),
        }
    }
    Err(format!("every draft of seed {seed} diverges (last {last:?})"))
}

/// Largest magnitude of a probed state for a usable draft.
const PROBE_LIMIT: f64 = 1e3;

fn prepare_draft(seed: u64, draft_seed: u64, dir: &Path) -> Result<Option<(Draft, Vec<ReachPlan>)>, String> {
    let mut d = generate::draft(draft_seed);
    d.seed = seed;
    write_files(dir, &d.files())?;
    let spec = dir.join("spec.hnn");
    let draft_plans = plans_of(&spec).map_err(|e| format!("the draft does not check:\n{e}\n{}", d.render()))?;
    let mut probe =
        Probe { points: vec![Vec::new(); d.scenarios.len()], at_steps: vec![Vec::new(); d.scenarios.len()] };
    let mut rng = Rng::new(draft_seed ^ 0x9b0b);
    for plan in &draft_plans {
        let Some(s) = d.scenarios.iter().position(|s| s.name == plan.scenario) else { continue };
        let sim = Sim::new(plan)?;
        for start in sim.starts(24, &mut rng) {
            let tr = sim.run(&start, None);
            if !tr.points.iter().flat_map(|p| &p.x).all(|v| v.abs() <= PROBE_LIMIT) {
                return Ok(None);
            }
            probe.points[s].extend(tr.points.iter().step_by(7).map(|p| p.x.clone()));
            for (k, rec) in tr.steps.iter().enumerate() {
                if probe.at_steps[s].len() <= k {
                    probe.at_steps[s].resize(k + 1, Vec::new());
                }
                probe.at_steps[s][k].push(rec.before.clone());
            }
        }
    }
    d.finish(&probe);
    write_files(dir, &d.files())?;
    let plans = plans_of(&spec).map_err(|e| format!("the spec does not check:\n{e}\n{}", d.render()))?;
    Ok(Some((d, plans)))
}

/// A state vector, short.
pub fn show(x: &[f64]) -> String {
    let v: Vec<String> = x.iter().map(|v| format!("{v:.6e}")).collect();
    format!("[{}]", v.join(", "))
}

fn block_name(plan: &ReachPlan) -> String {
    format!("{} on {}", plan.planner, plan.scenario)
}

/// Collects findings of one block, at most [`MAX_FINDINGS`] of a kind.
struct Report<'a> {
    block: String,
    out: &'a mut Outcome,
    counts: Vec<(&'static str, usize)>,
}

impl Report<'_> {
    fn add(&mut self, kind: &'static str, detail: String) {
        let n = match self.counts.iter_mut().find(|c| c.0 == kind) {
            Some(c) => {
                c.1 += 1;
                c.1
            }
            None => {
                self.counts.push((kind, 1));
                1
            }
        };
        if n <= MAX_FINDINGS {
            self.out.findings.push(Finding { kind, block: self.block.clone(), detail });
        } else {
            self.out.more += 1;
        }
    }
}

/// `engine::verify` of one plan with the harness's time limit, counted in `out` (blocks,
/// verdicts, engine time).
fn verify_counted(
    plan: &ReachPlan,
    nets: &[hnnc::nn::Network],
    cfg: &Config,
    out: &mut Outcome,
) -> engine::BlockResult {
    let t0 = Instant::now();
    let res = engine::verify(
        plan,
        nets,
        engine::Options {
            time_limit_s: Some(cfg.time_limit_s),
            progress: None,
            interrupt: None,
            flowpipe_always: false,
            region: None,
        },
    );
    out.engine_s += t0.elapsed().as_secs_f64();
    out.blocks += 1;
    match res.verdict {
        Verdict::Safe => out.safe += 1,
        Verdict::Unsafe => out.unsafe_ += 1,
        Verdict::Unknown => out.unknown += 1,
    }
    res
}

/// Verifies every plan and checks the answers; `seed` picks the sampled starts.
pub fn check_plans(plans: &[ReachPlan], seed: u64, cfg: &Config, out: &mut Outcome) {
    for (b, plan) in plans.iter().enumerate() {
        let mut rep = Report { block: block_name(plan), out, counts: Vec::new() };
        let nets = match hnnc::sim::load_networks(plan) {
            Ok(n) => n,
            Err(e) => {
                rep.add("generator", format!("networks: {e}"));
                continue;
            }
        };
        let res = verify_counted(plan, &nets, cfg, rep.out);
        let sim = match Sim::new(plan) {
            Ok(s) => s,
            Err(e) => {
                rep.add("generator", format!("networks: {e}"));
                continue;
            }
        };
        let mut rng = Rng::new(seed.wrapping_mul(31).wrapping_add(b as u64));
        let starts = sim.starts(cfg.samples, &mut rng);
        let trajs: Vec<Traj> = starts.iter().map(|s| sim.run(s, None)).collect();
        rep.out.trajectories += trajs.len();
        match res.verdict {
            Verdict::Safe => safe_checks(plan, &trajs, &res, &mut rep),
            Verdict::Unsafe => unsafe_checks(plan, &sim, &res, &mut rep),
            Verdict::Unknown => {}
        }
        if let (Verdict::Safe, Some((cx, why))) = (res.verdict, &res.candidate) {
            // hnnc::sim saw a violation that the engine's replay refuted: one of them is wrong.
            let mut start = cx.initial.clone();
            start.extend(&cx.params);
            if let Some(v) = violation(plan, &sim, &start, &cx.unsafe_set, cx.at) {
                rep.add("unsafe", format!("SAFE, but the refuted candidate ({why}) is a violation: {v}"));
            }
        }
        compare_sim(plan, &nets, &sim, &starts[..cfg.compare.min(starts.len())], &trajs, &mut rep);
    }
}

/// Whether a point is inside some entry of its step.
fn contained(entries: &[&Entry], t: f64, x: &[f64], tol: f64) -> Result<(), String> {
    let tt = 1e-9 * (1.0 + t.abs());
    let mut best: Option<(f64, usize)> = None;
    for (k, e) in entries.iter().enumerate() {
        if t < e.t.lo() - tt || t > e.t.hi() + tt {
            continue;
        }
        let excess =
            x.iter().zip(&e.bounds).map(|(v, b)| (b.lo() - v).max(v - b.hi())).fold(f64::NEG_INFINITY, f64::max);
        if excess <= tol {
            return Ok(());
        }
        if best.is_none_or(|b| excess < b.0) {
            best = Some((excess, k));
        }
    }
    Err(match best {
        None => format!("no entry of the step covers t = {t}"),
        Some((ex, k)) => {
            let e = entries[k];
            let b: Vec<String> = e.bounds.iter().map(|i| format!("[{:.6e}, {:.6e}]", i.lo(), i.hi())).collect();
            format!(
                "nearest entry (branch {:?}, t [{}, {}]) {} exceeded by {ex:.3e}",
                e.branch,
                e.t.lo(),
                e.t.hi(),
                b.join(" ")
            )
        }
    })
}

fn safe_checks(plan: &ReachPlan, trajs: &[Traj], res: &BlockResult, rep: &mut Report<'_>) {
    let steps = plan.setup.horizon_steps;
    let mut by_step: Vec<Vec<&Entry>> = vec![Vec::new(); steps.max(1)];
    for e in &res.flowpipe {
        if let Some(s) = by_step.get_mut(e.step) {
            s.push(e);
        }
    }
    for (i, tr) in trajs.iter().enumerate() {
        let tol = REL * tr.scale() + 1e-12;
        let origin = || format!("trajectory {i} from {} (params {})", show(&tr.initial), show(&tr.params));
        let mut contained_ok = true;
        let mut entered = false;
        let mut in_window = false;
        for p in &tr.points {
            if contained_ok && let Err(why) = contained(&by_step[p.step.min(steps.saturating_sub(1))], p.t, &p.x, tol) {
                rep.add(
                    "flowpipe",
                    format!(
                        "SAFE, but {} at t = {} (step {}, {:?}) is at {}: {why}",
                        origin(),
                        p.t,
                        p.step,
                        p.kind,
                        show(&p.x)
                    ),
                );
                contained_ok = false;
            }
            if !entered
                && let Some(set) = plan.setup.unsafe_sets.iter().find(|set| side(set, &p.x, true, REL) == Side::In)
            {
                rep.add(
                    "unsafe",
                    format!("SAFE, but {} enters `{}` at t = {}: {}", origin(), set.name, p.t, show(&p.x)),
                );
                entered = true;
            }
            for (w, win) in plan.setup.windows.iter().enumerate() {
                let Some(certified) = res.windows.get(w) else { continue };
                if in_window || certified.is_empty() || side(&win.avoid, &p.x, false, REL) != Side::In {
                    continue;
                }
                let v = p.x[win.state];
                let tv = REL * v.abs().max(1.0);
                if let Some(c) = certified.iter().find(|c| c[0] + tv < v && v < c[1] - tv) {
                    in_window = true;
                    rep.add(
                        "window",
                        format!(
                            "SAFE with window `{}` [{}, {}] certified, but {} is in its avoided set at t = {} with {} = {v}",
                            win.name,
                            c[0],
                            c[1],
                            origin(),
                            p.t,
                            plan.system.states[win.state].name
                        ),
                    );
                }
            }
        }
        for ob in &plan.setup.reach {
            if let Some(rec) = tr.steps.get(ob.step)
                && side(&ob.set, &rec.before, true, REL) == Side::Out
            {
                rep.add(
                    "reach",
                    format!(
                        "SAFE, but {} misses `{}` at step {}: {}",
                        origin(),
                        ob.set.name,
                        ob.step,
                        show(&rec.before)
                    ),
                );
            }
        }
    }
}

/// Whether the independent simulation from `start` violates the set named `name` (an
/// unsafe set: some state not definitely outside it, also at time `at` exactly; a reach
/// target: the state at its step not definitely inside it); `Some(description)` if so.
fn violation(plan: &ReachPlan, sim: &Sim<'_>, start: &[f64], name: &str, at: f64) -> Option<String> {
    let tr = sim.run(start, None);
    if let Some(set) = plan.setup.unsafe_sets.iter().find(|s| s.name == name) {
        if let Some(p) = tr.points.iter().find(|p| side(set, &p.x, true, REL) != Side::Out) {
            return Some(format!("enters `{name}` at t = {}: {}", p.t, show(&p.x)));
        }
        let stopped = sim.run(start, Some(at));
        if let Some(p) = stopped.points.last().filter(|p| side(set, &p.x, true, REL) != Side::Out) {
            return Some(format!("enters `{name}` at t = {}: {}", p.t, show(&p.x)));
        }
        return None;
    }
    let ob = plan.setup.reach.iter().find(|r| r.set.name == name)?;
    let rec = tr.steps.get(ob.step)?;
    (side(&ob.set, &rec.before, false, REL) != Side::In)
        .then(|| format!("misses `{name}` at step {}: {}", ob.step, show(&rec.before)))
}

fn unsafe_checks(plan: &ReachPlan, sim: &Sim<'_>, res: &BlockResult, rep: &mut Report<'_>) {
    let Some(cx) = &res.counterexample else {
        rep.add("counterexample", "UNSAFE without a counterexample".into());
        return;
    };
    for (i, r) in plan.setup.initial.iter().enumerate() {
        let (lo, hi) = sample_range(r);
        let v = cx.initial.get(i).copied().unwrap_or(f64::NAN);
        if !(lo <= v && v <= hi) {
            rep.add(
                "counterexample",
                format!(
                    "the counterexample's {} = {v} is outside the initial set [{lo}, {hi}]",
                    plan.system.states[i].name
                ),
            );
        }
    }
    if cx.params.len() != plan.system.params.len() {
        rep.add(
            "counterexample",
            format!("{} parameter values for {} parameters", cx.params.len(), plan.system.params.len()),
        );
    }
    for (p, v) in plan.system.params.iter().zip(&cx.params) {
        let (lo, hi) = sample_range(&p.range);
        if !(lo <= *v && *v <= hi) {
            rep.add(
                "counterexample",
                format!("the counterexample's {} = {v} is outside its range [{lo}, {hi}]", p.name),
            );
        }
    }
    let mut start = cx.initial.clone();
    start.extend(&cx.params);
    let names: Vec<&str> =
        std::iter::once(cx.unsafe_set.as_str()).chain(cx.proof.as_ref().map(|p| p.set.as_str())).collect();
    if !names.iter().any(|n| violation(plan, sim, &start, n, cx.at).is_some()) {
        let tr = sim.run(&start, None);
        let mut steps = String::new();
        for (k, s) in tr.steps.iter().enumerate() {
            let _ = write!(steps, "\n    step {k}: {} mode {:?}", show(&s.before), s.mode);
        }
        rep.add(
            "counterexample",
            format!(
                "UNSAFE (`{}` at t = {}), but the independent simulation from {} does not violate it:{steps}",
                cx.unsafe_set,
                cx.at,
                show(&start)
            ),
        );
    }
}

/// `hnnc::sim` against the independent simulator on the same starts: the states at the
/// control steps, the modes, and whether and what each violates.
fn compare_sim(
    plan: &ReachPlan,
    nets: &[hnnc::nn::Network],
    sim: &Sim<'_>,
    starts: &[Vec<f64>],
    trajs: &[Traj],
    rep: &mut Report<'_>,
) {
    let mut lp = match hnnc::sim::Loop::new(plan, nets) {
        Ok(l) => l,
        Err(e) => {
            rep.add("sim", format!("hnnc::sim cannot compile the plan: {e:?}"));
            return;
        }
    };
    lp.substeps = SUBSTEPS;
    let h = sim.h;
    let lanes = hnnc::sim::LANES;
    let mut replays: Vec<(hnnc::sim::Record, Option<hnnc::sim::Violation>)> = Vec::new();
    for chunk in starts.chunks(lanes) {
        let mut b = lp.batch();
        let mut recs = vec![hnnc::sim::Record::default(); lanes];
        let flat: Vec<f64> = chunk.iter().flatten().copied().collect();
        lp.run(&mut b, &flat, chunk.len(), false, Some(&mut recs));
        for (l, rec) in recs.into_iter().enumerate().take(chunk.len()) {
            let v = if b.status[l] == hnnc::sim::VIOLATED { b.violation[l].clone() } else { None };
            replays.push((rec, v));
        }
    }
    for (i, ((start, tr), (rec, viol))) in starts.iter().zip(trajs).zip(replays).enumerate() {
        rep.out.compared += 1;
        let limit = tr.fragile.unwrap_or(usize::MAX);
        let tol = REL_SIM * tr.scale() + 1e-10;
        let n = rec.times.len() - usize::from(viol.is_some() && !rec.times.is_empty());
        let mut modes = rec.modes.iter();
        let origin = format!("trajectory {i} from {}", show(start));
        let full_kmax = sim.plan.setup.horizon_steps.max(plan.setup.reach.iter().map(|r| r.step).max().unwrap_or(0));
        for j in 0..n {
            let t = rec.times[j];
            let k = (t / h).round() as usize;
            if (t - k as f64 * h).abs() > 1e-9 * (1.0 + t) || k >= limit {
                break;
            }
            let last = j + 1 == rec.times.len();
            let goal_entry = last && viol.is_none() && k < full_kmax;
            let Some(s) = tr.steps.get(k) else {
                rep.add(
                    "sim",
                    format!(
                        "{origin}: hnnc::sim records step {k}, the independent simulation ended at step {}",
                        tr.steps.len() - 1
                    ),
                );
                break;
            };
            let mine = if k == full_kmax {
                &s.before
            } else if goal_entry || tr.goal == Some(k) {
                &s.after
            } else {
                &s.start
            };
            if goal_entry && tr.goal != Some(k) {
                rep.add(
                    "sim",
                    format!(
                        "{origin}: hnnc::sim ends in a goal at step {k}, the independent simulation does not: {}",
                        show(mine)
                    ),
                );
                break;
            }
            if !goal_entry
                && k < full_kmax
                && tr.goal != Some(k)
                && let Some(m) = modes.next()
                && s.mode != Some(*m)
            {
                rep.add(
                    "sim",
                    format!(
                        "{origin}: at step {k} hnnc::sim is in mode {m}, the independent simulation in {:?}",
                        s.mode
                    ),
                );
                break;
            }
            let d = rec.states[j].iter().zip(mine).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            if d > tol || rec.states[j].len() != mine.len() {
                rep.add(
                    "sim",
                    format!(
                        "{origin}: at step {k} hnnc::sim has {}, the independent simulation {} (difference {d:.3e})",
                        show(&rec.states[j]),
                        show(mine)
                    ),
                );
                break;
            }
        }
        // Violations, where both are before any fragile decision.
        let before_limit = |t: f64| ((t / h).floor() as usize) < limit;
        let mine_definite = tr.points.iter().find_map(|p| {
            let set = plan.setup.unsafe_sets.iter().find(|s| side(s, &p.x, true, REL) == Side::In)?;
            Some((set.name.clone(), p.t))
        });
        let mine_reach = plan.setup.reach.iter().find_map(|ob| {
            let s = tr.steps.get(ob.step)?;
            (side(&ob.set, &s.before, true, REL) == Side::Out).then(|| (ob.set.name.clone(), ob.step as f64 * h))
        });
        let first_mine = match (mine_definite, mine_reach) {
            (Some(a), Some(b)) => Some(if a.1 <= b.1 { a } else { b }),
            (a, b) => a.or(b),
        };
        match &viol {
            None => {
                if let Some((name, t)) = first_mine.filter(|m| before_limit(m.1)) {
                    rep.add("sim", format!("{origin}: the independent simulation violates `{name}` at t = {t}, hnnc::sim reports no violation"));
                }
            }
            Some(v) if before_limit(v.at) => {
                let name = match v.kind {
                    hnnc::sim::Kind::Unsafe(j) => plan.setup.unsafe_sets.get(j).map(|s| s.name.clone()),
                    hnnc::sim::Kind::Reach(j) => plan.setup.reach.get(j).map(|r| r.set.name.clone()),
                    hnnc::sim::Kind::ReachDuring(j) => plan.setup.reach_during.get(j).map(|s| s.name.clone()),
                }
                .unwrap_or_default();
                if violation(plan, sim, start, &name, v.at).is_none() {
                    rep.add(
                        "sim",
                        format!(
                            "{origin}: hnnc::sim violates `{name}` at t = {} ({}), the independent simulation does not",
                            v.at,
                            show(&v.state)
                        ),
                    );
                }
            }
            Some(_) => {}
        }
    }
}

/// Runs the generated spec of `seed`: prepare, verify, check.
pub fn run_seed(seed: u64, cfg: &Config) -> Outcome {
    let mut out = Outcome::default();
    let dir = cfg.root.join(format!("seed-{seed}"));
    match prepare(seed, &dir) {
        Err(e) => out.findings.push(Finding { kind: "generator", block: String::new(), detail: e }),
        Ok((d, plans)) => {
            out.features = features(&d, &plans);
            out.findings.extend(super::cross::source_vs_plan(&d, &plans));
            check_plans(&plans, seed, cfg, &mut out);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}

/// Runs a saved spec (with its networks beside it).
pub fn run_file(spec: &Path, cfg: &Config) -> Outcome {
    let mut out = Outcome::default();
    match plans_of(spec) {
        Err(e) => out.findings.push(Finding { kind: "generator", block: String::new(), detail: e }),
        Ok(plans) => check_plans(&plans, 0, cfg, &mut out),
    }
    out
}

/// The constructs a case exercises (for the coverage summary).
pub fn features(d: &Draft, plans: &[ReachPlan]) -> Vec<&'static str> {
    let text = d.render();
    let mut f: Vec<&'static str> = Vec::new();
    let mut add = |cond: bool, name: &'static str| {
        if cond {
            f.push(name);
        }
    };
    add(text.contains("min(") || text.contains("max("), "min/max");
    add(text.contains("clamp("), "clamp");
    add(text.contains("abs("), "abs");
    add(text.contains(" elseif "), "elseif");
    add(text.contains(" then "), "if");
    add(text.contains("sin(") || text.contains("cos(") || text.contains("^2"), "non-linear");
    add(d.param.is_some(), "param");
    add(d.inputs.iter().any(|i| i.1.is_some()), "saturation");
    add(d.clocks.len() > 1, "two clocks");
    add(d.scenarios.iter().any(|s| !s.updates.is_empty()), "updates");
    add(
        d.scenarios.iter().any(|s| {
            s.updates.iter().enumerate().any(|(i, u)| {
                let start = |c: &str| d.clocks.iter().find(|k| k.0 == c).map_or(0, |k| k.1);
                s.updates[..i].iter().any(|v| v.time - start(&v.clock) == u.time - start(&u.clock))
            })
        }),
        "same-step updates",
    );
    add(
        d.scenarios.iter().any(|s| s.updates.iter().any(|u| d.clocks.iter().any(|c| c.0 == u.clock && c.1 == u.time))),
        "update at t = 0",
    );
    add(text.contains("behavior ["), "network list");
    add(text.contains("argmax"), "argmax");
    add(text.contains("behavior rule(") || text.contains("behavior {"), "expert rules");
    add(text.contains("trigger once"), "trigger once");
    add(text.contains("trigger every"), "trigger every");
    add(text.contains("trigger on update"), "trigger on update");
    add(text.contains("unsafe "), "unsafe");
    add(text.contains("goal "), "goal");
    add(text.contains("reach "), "reach");
    add(text.contains("window "), "window");
    add(text.contains("expect window"), "expect window");
    add(plans.iter().any(|p| p.controller.period.lo != p.controller.period.hi), "decimal period");
    add(
        plans.iter().any(|p| {
            let resets = |c: &hnnc::check::model::Control| match c {
                hnnc::check::model::Control::Single { reset, .. } => !reset.is_empty(),
                hnnc::check::model::Control::Hierarchical { modes, .. } => modes.iter().any(|m| !m.reset.is_empty()),
            };
            resets(&p.controller.control)
        }),
        "planner resets",
    );
    add(plans.len() > 1, "two blocks");
    f
}

/// Runs the boundary case of `seed` ([`super::boundary`]): the engine must not give the
/// answer the exact decimal extreme rules out; an UNSAFE answer's counterexample is
/// checked as usual.
pub fn run_boundary(seed: u64, cfg: &Config) -> Outcome {
    let mut out = Outcome::default();
    let case = super::boundary::case(seed);
    let dir = cfg.root.join(format!("boundary-{seed}"));
    let plans =
        write_files(&dir, &[("spec.hnn".to_string(), case.text.clone())]).and_then(|_| plans_of(&dir.join("spec.hnn")));
    let plans = match plans {
        Ok(p) => p,
        Err(e) => {
            out.findings.push(Finding {
                kind: "generator",
                block: String::new(),
                detail: format!("{e}\n{}", case.text),
            });
            return out;
        }
    };
    for plan in &plans {
        let mut rep = Report { block: block_name(plan), out: &mut out, counts: Vec::new() };
        let Ok(nets) = hnnc::sim::load_networks(plan) else { continue };
        let res = verify_counted(plan, &nets, cfg, rep.out);
        let wrong = match (case.forbidden, res.verdict) {
            (super::boundary::Forbidden::Safe, Verdict::Safe) => {
                Some("SAFE, but the exact trajectory touches the closed unsafe set")
            }
            (super::boundary::Forbidden::Unsafe, Verdict::Unsafe) => {
                Some("UNSAFE, but the exact trajectory stays out of the open unsafe set")
            }
            _ => None,
        };
        if let Some(w) = wrong {
            rep.add("boundary", format!("{w} (the rate is {}): {}\n{}", case.how, res.reason, case.text));
        }
        if res.verdict == Verdict::Unsafe
            && let Ok(sim) = Sim::new(plan)
        {
            unsafe_checks(plan, &sim, &res, &mut rep);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}
