//! Exact-answer tests of `hnnc verify` (specs in `tests/engine/`, derivations in
//! `tests/engine/README.md`).
//!
//! For every spec: the exit code, every block's verdict and `met`; for UNSAFE answers the
//! counterexample's initial state lies in the initial set and an independent simulation
//! written here (RK4 at a fine step, the networks evaluated by a forward pass written here,
//! zero-order hold per period) from it enters the named unsafe set; for SAFE answers every
//! sampled state of `hnnc simulate --out` and of the independent simulation lies in the
//! report's flowpipe boxes of its time. Two specs are checked for `--jobs 1` == `--jobs 2`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

// ---------------------------------------------------------------------------------------
// Running hnnc
// ---------------------------------------------------------------------------------------

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn spec_path(file: &str) -> PathBuf {
    root().join("tests").join("engine").join(file)
}

fn hnnc(args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hnnc"));
    cmd.args(args).current_dir(root());
    match cmd.output() {
        Ok(o) => o,
        Err(e) => panic!("cannot run hnnc {args:?}: {e}"),
    }
}

fn show(out: &Output) -> String {
    format!(
        "exit {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// A fresh directory under the system temp dir, unique to this process and name.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-engine-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot create {}: {e}", dir.display());
    }
    dir
}

fn read_json(path: &Path, what: &str) -> Value {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => panic!("{what}: cannot read {}: {e}", path.display()),
    };
    match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => panic!("{what}: {} is not JSON: {e}", path.display()),
    }
}

/// `hnnc verify SPEC --report R --jobs N --quiet`: the process output and the report.
fn verify(file: &str, dir: &Path, jobs: usize) -> (Output, Value) {
    let report = dir.join(format!("report-jobs{jobs}.json"));
    let spec = spec_path(file);
    let jobs_s = jobs.to_string();
    let out = hnnc(&[
        "verify",
        &spec.display().to_string(),
        "--report",
        &report.display().to_string(),
        "--jobs",
        &jobs_s,
        "--quiet",
    ]);
    if !report.exists() {
        panic!("{file}: `hnnc verify` wrote no report\n{}", show(&out));
    }
    let value = read_json(&report, file);
    (out, value)
}

fn f64_of(v: &Value, what: &str) -> f64 {
    match v.as_f64() {
        Some(x) => x,
        None => panic!("{what}: expected a number, found {v}"),
    }
}

fn vec_of(v: &Value, what: &str) -> Vec<f64> {
    match v.as_array() {
        Some(a) => a.iter().map(|x| f64_of(x, what)).collect(),
        None => panic!("{what}: expected an array of numbers, found {v}"),
    }
}

fn arr<'a>(v: &'a Value, what: &str) -> &'a Vec<Value> {
    match v.as_array() {
        Some(a) => a,
        None => panic!("{what}: expected an array, found {v}"),
    }
}

// ---------------------------------------------------------------------------------------
// Networks: an independent forward pass over the hnnc JSON format
// ---------------------------------------------------------------------------------------

struct Layer {
    weights: Vec<Vec<f64>>,
    bias: Vec<f64>,
    activation: String,
}

struct Net {
    layers: Vec<Layer>,
    input_offset: Option<Vec<f64>>,
    input_scale: Option<Vec<f64>>,
    output_offset: Option<Vec<f64>>,
    output_scale: Option<Vec<f64>>,
}

impl Net {
    fn load(name: &str) -> Net {
        let path = root().join("tests").join("engine").join("nets").join(name);
        let v = read_json(&path, name);
        assert_eq!(v["format"], "hnnc-network", "{name}: not an hnnc network");
        let layers = arr(&v["layers"], name)
            .iter()
            .map(|l| Layer {
                weights: arr(&l["weights"], name).iter().map(|r| vec_of(r, name)).collect(),
                bias: vec_of(&l["bias"], name),
                activation: l["activation"].as_str().unwrap_or("").to_string(),
            })
            .collect();
        let opt = |k: &str| if v[k].is_null() { None } else { Some(vec_of(&v[k], name)) };
        Net {
            layers,
            input_offset: opt("input_offset"),
            input_scale: opt("input_scale"),
            output_offset: opt("output_offset"),
            output_scale: opt("output_scale"),
        }
    }

    fn eval(&self, input: &[f64]) -> Vec<f64> {
        let mut x: Vec<f64> = input.to_vec();
        if let Some(o) = &self.input_offset {
            for (xi, oi) in x.iter_mut().zip(o) {
                *xi -= oi;
            }
        }
        if let Some(s) = &self.input_scale {
            for (xi, si) in x.iter_mut().zip(s) {
                *xi *= si;
            }
        }
        for l in &self.layers {
            #[allow(clippy::disallowed_methods)] // a plain reference evaluator, not a bound
            let layer = l
                .weights
                .iter()
                .zip(&l.bias)
                .map(|(row, b)| {
                    let z = row.iter().zip(&x).map(|(w, xi)| w * xi).sum::<f64>() + b;
                    match l.activation.as_str() {
                        "relu" => z.max(0.0),
                        "tanh" => z.tanh(),
                        "sigmoid" => 1.0 / (1.0 + (-z).exp()),
                        "linear" => z,
                        other => panic!("unknown activation {other}"),
                    }
                })
                .collect();
            x = layer;
        }
        if let Some(o) = &self.output_offset {
            for (xi, oi) in x.iter_mut().zip(o) {
                *xi -= oi;
            }
        }
        if let Some(s) = &self.output_scale {
            for (xi, si) in x.iter_mut().zip(s) {
                *xi *= si;
            }
        }
        x
    }

    /// The single output at a single input.
    fn at(&self, x: f64) -> f64 {
        self.eval(&[x])[0]
    }
}

// ---------------------------------------------------------------------------------------
// The closed loops, written independently of hnnc
// ---------------------------------------------------------------------------------------

/// The planner at step `k`: returns the inputs and may set discrete states in `x` (a
/// planner's resets, computed from the state before them).
type Control = Box<dyn Fn(usize, &mut [f64], &mut usize) -> Vec<f64>>;
type Rhs = Box<dyn Fn(&[f64], &[f64]) -> Vec<f64>>;
type Update = Box<dyn Fn(usize, &mut Vec<f64>)>;
/// A set membership test with a tolerance `tol`: true when the state is within `tol` of
/// the set (constraint by constraint).
type SetTest = Box<dyn Fn(&[f64], f64) -> bool>;

struct Model {
    states: Vec<&'static str>,
    period: f64,
    steps: usize,
    initial: Vec<[f64; 2]>,
    /// Inputs at control step `k` from the state (after the step's updates); the `usize`
    /// is the mode, kept between steps (hierarchical planners).
    control: Control,
    rhs: Rhs,
    /// Discrete updates of step `k`, applied before the planner runs.
    update: Update,
    unsafe_sets: Vec<(&'static str, SetTest)>,
}

fn no_update() -> Update {
    Box::new(|_, _| {})
}

/// Fine RK4 sub-steps per control period of the independent simulation.
const SUBSTEPS: usize = 400;
/// Every how many sub-steps a point is recorded for the containment check.
const RECORD_EVERY: usize = 20;

fn rk4(rhs: &Rhs, x: &[f64], u: &[f64], dt: f64) -> Vec<f64> {
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> { a.iter().zip(b).map(|(ai, bi)| ai + s * bi).collect() };
    let k1 = rhs(x, u);
    let k2 = rhs(&add(x, &k1, dt / 2.0), u);
    let k3 = rhs(&add(x, &k2, dt / 2.0), u);
    let k4 = rhs(&add(x, &k3, dt), u);
    (0..x.len()).map(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).collect()
}

/// One simulated trajectory: recorded (time, state) points (every control step after its
/// updates, before them when they change the state, the horizon, and `RECORD_EVERY`
/// sub-steps in between), the states at the control steps (after updates, then the
/// horizon), and the first unsafe set met (name, time), tested at every sub-step.
struct Trajectory {
    points: Vec<(f64, Vec<f64>)>,
    at_steps: Vec<Vec<f64>>,
    first_unsafe: Option<(&'static str, f64)>,
}

/// Simulates from `init` up to the horizon, or up to time `stop` if given (the last point
/// is then the state at exactly `stop`).
fn simulate(m: &Model, init: &[f64], tol: f64, stop: Option<f64>) -> Trajectory {
    let h = m.period;
    let mut x = init.to_vec();
    let mut mode = 0usize;
    let mut tr = Trajectory { points: Vec::new(), at_steps: Vec::new(), first_unsafe: None };
    let check = |x: &[f64], t: f64, tr: &mut Trajectory| {
        if tr.first_unsafe.is_none() {
            for (name, test) in &m.unsafe_sets {
                if test(x, tol) {
                    tr.first_unsafe = Some((*name, t));
                    break;
                }
            }
        }
    };
    check(&x, 0.0, &mut tr);
    for k in 0..=m.steps {
        let tk = k as f64 * h;
        let before = x.clone();
        (m.update)(k, &mut x);
        if before != x {
            tr.points.push((tk, before));
        }
        check(&x, tk, &mut tr);
        tr.points.push((tk, x.clone()));
        tr.at_steps.push(x.clone());
        if k == m.steps {
            break;
        }
        if let Some(s) = stop
            && s <= tk
        {
            break;
        }
        let before = x.clone();
        let u = (m.control)(k, &mut x, &mut mode);
        if before != x {
            // A planner's reset: the step starts from the reset state (recorded as such).
            tr.points.push((tk, x.clone()));
            if let Some(last) = tr.at_steps.last_mut() {
                *last = x.clone();
            }
        }
        let end = match stop {
            Some(s) if s < tk + h => s - tk,
            _ => h,
        };
        let dt = end / SUBSTEPS as f64;
        for j in 1..=SUBSTEPS {
            x = rk4(&m.rhs, &x, &u, dt);
            let t = tk + j as f64 * dt;
            check(&x, t, &mut tr);
            if j % RECORD_EVERY == 0 && j != SUBSTEPS {
                tr.points.push((t, x.clone()));
            }
        }
        if end < h {
            tr.points.push((tk + end, x.clone()));
            break;
        }
    }
    tr
}

fn sat(u: f64, lo: f64, hi: f64) -> f64 {
    u.max(lo).min(hi)
}

// ---------------------------------------------------------------------------------------
// The specs and their exact answers
// ---------------------------------------------------------------------------------------

struct Spec {
    file: &'static str,
    /// The exact verdict of the (single) block.
    verdict: &'static str,
    /// The exit code of `hnnc verify`.
    exit: i32,
    model: Model,
    /// For a window query: the exact safe windows (closures of) and the expected window.
    window: Option<(Vec<[f64; 2]>, [f64; 2])>,
}

fn constant(file: &'static str, verdict: &'static str, exit: i32, bound: f64) -> Spec {
    let push = Net::load("const_half.json");
    Spec {
        file,
        verdict,
        exit,
        model: Model {
            states: vec!["x", "v"],
            period: 0.5,
            steps: 4,
            initial: vec![[0.0, 0.5], [0.0, 0.5]],
            control: Box::new(move |_, x, _| vec![sat(push.at(x[0]), -1.0, 1.0)]),
            rhs: Box::new(|x, u| vec![x[1], u[0]]),
            update: no_update(),
            unsafe_sets: vec![("far", Box::new(move |x, tol| x[0] >= bound - tol))],
        },
        window: None,
    }
}

fn linear_relu() -> Spec {
    let gain = Net::load("neg_gain_1.json");
    Spec {
        file: "linear_relu.hnn",
        verdict: "safe",
        exit: 0,
        model: Model {
            states: vec!["x"],
            period: 0.1,
            steps: 20,
            initial: vec![[1.0, 1.1]],
            control: Box::new(move |_, x, _| vec![sat(gain.at(x[0]), -10.0, 10.0)]),
            rhs: Box::new(|_, u| vec![u[0]]),
            update: no_update(),
            unsafe_sets: vec![
                ("low", Box::new(|x, tol| x[0] <= 0.118 + tol)),
                ("high", Box::new(|x, tol| x[0] >= 1.13 - tol)),
            ],
        },
        window: None,
    }
}

fn gap_band() -> SetTest {
    Box::new(|x, tol| -0.1 - tol <= x[0] && x[0] <= 0.1 + tol && x[1] >= 0.5 - tol)
}

fn hier_gap() -> Spec {
    let side = Net::load("identity.json");
    let left = Net::load("const_minus_one.json");
    let right = Net::load("const_one.json");
    Spec {
        file: "hier_gap.hnn",
        verdict: "safe",
        exit: 0,
        model: Model {
            states: vec!["y", "t"],
            period: 0.5,
            steps: 4,
            initial: vec![[-1.0, 1.0], [0.0, 0.0]],
            control: Box::new(move |k, x, mode| {
                if k == 0 {
                    // trigger once: `left if side < 0; right otherwise`
                    *mode = if side.at(x[0]) < 0.0 { 0 } else { 1 };
                }
                let u = if *mode == 0 { left.at(x[0]) } else { right.at(x[0]) };
                vec![sat(u, -2.0, 2.0)]
            }),
            rhs: Box::new(|_, u| vec![u[0], 1.0]),
            update: no_update(),
            unsafe_sets: vec![("middle", gap_band())],
        },
        window: None,
    }
}

fn single_gap() -> Spec {
    let right = Net::load("const_one.json");
    Spec {
        file: "single_gap.hnn",
        verdict: "unsafe",
        exit: 1,
        model: Model {
            states: vec!["y", "t"],
            period: 0.5,
            steps: 4,
            initial: vec![[-1.0, 1.0], [0.0, 0.0]],
            control: Box::new(move |_, x, _| vec![sat(right.at(x[0]), -2.0, 2.0)]),
            rhs: Box::new(|_, u| vec![u[0], 1.0]),
            update: no_update(),
            unsafe_sets: vec![("middle", gap_band())],
        },
        window: None,
    }
}

fn timed_update() -> Spec {
    let zero = Net::load("const_zero.json");
    Spec {
        file: "timed_update.hnn",
        verdict: "safe",
        exit: 0,
        model: Model {
            states: vec!["x", "g", "t"],
            period: 0.5,
            steps: 6,
            initial: vec![[0.0, 0.1], [1.0, 1.0], [0.0, 0.0]],
            control: Box::new(move |_, x, _| vec![sat(zero.at(x[0]), -1.0, 1.0)]),
            rhs: Box::new(|x, u| vec![x[1] + u[0], 0.0, 1.0]),
            // at t = 1 { g = -1 }: step 2 of 0.5 s
            update: Box::new(|k, x| {
                if k == 2 {
                    x[1] = -1.0;
                }
            }),
            unsafe_sets: vec![
                ("high", Box::new(|x, tol| x[0] >= 1.13 - tol)),
                ("low", Box::new(|x, tol| x[0] <= -1.03 + tol)),
            ],
        },
        window: None,
    }
}

/// `switched.hnn` / `switched_unsafe.hnn`: the discrete state `m` picks the network from
/// the list, the network's argmax the mode, the mode sets `u` (with a conditional) and `m`.
fn switched(file: &'static str, verdict: &'static str, exit: i32, bound: f64) -> Spec {
    let first = Net::load("scores_first.json");
    let second = Net::load("scores_second.json");
    Spec {
        file,
        verdict,
        exit,
        model: Model {
            states: vec!["x", "m"],
            period: 0.5,
            steps: 3,
            initial: vec![[0.0, 0.5], [0.0, 0.0]],
            control: Box::new(move |_, x, _| {
                let net = if x[1] < 0.5 { &second } else { &first };
                let scores = net.eval(&[x[0]]);
                let flip = scores[1] > scores[0]; // argmax { hold, flip }
                let u = if flip {
                    1.0
                } else if x[0] > 0.75 {
                    -1.0
                } else {
                    0.5
                };
                x[1] = if flip { 1.0 } else { 0.0 };
                vec![sat(u, -2.0, 2.0)]
            }),
            rhs: Box::new(|_, u| vec![u[0], 0.0]),
            update: no_update(),
            unsafe_sets: vec![("high", Box::new(move |x, tol| x[0] >= bound - tol))],
        },
        window: None,
    }
}

fn between_steps(file: &'static str, verdict: &'static str, exit: i32, lo: f64, hi: f64) -> Spec {
    let one = Net::load("const_one.json");
    Spec {
        file,
        verdict,
        exit,
        model: Model {
            states: vec!["x"],
            period: 1.0,
            steps: 3,
            initial: vec![[0.0, 0.01]],
            control: Box::new(move |_, x, _| vec![sat(one.at(x[0]), -2.0, 2.0)]),
            rhs: Box::new(|_, u| vec![u[0]]),
            update: no_update(),
            unsafe_sets: vec![("band", Box::new(move |x, tol| lo - tol <= x[0] && x[0] <= hi + tol))],
        },
        window: None,
    }
}

fn window() -> Spec {
    let one = Net::load("const_one.json");
    Spec {
        file: "window.hnn",
        verdict: "safe",
        exit: 0,
        model: Model {
            states: vec!["x", "y"],
            period: 0.5,
            steps: 20,
            initial: vec![[0.0, 0.1], [4.0, 4.5]],
            control: Box::new(move |_, x, _| vec![sat(one.at(x[0]), -2.0, 2.0)]),
            rhs: Box::new(|_, u| vec![u[0], 0.0]),
            update: no_update(),
            unsafe_sets: vec![("beyond", Box::new(|x, tol| x[0] >= 10.4 - tol))],
        },
        window: Some((vec![[0.0, 3.0], [5.5, 10.0]], [7.0, 9.5])),
    }
}

fn window_wide() -> Spec {
    let one = Net::load("const_one.json");
    Spec {
        file: "window_wide.hnn",
        verdict: "safe",
        exit: 0,
        model: Model {
            states: vec!["x", "y"],
            period: 0.5,
            steps: 100,
            initial: vec![[0.0, 2.0], [20.0, 25.0]],
            control: Box::new(move |_, x, _| vec![sat(one.at(x[0]), -2.0, 2.0)]),
            rhs: Box::new(|_, u| vec![u[0], 0.0]),
            update: no_update(),
            unsafe_sets: vec![("beyond", Box::new(|x, tol| x[0] >= 53.0 - tol))],
        },
        window: Some((vec![[0.0, 10.0], [35.0, 50.0]], [40.0, 50.0])),
    }
}

/// `nonlinear_mixed.hnn`: the control of `nonlinear.hnn` from two networks, each with its
/// own method (0.25 * (-x) + 0.5 * (-0.5 x) = -0.5 x).
fn nonlinear_mixed() -> Spec {
    let (one, half) = (Net::load("neg_gain_1.json"), Net::load("neg_gain_half.json"));
    let mut spec = nonlinear();
    spec.file = "nonlinear_mixed.hnn";
    spec.model.control = Box::new(move |_, x, _| vec![sat(0.25 * one.at(x[0]) + 0.5 * half.at(x[0]), -10.0, 10.0)]);
    spec
}

fn nonlinear() -> Spec {
    let gain = Net::load("neg_gain_half.json");
    Spec {
        file: "nonlinear.hnn",
        verdict: "safe",
        exit: 0,
        model: Model {
            states: vec!["x", "t"],
            period: 0.1,
            steps: 20,
            initial: vec![[0.9, 1.1], [0.0, 0.0]],
            control: Box::new(move |_, x, _| vec![sat(gain.at(x[0]), -10.0, 10.0)]),
            rhs: Box::new(|x, u| vec![-x[0] * x[0] * x[0] + u[0], 1.0]),
            update: no_update(),
            unsafe_sets: vec![
                ("low", Box::new(|x, tol| x[0] <= 0.2 + tol)),
                ("high", Box::new(|x, tol| x[0] >= 1.13 - tol)),
                ("late", Box::new(|x, tol| x[0] >= 0.43 - tol && x[1] >= 1.05 - tol)),
            ],
        },
        window: None,
    }
}

// ---------------------------------------------------------------------------------------
// The checks
// ---------------------------------------------------------------------------------------

const BOX_TOL: f64 = 1e-9;
const SET_TOL: f64 = 1e-6;

/// One flowpipe entry: its time interval and box.
type Entry = ([f64; 2], Vec<[f64; 2]>);

/// Flowpipe entries bucketed by control period for fast lookup.
struct Flowpipe {
    period: f64,
    buckets: Vec<Vec<Entry>>,
}

impl Flowpipe {
    fn new(file: &str, result: &Value, m: &Model) -> Flowpipe {
        let entries = arr(&result["flowpipe"], &format!("{file}: flowpipe"));
        assert!(!entries.is_empty(), "{file}: the SAFE report has an empty flowpipe");
        let nb = m.steps + 2;
        let mut buckets = vec![Vec::new(); nb];
        let mut t_max = f64::NEG_INFINITY;
        for e in entries {
            let t = vec_of(&e["t"], &format!("{file}: flowpipe t"));
            assert_eq!(t.len(), 2, "{file}: flowpipe `t` is not an interval: {e}");
            assert!(t[0] <= t[1], "{file}: flowpipe `t` is empty: {e}");
            let bx: Vec<[f64; 2]> = arr(&e["box"], &format!("{file}: flowpipe box"))
                .iter()
                .map(|iv| {
                    let iv = vec_of(iv, &format!("{file}: flowpipe box"));
                    assert!(iv.len() == 2 && iv[0] <= iv[1], "{file}: bad flowpipe interval in {e}");
                    [iv[0], iv[1]]
                })
                .collect();
            assert_eq!(bx.len(), m.states.len(), "{file}: flowpipe box has the wrong dimension: {e}");
            t_max = t_max.max(t[1]);
            let k0 = ((t[0] / m.period).floor().max(0.0) as usize).min(nb - 1);
            let k1 = ((t[1] / m.period).floor().max(0.0) as usize).min(nb - 1);
            for bucket in buckets.iter_mut().take(k1 + 1).skip(k0) {
                bucket.push(([t[0], t[1]], bx.clone()));
            }
        }
        let horizon = m.steps as f64 * m.period;
        assert!(t_max >= horizon - BOX_TOL, "{file}: the flowpipe ends at t = {t_max}, before the horizon {horizon}");
        Flowpipe { period: m.period, buckets }
    }

    fn contains(&self, t: f64, x: &[f64]) -> bool {
        let k = (t / self.period).floor().max(0.0) as usize;
        let lo = k.saturating_sub(1);
        let hi = (k + 1).min(self.buckets.len() - 1);
        (lo..=hi).any(|b| {
            self.buckets[b].iter().any(|(ti, bx)| {
                ti[0] - BOX_TOL <= t
                    && t <= ti[1] + BOX_TOL
                    && bx.iter().zip(x).all(|(iv, xi)| iv[0] - BOX_TOL <= *xi && *xi <= iv[1] + BOX_TOL)
            })
        })
    }
}

fn result_states(file: &str, result: &Value) -> Vec<String> {
    arr(&result["states"], &format!("{file}: states")).iter().map(|s| s.as_str().unwrap_or("").to_string()).collect()
}

fn in_initial(m: &Model, x: &[f64]) -> bool {
    x.len() == m.initial.len()
        && m.initial.iter().zip(x).all(|(iv, xi)| iv[0] - BOX_TOL <= *xi && *xi <= iv[1] + BOX_TOL)
}

/// The UNSAFE checks: a counterexample from the initial set that the independent
/// simulation confirms.
fn check_counterexample(spec: &Spec, result: &Value) {
    let file = spec.file;
    let m = &spec.model;
    let cx = &result["counterexample"];
    assert!(cx.is_object(), "{file}: UNSAFE without a counterexample: {result}");
    // UNSAFE only with the validated replay's proof, starting where the trajectory does.
    let proof = &cx["proof"];
    assert!(proof.is_object(), "{file}: UNSAFE without a validated proof: {cx}");
    let init = vec_of(&cx["initial"], &format!("{file}: counterexample initial"));
    for (i, (s, v)) in arr(&proof["start"], "proof start").iter().zip(&init).enumerate() {
        let s = vec_of(s, "proof start box");
        assert!(s[0] <= *v && *v <= s[1], "{file}: proof start {i} {s:?} does not hold the initial value {v}");
    }
    assert!(in_initial(m, &init), "{file}: counterexample initial {init:?} is not in the initial set {:?}", m.initial);
    let set = cx["unsafe"].as_str().unwrap_or("");
    assert!(m.unsafe_sets.iter().any(|(n, _)| *n == set), "{file}: counterexample names unknown unsafe set `{set}`");
    let at = f64_of(&cx["at"], &format!("{file}: counterexample at"));
    let horizon = m.steps as f64 * m.period;
    assert!((-BOX_TOL..=horizon + BOX_TOL).contains(&at), "{file}: counterexample time {at} outside [0, {horizon}]");
    let test: &SetTest = match m.unsafe_sets.iter().find(|(n, _)| *n == set) {
        Some((_, t)) => t,
        None => unreachable!(),
    };
    // The state at exactly `at` ...
    let upto = simulate(m, &init, SET_TOL, Some(at));
    let last = upto.points.last().map(|p| p.1.clone()).unwrap_or_default();
    let at_hit = test(&last, SET_TOL);
    // ... or anywhere along the trajectory, sub-step by sub-step.
    let full = simulate(m, &init, SET_TOL, None);
    let anywhere =
        full.first_unsafe.map(|(n, _)| n == set).unwrap_or(false) || full.points.iter().any(|(_, x)| test(x, SET_TOL));
    assert!(
        at_hit || anywhere,
        "{file}: the independent simulation from the counterexample {init:?} does not enter `{set}` \
         (state at t = {at}: {last:?}; first unsafe met: {:?})",
        full.first_unsafe
    );
}

/// The SAFE checks: sampled trajectories (hnnc's and ours) lie in the flowpipe. With
/// `violating` (an UNSAFE spec run with `--flowpipe-always`) trajectories may enter unsafe
/// sets, and must lie in the flowpipe all the same.
fn check_containment(spec: &Spec, result: &Value, dir: &Path, violating: bool) {
    let file = spec.file;
    let m = &spec.model;
    let fp = Flowpipe::new(file, result, m);
    let traj_path = dir.join("trajectories.json");
    let out = hnnc(&[
        "simulate",
        &spec_path(file).display().to_string(),
        "--samples",
        "2000",
        "--seed",
        "7",
        "--out",
        &traj_path.display().to_string(),
    ]);
    let code = if violating { 1 } else { 0 };
    assert_eq!(out.status.code(), Some(code), "{file}: `hnnc simulate` (violations: {violating})\n{}", show(&out));
    let tj = read_json(&traj_path, file);
    let blocks = arr(&tj["blocks"], &format!("{file}: trajectory blocks"));
    assert_eq!(blocks.len(), 1, "{file}: expected one simulated block");
    let block = &blocks[0];
    let names: Vec<String> = arr(&block["states"], file).iter().map(|s| s.as_str().unwrap_or("").to_string()).collect();
    assert_eq!(names, m.states, "{file}: trajectory file state order");
    let trajs = arr(&block["trajectories"], &format!("{file}: trajectories"));
    assert!(trajs.len() >= 100, "{file}: only {} trajectories written", trajs.len());
    let mut checked = 0usize;
    for tr in trajs {
        let sample = &tr["sample"];
        assert!(
            violating || tr["violation"].is_null(),
            "{file}: sample {sample} violates a SAFE spec: {}",
            tr["violation"]
        );
        let init = vec_of(&tr["initial"], file);
        assert!(in_initial(m, &init), "{file}: sample {sample} initial {init:?} outside the initial set");
        let times = vec_of(&tr["times"], file);
        let states = arr(&tr["states"], file);
        assert_eq!(times.len(), states.len(), "{file}: sample {sample}: times and states differ in length");
        // hnnc's own samples.
        for (t, x) in times.iter().zip(states) {
            let x = vec_of(x, file);
            assert!(
                fp.contains(*t, &x),
                "{file}: sample {sample} (hnnc simulate) at t = {t}, state {x:?} is in no flowpipe box of its time"
            );
            checked += 1;
        }
        // The independent simulation from the same initial state, between steps as well.
        let ours = simulate(m, &init, 0.0, None);
        assert!(
            violating || ours.first_unsafe.is_none(),
            "{file}: the independent simulation from {init:?} meets {:?}: the spec's exact answer is wrong",
            ours.first_unsafe
        );
        // Our loop is the spec's loop: the same states at the control steps (a violating
        // sample ends at its violation, which is no control step).
        let stopped = !tr["violation"].is_null();
        if !stopped {
            assert_eq!(ours.at_steps.len(), times.len(), "{file}: sample {sample}: number of steps");
        }
        for (k, (a, b)) in ours.at_steps.iter().zip(states).enumerate() {
            if stopped && (times[k] - k as f64 * m.period).abs() > BOX_TOL {
                continue;
            }
            let b = vec_of(b, file);
            for (ai, bi) in a.iter().zip(&b) {
                assert!(
                    (ai - bi).abs() <= SET_TOL,
                    "{file}: sample {sample} step {k}: independent simulation {a:?} vs hnnc simulate {b:?}"
                );
            }
        }
        for (t, x) in &ours.points {
            assert!(
                fp.contains(*t, x),
                "{file}: independent simulation from {init:?} at t = {t}, state {x:?} is in no flowpipe box of its time"
            );
            checked += 1;
        }
    }
    // Thousands more trajectories of the independent simulation, from initial states of a
    // fixed pseudo-random sequence (corners included: the box's extremes matter most).
    let d = m.initial.len();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..EXTRA_TRAJECTORIES {
        let init: Vec<f64> = (0..d)
            .map(|j| {
                let [lo, hi] = m.initial[j];
                if i < 1 << d.min(10) { if (i >> j) & 1 == 0 { lo } else { hi } } else { lo + (hi - lo) * next() }
            })
            .collect();
        let ours = simulate(m, &init, 0.0, None);
        assert!(
            violating || ours.first_unsafe.is_none(),
            "{file}: the independent simulation from {init:?} meets an unsafe set"
        );
        for (t, x) in &ours.points {
            assert!(
                fp.contains(*t, x),
                "{file}: independent simulation from {init:?} at t = {t}, state {x:?} is in no flowpipe box of its time"
            );
            checked += 1;
        }
    }
    assert!(checked > 0, "{file}: no point checked");
}

/// Trajectories of the independent simulation checked per SAFE spec, beyond hnnc's.
const EXTRA_TRAJECTORIES: usize = 2000;

fn check_windows(spec: &Spec, result: &Value) {
    let file = spec.file;
    let Some((exact, want)) = &spec.window else { return };
    let windows = arr(&result["windows"], &format!("{file}: windows"));
    let ws: Vec<Vec<f64>> = windows.iter().map(|w| vec_of(w, &format!("{file}: window"))).collect();
    for w in &ws {
        assert!(w.len() == 2 && w[0] <= w[1], "{file}: malformed window {w:?}");
        assert!(
            exact.iter().any(|e| e[0] - BOX_TOL <= w[0] && w[1] <= e[1] + BOX_TOL),
            "{file}: reported window {w:?} is not inside an exact safe window {exact:?} (unsound)"
        );
    }
    assert!(
        ws.iter().any(|w| w[0] <= want[0] && want[1] <= w[1]),
        "{file}: no reported window contains {want:?}: {ws:?}"
    );
}

fn run(spec: Spec) {
    let file = spec.file;
    let dir = temp_dir(file.trim_end_matches(".hnn"));
    let (out, report) = verify(file, &dir, 1);
    assert_eq!(report["format"], "hnnc-report", "{file}: report format");
    let results = arr(&report["results"], &format!("{file}: results"));
    assert_eq!(results.len(), 1, "{file}: expected one result per verify block (one block)");
    let result = &results[0];
    assert_eq!(
        result["verdict"].as_str(),
        Some(spec.verdict),
        "{file}: verdict (reason: {})\n{}",
        result["reason"],
        show(&out)
    );
    assert_eq!(result["met"], Value::Bool(true), "{file}: `met` (reason: {})", result["reason"]);
    assert_eq!(out.status.code(), Some(spec.exit), "{file}: exit code\n{}", show(&out));
    assert_eq!(result_states(file, result), spec.model.states, "{file}: report state order");
    check_windows(&spec, result);
    if spec.verdict == "unsafe" {
        check_counterexample(&spec, result);
    } else {
        check_containment(&spec, result, &dir, false);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--flowpipe-always` on an UNSAFE spec found by falsification first: without the flag
/// the flowpipe is empty; with it the reach sets over every step are reported next to the
/// counterexample (the verdict, `met`, the exit code and the counterexample unchanged), and
/// they hold every sampled trajectory, those that enter the unsafe set included.
fn flowpipe_always(spec: Spec) {
    let file = spec.file;
    let dir = temp_dir(&format!("{}-always", file.trim_end_matches(".hnn")));
    let (plain_out, plain) = verify(file, &dir, 1);
    let report = dir.join("report-always.json");
    let out = hnnc(&[
        "verify",
        &spec_path(file).display().to_string(),
        "--report",
        &report.display().to_string(),
        "--jobs",
        "1",
        "--quiet",
        "--flowpipe-always",
    ]);
    let always = read_json(&report, file);
    let (a, b) = (&plain["results"][0], &always["results"][0]);
    for (r, o, what) in [(a, &plain_out, "without the flag"), (b, &out, "with --flowpipe-always")] {
        assert_eq!(r["verdict"], "unsafe", "{file} {what}: {}", r["reason"]);
        assert_eq!(r["answer"], "unsafe", "{file} {what}");
        assert_eq!(r["met"], Value::Bool(true), "{file} {what}");
        assert_eq!(o.status.code(), Some(1), "{file} {what}\n{}", show(o));
        check_counterexample(&spec, r);
    }
    assert!(arr(&a["flowpipe"], file).is_empty(), "{file}: falsification answered first, yet a flowpipe: {a}");
    assert_eq!(a["counterexample"], b["counterexample"], "{file}: the flag changed the counterexample");
    let steps: std::collections::BTreeSet<u64> =
        arr(&b["flowpipe"], file).iter().filter_map(|e| e["step"].as_u64()).collect();
    assert_eq!(steps.len(), spec.model.steps, "{file}: the flowpipe misses steps: {steps:?}");
    assert!(b["flowpipe_stopped"].is_null(), "{file}: {}", b["flowpipe_stopped"]);
    let reason = b["reason"].as_str().unwrap_or("");
    assert!(reason.contains("control steps are in the flowpipe"), "{file}: {reason}");
    // The reach set overlaps the unsafe set the counterexample enters (the analysis went on
    // through it): a box of the entry's time holds the proved state there, which is inside.
    let set = b["counterexample"]["unsafe"].as_str().unwrap_or("");
    let test = match spec.model.unsafe_sets.iter().find(|(n, _)| *n == set) {
        Some((_, t)) => t,
        None => panic!("{file}: unknown set `{set}`"),
    };
    let proof = &b["counterexample"]["proof"];
    let entry = vec_of(&proof["entry"], file);
    let state: Vec<f64> =
        arr(&proof["state"], file).iter().map(|iv| vec_of(iv, file)).map(|iv| (iv[0] + iv[1]) / 2.0).collect();
    assert!(test(&state, SET_TOL), "{file}: the proved state {state:?} is not in `{set}`");
    let fp = Flowpipe::new(file, b, &spec.model);
    assert!(
        fp.contains(entry[0], &state),
        "{file}: no flowpipe box at t = {} holds the state {state:?} in `{set}`",
        entry[0]
    );
    check_containment(&spec, b, &dir, true);
    let _ = std::fs::remove_dir_all(&dir);
}

fn strip_wall(v: &mut Value) {
    match v {
        Value::Object(map) => {
            map.remove("wall_s");
            for (_, x) in map.iter_mut() {
                strip_wall(x);
            }
        }
        Value::Array(a) => a.iter_mut().for_each(strip_wall),
        _ => {}
    }
}

fn deterministic(file: &str) {
    let dir = temp_dir(&format!("{}-jobs", file.trim_end_matches(".hnn")));
    let (o1, mut r1) = verify(file, &dir, 1);
    let (o2, mut r2) = verify(file, &dir, 2);
    assert_eq!(o1.status.code(), o2.status.code(), "{file}: exit codes differ between --jobs 1 and 2");
    strip_wall(&mut r1);
    strip_wall(&mut r2);
    assert!(r1 == r2, "{file}: the report with --jobs 1 differs from the one with --jobs 2");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// One test per spec
// ---------------------------------------------------------------------------------------

#[test]
fn switched_safe() {
    run(switched("switched.hnn", "safe", 0, 1.55));
}

#[test]
fn switched_unsafe() {
    run(switched("switched_unsafe.hnn", "unsafe", 1, 1.45));
}

#[test]
fn reports_do_not_depend_on_jobs_switched() {
    deterministic("switched.hnn");
}

#[test]
fn constant_safe() {
    run(constant("constant_safe.hnn", "safe", 0, 2.525));
}

#[test]
fn constant_unsafe() {
    run(constant("constant_unsafe.hnn", "unsafe", 1, 2.475));
}

#[test]
fn linear_relu_safe() {
    run(linear_relu());
}

#[test]
fn hier_gap_safe() {
    run(hier_gap());
}

/// Mixed methods (behavior network by Bernstein, motion networks by Taylor models and by
/// interval propagation): the flowpipes still hold every simulated trajectory.
#[test]
fn hier_gap_mixed_methods_safe() {
    run(Spec { file: "hier_gap_mixed.hnn", ..hier_gap() });
}

#[test]
fn nonlinear_mixed_methods_safe() {
    run(nonlinear_mixed());
}

#[test]
fn single_gap_unsafe() {
    run(single_gap());
}

#[test]
fn timed_update_safe() {
    run(timed_update());
}

#[test]
fn between_steps_unsafe() {
    run(between_steps("between_steps_unsafe.hnn", "unsafe", 1, 0.4, 0.5));
}

#[test]
fn between_steps_safe() {
    run(between_steps("between_steps_safe.hnn", "safe", 0, 3.1, 3.2));
}

#[test]
fn window_found() {
    run(window());
}

#[test]
fn window_wide_found() {
    run(window_wide());
}

#[test]
fn nonlinear_safe() {
    run(nonlinear());
}

#[test]
fn reports_do_not_depend_on_jobs_hierarchical() {
    deterministic("hier_gap.hnn");
}

#[test]
fn reports_do_not_depend_on_jobs_single() {
    deterministic("linear_relu.hnn");
}

#[test]
fn flowpipe_always_constant_unsafe() {
    flowpipe_always(constant("constant_unsafe.hnn", "unsafe", 1, 2.475));
}

#[test]
fn flowpipe_always_single_gap() {
    flowpipe_always(single_gap());
}
