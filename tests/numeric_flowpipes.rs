//! Validated flowpipes against simulation: thousands of trajectories, integrated by
//! RK4 with small steps from initial points (and input/parameter values) sampled in the
//! initial set, stay inside every segment's Taylor model (evaluated at the trajectory's
//! cell coordinates and normalised time) and inside the segment hull, up to the
//! reference integrator's own error `SIM_TOL`; and the flowpipe is not much wider than
//! the sampled spread (so a loose but sound answer fails).

#![allow(clippy::disallowed_methods)] // the tests compare libm itself against the reference

#[path = "numeric_common/mod.rs"]
mod common;

use common::rk4;
use hnnc::numeric::{Expr, FlowError, FlowSettings, Flowpipe, Input, Interval, TaylorModel, flowpipe, flowpipe_steps};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};

/// Bound on the RK4 reference error (steps of at most 2e-3 over a few seconds: ~1e-11).
const SIM_TOL: f64 = 1e-9;

/// Largest end-set width over the sampled spread for a model input with a remainder.
const END_RATIO_MODEL_INPUT: f64 = 1.3;

/// Trajectories checked with the rigorous interval evaluation of the models.
const RIGOROUS_TRAJECTORIES: usize = 100;

type Field = dyn Fn(&[f64], &[f64]) -> Vec<f64>;

struct Check {
    /// Largest ratio over segments of hull width to sampled spread (worst state).
    segment_ratio: f64,
    /// Ratio of the end-set bound width (linear dominated bounder) to the sampled end
    /// spread (worst state).
    end_ratio: f64,
    samples: usize,
}

/// Cell points: the corners of `[-1, 1]^n` plus random points; for each also a random
/// choice of the extra values (inputs / parameters) from `extra`.
fn cell_points(n: usize, count: usize, extra: &[Interval], rng: &mut TestRng) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut pts = Vec::new();
    for c in 0..(1usize << n) {
        let z: Vec<f64> = (0..n).map(|i| if c >> i & 1 == 1 { 1.0 } else { -1.0 }).collect();
        for e in 0..(1usize << extra.len()) {
            let u = extra.iter().enumerate().map(|(j, iv)| if e >> j & 1 == 1 { iv.hi() } else { iv.lo() }).collect();
            pts.push((z.clone(), u));
        }
    }
    while pts.len() < count {
        let z = (0..n).map(|_| rng.random_range(-1.0..=1.0)).collect();
        let u = extra.iter().map(|iv| iv.lo() + (iv.hi() - iv.lo()) * rng.random_range(0.0..=1.0)).collect();
        pts.push((z, u));
    }
    pts
}

/// Checks the chained flowpipes `fps` (each of length `h`) of the field `f` from the
/// box `init`, with constant extra values in `extra`.
fn check(fps: &[Flowpipe], f: &Field, init: &[Interval], extra: &[Interval], h: f64, count: usize) -> Check {
    let n = init.len();
    let mut rng = TestRunner::new(Config::default()).new_rng();
    let box_tms = TaylorModel::from_box(init, 1).unwrap();
    let taus = [-1.0, -0.4, 0.3, 1.0];
    let nseg: usize = fps.iter().map(|fp| fp.segments.len()).sum();
    let mut seg_min = vec![vec![f64::INFINITY; n]; nseg];
    let mut seg_max = vec![vec![f64::NEG_INFINITY; n]; nseg];
    let mut end_min = vec![f64::INFINITY; n];
    let mut end_max = vec![f64::NEG_INFINITY; n];
    let mut samples = 0;
    for (traj, (z, u)) in cell_points(n, count, extra, &mut rng).into_iter().enumerate() {
        let mut x: Vec<f64> = box_tms.iter().map(|tm| tm.poly().eval_approx(&z)).collect();
        let field = |s: &[f64]| f(s, &u);
        let mut t_now = 0.0;
        let mut seg_index = 0;
        for (k, fp) in fps.iter().enumerate() {
            let t0 = k as f64 * h;
            for seg in &fp.segments {
                for &tau in &taus {
                    let t = t0 + seg.start + seg.step * (tau + 1.0) / 2.0;
                    let dt = t - t_now;
                    if dt > 0.0 {
                        x = rk4(&field, &x, dt, (dt / 2e-3).ceil() as usize);
                        t_now = t;
                    }
                    let mut zt = z.clone();
                    zt.push(tau);
                    for i in 0..n {
                        // rigorous evaluation for the first trajectories; afterwards the
                        // f64 value of the polynomial plus the remainder (its rounding error
                        // ~1e-15 is far below SIM_TOL), which is much faster
                        let m = &seg.models[i];
                        let e = if traj < RIGOROUS_TRAJECTORIES {
                            m.eval_point(&zt)
                        } else {
                            let v = m.poly().eval_approx(&zt);
                            Interval::new(v + m.remainder().lo(), v + m.remainder().hi()).unwrap()
                        };
                        assert!(
                            e.lo() - SIM_TOL <= x[i] && x[i] <= e.hi() + SIM_TOL,
                            "state {i} = {} outside model {e} at t = {t} (z = {z:?}, u = {u:?})",
                            x[i]
                        );
                        let hl = seg.hull[i];
                        assert!(hl.lo() - SIM_TOL <= x[i] && x[i] <= hl.hi() + SIM_TOL, "state {i} outside hull {hl}");
                        seg_min[seg_index][i] = seg_min[seg_index][i].min(x[i]);
                        seg_max[seg_index][i] = seg_max[seg_index][i].max(x[i]);
                    }
                    samples += 1;
                }
                seg_index += 1;
            }
        }
        for i in 0..n {
            end_min[i] = end_min[i].min(x[i]);
            end_max[i] = end_max[i].max(x[i]);
        }
    }
    let mut segment_ratio: f64 = 0.0;
    let mut s = 0;
    for fp in fps {
        for seg in &fp.segments {
            for i in 0..n {
                let spread = seg_max[s][i] - seg_min[s][i];
                if spread > 1e-6 {
                    segment_ratio = segment_ratio.max(seg.hull[i].width_up() / spread);
                }
            }
            s += 1;
        }
    }
    let end = &fps[fps.len() - 1].end;
    let mut end_ratio: f64 = 0.0;
    for i in 0..n {
        let spread = end_max[i] - end_min[i];
        if spread > 1e-6 {
            end_ratio = end_ratio.max(end[i].bound_ldb(4).width_up() / spread);
        }
    }
    Check { segment_ratio, end_ratio, samples }
}

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi).unwrap()
}

#[test]
fn double_integrator_with_input_model_is_exact() {
    // the input u in [-0.5, 0.5] is a third cell variable: the solution is polynomial
    let init = [iv(0.0, 0.2), iv(1.0, 1.1)];
    let u = iv(-0.5, 0.5);
    let cell = TaylorModel::from_box(&[init[0], init[1], u], 4).unwrap();
    let rhs = vec![Expr::state(1), Expr::input(0)];
    let s = FlowSettings { order: 4, max_step: 0.25, ..FlowSettings::default() };
    let fp = flowpipe(&rhs, &cell[..2], &[Input::Model(cell[2].clone())], &[], 1.0, &s).unwrap();
    // exact solution at t = 1: x = x0 + v0 + u/2, v = v0 + u
    let ex = fp.end[0].bound();
    let ev = fp.end[1].bound();
    assert!((ex.lo() - 0.75).abs() < 1e-12 && (ex.hi() - 1.55).abs() < 1e-12, "{ex}");
    assert!((ev.lo() - 0.5).abs() < 1e-12 && (ev.hi() - 1.6).abs() < 1e-12, "{ev}");
    for m in &fp.end {
        assert!(m.remainder().width_up() < 1e-12, "{}", m.remainder());
    }
}

#[test]
fn double_integrator_with_interval_input() {
    // an interval input becomes a symbolic variable inside the step: the end set is exact
    let init = [iv(0.0, 0.2), iv(1.0, 1.1)];
    let u = iv(-0.5, 0.5);
    let rhs = vec![Expr::state(1), Expr::input(0)];
    let tms = TaylorModel::from_box(&init, 4).unwrap();
    let s = FlowSettings { order: 4, max_step: 0.1, ..FlowSettings::default() };
    let fp = flowpipe(&rhs, &tms, &[Input::Interval(u)], &[], 1.0, &s).unwrap();
    let f = |x: &[f64], u: &[f64]| vec![x[1], u[0]];
    let c = check(std::slice::from_ref(&fp), &f, &init, &[u], 1.0, 1000);
    eprintln!(
        "double integrator: {} samples, segment ratio {:.4}, end ratio {:.6}",
        c.samples, c.segment_ratio, c.end_ratio
    );
    assert!(c.end_ratio < 1.0 + 1e-9, "end ratio {}", c.end_ratio);
    assert!(c.segment_ratio < 1.15, "segment ratio {}", c.segment_ratio);
}

#[test]
fn model_input_remainder_is_one_value_per_trajectory() {
    // u = 0.2 + 0.5 w + r: w a constant third state, r in [-0.05, 0.05] one number per
    // trajectory (a network bound's remainder). With symbolic remainders r is a variable
    // inside each step, so a narrower variable (or a remainder forgotten between
    // sub-steps) fails the samples at r's ends; both ways are sound, the variable tighter.
    let init = [iv(0.0, 0.2), iv(1.0, 1.1), iv(-0.1, 0.1)];
    let r = iv(-0.05, 0.05);
    let tms = TaylorModel::from_box(&init, 4).unwrap();
    let u = tms[2].mul_scalar(0.5).add_interval(iv(0.15, 0.25));
    assert!(u.remainder().width_up() > 0.099);
    let rhs = vec![Expr::state(1), -(Expr::state(0).sin()) + Expr::input(0), Expr::constant(0.0)];
    let f = |x: &[f64], e: &[f64]| vec![x[1], -x[0].sin() + 0.2 + 0.5 * x[2] + e[0], 0.0];
    let mut ratios = Vec::new();
    for symbolic_remainders in [false, true] {
        let s = FlowSettings { order: 4, max_step: 0.25, symbolic_remainders, ..FlowSettings::default() };
        let fps = flowpipe_steps(&rhs, &tms, &[Input::Model(u.clone())], &[], 0.5, 4, &s).unwrap();
        let c = check(&fps, &f, &init, &[r], 0.5, 1000);
        eprintln!(
            "model input with remainder (symbolic {symbolic_remainders}): {} samples, segment ratio {:.4}, \
             end ratio {:.6}",
            c.samples, c.segment_ratio, c.end_ratio
        );
        ratios.push(c.end_ratio);
    }
    assert!(ratios[1] < END_RATIO_MODEL_INPUT, "end ratio {}", ratios[1]);
    assert!(ratios[1] < ratios[0], "the symbolic remainder is not tighter: {ratios:?}");
}

#[test]
fn linear_flow_is_tight_up_to_rounding() {
    // u = 0: the solution x0 + v0 t is polynomial; the remainder must be rounding-sized
    let init = [iv(0.0, 0.2), iv(1.0, 1.1)];
    let rhs = vec![Expr::state(1), Expr::constant(0.0)];
    let tms = TaylorModel::from_box(&init, 3).unwrap();
    let s = FlowSettings { order: 3, max_step: 0.5, initial_remainder: 1e-15, ..FlowSettings::default() };
    let fp = flowpipe(&rhs, &tms, &[], &[], 2.0, &s).unwrap();
    for m in &fp.end {
        assert!(m.remainder().width_up() < 1e-13, "{}", m.remainder());
    }
    let b = fp.end[0].bound();
    assert!((b.lo() - 2.0).abs() < 1e-13 && (b.hi() - 2.4).abs() < 1e-13, "{b}");
}

#[test]
fn damped_oscillator_with_uncertain_parameter() {
    // one control step with the damping as an interval parameter
    let init = [iv(0.9, 1.1), iv(-0.1, 0.1)];
    let c = iv(0.15, 0.25);
    let rhs = vec![Expr::state(1), -Expr::state(0) - Expr::param(0) * Expr::state(1)];
    let tms = TaylorModel::from_box(&init, 6).unwrap();
    let s = FlowSettings { order: 6, max_step: 0.1, ..FlowSettings::default() };
    let fp = flowpipe(&rhs, &tms, &[], &[c], 0.5, &s).unwrap();
    let f = |x: &[f64], p: &[f64]| vec![x[1], -x[0] - p[0] * x[1]];
    let r = check(std::slice::from_ref(&fp), &f, &init, &[c], 0.5, 1000);
    eprintln!(
        "damped oscillator (param): {} samples, segment ratio {:.4}, end ratio {:.4}",
        r.samples, r.segment_ratio, r.end_ratio
    );
    assert!(r.end_ratio < 1.05, "end ratio {}", r.end_ratio);
    assert!(r.segment_ratio < 1.1, "segment ratio {}", r.segment_ratio);
}

#[test]
fn damped_oscillator_with_uncertain_parameter_over_six_steps() {
    // The parameter's correlation is forgotten between control steps, so the remainder
    // wraps: sound but about 5x the sampled spread after 3 s (measured 5.5). This
    // bound documents the known gap; `damped_oscillator_with_damping_as_state` shows
    // the remedy (1.04).
    let init = [iv(0.9, 1.1), iv(-0.1, 0.1)];
    let c = iv(0.15, 0.25);
    let rhs = vec![Expr::state(1), -Expr::state(0) - Expr::param(0) * Expr::state(1)];
    let tms = TaylorModel::from_box(&init, 6).unwrap();
    let s = FlowSettings { order: 6, max_step: 0.1, ..FlowSettings::default() };
    let fps = flowpipe_steps(&rhs, &tms, &[], &[c], 0.5, 6, &s).unwrap();
    let f = |x: &[f64], p: &[f64]| vec![x[1], -x[0] - p[0] * x[1]];
    let r = check(&fps, &f, &init, &[c], 0.5, 1000);
    eprintln!("damped oscillator (param, 3 s): segment ratio {:.4}, end ratio {:.4}", r.segment_ratio, r.end_ratio);
    assert!(r.end_ratio < 8.0, "end ratio {}", r.end_ratio);
}

#[test]
fn damped_oscillator_with_damping_as_state() {
    // over 3 s (6 chained steps) the uncertain damping is a state with zero derivative
    let init = [iv(0.9, 1.1), iv(-0.1, 0.1), iv(0.15, 0.25)];
    let rhs = vec![Expr::state(1), -Expr::state(0) - Expr::state(2) * Expr::state(1), Expr::constant(0.0)];
    let tms = TaylorModel::from_box(&init, 6).unwrap();
    let s = FlowSettings { order: 6, max_step: 0.1, ..FlowSettings::default() };
    let fps = flowpipe_steps(&rhs, &tms, &[], &[], 0.5, 6, &s).unwrap();
    let f = |x: &[f64], _: &[f64]| vec![x[1], -x[0] - x[2] * x[1], 0.0];
    let r = check(&fps, &f, &init, &[], 0.5, 1000);
    eprintln!(
        "damped oscillator (state): {} samples, segment ratio {:.4}, end ratio {:.4}",
        r.samples, r.segment_ratio, r.end_ratio
    );
    assert!(r.end_ratio < 1.02, "end ratio {}", r.end_ratio);
    assert!(r.segment_ratio < 1.1, "segment ratio {}", r.segment_ratio);
}

#[test]
fn van_der_pol() {
    let init = [iv(1.25, 1.35), iv(2.25, 2.35)];
    let x = Expr::state(0);
    let y = Expr::state(1);
    let rhs = vec![y.clone(), (Expr::constant(1.0) - x.clone().pow(2)) * y - x];
    let tms = TaylorModel::from_box(&init, 6).unwrap();
    let s = FlowSettings { order: 6, max_step: 0.05, ..FlowSettings::default() };
    let fps = flowpipe_steps(&rhs, &tms, &[], &[], 0.5, 3, &s).unwrap();
    let f = |x: &[f64], _: &[f64]| vec![x[1], (1.0 - x[0] * x[0]) * x[1] - x[0]];
    let r = check(&fps, &f, &init, &[], 0.5, 1500);
    eprintln!("van der pol: {} samples, segment ratio {:.4}, end ratio {:.4}", r.samples, r.segment_ratio, r.end_ratio);
    assert!(r.end_ratio < 1.02, "end ratio {}", r.end_ratio);
    assert!(r.segment_ratio < 1.1, "segment ratio {}", r.segment_ratio);
}

fn pendulum_rhs() -> Vec<Expr> {
    vec![Expr::state(1), -Expr::state(0).sin()]
}

/// 20 control steps of 0.2 s, each starting from the previous step's end models.
fn pendulum_flowpipes() -> (Vec<Flowpipe>, [Interval; 2]) {
    let init = [iv(0.5, 0.6), iv(0.0, 0.05)];
    let tms = TaylorModel::from_box(&init, 6).unwrap();
    let s = FlowSettings { order: 6, max_step: 0.1, ..FlowSettings::default() };
    (flowpipe_steps(&pendulum_rhs(), &tms, &[], &[], 0.2, 20, &s).unwrap(), init)
}

#[test]
fn pendulum_sound_and_tight() {
    let (fps, init) = pendulum_flowpipes();
    let f = |x: &[f64], _: &[f64]| vec![x[1], -libm::sin(x[0])];
    let r = check(&fps, &f, &init, &[], 0.2, 1000);
    eprintln!("pendulum: {} samples, segment ratio {:.4}, end ratio {:.4}", r.samples, r.segment_ratio, r.end_ratio);
    assert!(r.end_ratio < 1.02, "end ratio {}", r.end_ratio);
    assert!(r.segment_ratio < 1.1, "segment ratio {}", r.segment_ratio);
}

#[test]
fn done_when_pendulum_theta_stays_above_minus_0_62() {
    let (fps, _) = pendulum_flowpipes();
    let mut min_theta = f64::INFINITY;
    let mut covered = 0.0;
    for fp in &fps {
        for seg in &fp.segments {
            min_theta = min_theta.min(seg.hull[0].lo());
            covered += seg.step;
        }
    }
    // the linear dominated bounder on the segment models is at least as tight
    let min_ldb =
        fps.iter().flat_map(|fp| &fp.segments).map(|seg| seg.models[0].bound_ldb(4).lo()).fold(f64::INFINITY, f64::min);
    eprintln!("pendulum: proven theta >= {min_theta} (hull), >= {min_ldb} (LDB) over {covered} s");
    assert!(min_ldb >= min_theta && min_ldb < -0.6022);
    assert!((covered - 4.0f64).abs() < 1e-9);
    assert!(min_theta > -0.62, "min theta bound {min_theta}");
    // tight as well: the true minimum is about -0.6022
    assert!(min_theta < -0.6022);
}

#[test]
fn failures_are_typed_errors() {
    let init = TaylorModel::from_box(&[iv(0.5, 1.0)], 4).unwrap();
    // x' = x^2 blows up at t = 1 / x0 <= 2: no enclosure over 3 s
    let rhs = vec![Expr::state(0).pow(2)];
    let s = FlowSettings { order: 4, max_step: 0.5, min_step: 1e-3, ..FlowSettings::default() };
    assert!(flowpipe(&rhs, &init, &[], &[], 3.0, &s).is_err());
    // sqrt of a range reaching zero
    let rhs = vec![Expr::state(0).apply(hnnc::numeric::Univariate::Sqrt)];
    let init = TaylorModel::from_box(&[iv(-1.0, 1.0)], 4).unwrap();
    assert!(flowpipe(&rhs, &init, &[], &[], 0.1, &s).is_err());
    // dimension mismatch
    let rhs = vec![Expr::state(1)];
    assert!(flowpipe(&rhs, &init, &[], &[], 0.1, &s).is_err());
    assert!(flowpipe(&[Expr::input(0)], &init, &[], &[], 0.1, &s).is_err());
    assert!(flowpipe(&[Expr::state(0)], &init, &[], &[], -1.0, &s).is_err());
    // a deadline that has passed stops the flowpipe before its first sub-step; one ahead
    // changes nothing
    let init = TaylorModel::from_box(&[iv(0.5, 1.0)], 4).unwrap();
    let now = std::time::Instant::now();
    let late = FlowSettings { deadline: Some(now), ..s.clone() };
    assert_eq!(flowpipe(&[Expr::constant(1.0)], &init, &[], &[], 1.0, &late), Err(FlowError::Deadline));
    let ahead = FlowSettings { deadline: Some(now + std::time::Duration::from_secs(3600)), ..s.clone() };
    assert_eq!(
        flowpipe(&[Expr::constant(1.0)], &init, &[], &[], 1.0, &ahead),
        flowpipe(&[Expr::constant(1.0)], &init, &[], &[], 1.0, &s)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]

    #[test]
    fn random_small_boxes_of_the_pendulum_are_sound(c0 in -1.0..1.0f64, c1 in -1.0..1.0f64, r in 0.001..0.05f64) {
        let init = [iv(c0 - r, c0 + r), iv(c1 - r, c1 + r)];
        let tms = TaylorModel::from_box(&init, 5).unwrap();
        let s = FlowSettings { order: 5, max_step: 0.1, ..FlowSettings::default() };
        let fp = flowpipe(&pendulum_rhs(), &tms, &[], &[], 0.5, &s).unwrap();
        let f = |x: &[f64], _: &[f64]| vec![x[1], -libm::sin(x[0])];
        let res = check(std::slice::from_ref(&fp), &f, &init, &[], 0.5, 100);
        prop_assert!(res.end_ratio < 1.05);
    }
}
