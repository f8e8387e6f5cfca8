//! One validated sub-step: Picard iteration for the polynomial, then remainder
//! verification by the Schauder fixed-point test `P(p + J) - p ⊆ J`.
//!
//! Time is the last variable `tau in [-1, 1]`, mapped to `s = delta (tau + 1) / 2` in
//! `[0, delta]`, so the Picard operator is
//! `P(y)(z, tau) = x0(z) + delta/2 * integral_{-1}^{tau} f(y(z, sigma), u(z), p) dsigma`.
//! If `P(p + J) ⊆ p + J` for the convex set of all functions within `J` of `p`, the
//! operator has a fixed point there (Schauder); as `f` is locally Lipschitz the fixed
//! point is the unique solution, so the solution lies in `p + J`. Any later
//! `J' = bound(P(p + J) - p)` is then also a valid remainder (refinement).

use super::expr::{Env, Expr};
use super::settings::FlowSettings;
use crate::numeric::interval::Interval;
use crate::numeric::taylor::{NoTape, Record, Tape, TaylorModel, TmError, noted};

/// The fixed data of one sub-step.
pub(crate) struct StepProblem<'a> {
    pub(crate) rhs: &'a [Expr],
    /// Initial models (cell variables plus a time variable they do not depend on).
    pub(crate) x0: &'a [TaylorModel],
    pub(crate) inputs: &'a [TaylorModel],
    pub(crate) params: &'a [TaylorModel],
    /// Index of the time variable.
    pub(crate) time_var: usize,
    pub(crate) settings: &'a FlowSettings,
}

/// Outcome of one attempted sub-step.
pub(crate) enum StepOutcome {
    /// Verified models of `x(t0 + delta (tau + 1) / 2)` over the whole domain.
    Verified(Vec<TaylorModel>),
    /// Not verified at this step size.
    Failed,
}

/// The Picard image's distance to the polynomial, `P(p + J) - p`, as a function of the
/// states' remainders `J`: its polynomial part's bound per state and a tape whose replay
/// gives its remainder (`taylor::tape`). The polynomial part does not depend on `J`.
struct Image {
    bounds: Vec<Interval>,
    tape: Tape,
    outputs: Vec<usize>,
    scratch: Vec<Interval>,
}

impl Image {
    /// `bound(P(p + J) - p)` per state: the very intervals a full evaluation gives.
    fn at(&mut self, j: &[Interval]) -> Result<Vec<Interval>, TmError> {
        self.tape.replay(j, &mut self.scratch)?;
        Ok(self.bounds.iter().zip(&self.outputs).map(|(b, &o)| *b + self.scratch[o]).collect())
    }
}

impl StepProblem<'_> {
    /// The Picard operator applied to `y`, its operations noted on `rec` (a state's
    /// remainder as the replay's variable of that state). Sound under rounding.
    fn picard<R: Record>(
        &self,
        y: &[TaylorModel],
        delta: f64,
        rec: &mut R,
    ) -> Result<Vec<(TaylorModel, R::Id)>, TmError> {
        let env = Env { states: y, inputs: self.inputs, params: self.params };
        let half = Interval::point(delta * 0.5); // exact: power-of-two scaling of a normal number
        let mut out = Vec::with_capacity(y.len());
        for (f, x0) in self.rhs.iter().zip(self.x0) {
            let (g, ig) = f.eval_noted(&env, x0, rec)?;
            let (g, ig) = noted(rec, g.sweep_ruled(self.settings.cutoff), ig, ig);
            let (g, ig) = noted(rec, g.integrate_ruled(self.time_var)?, ig, ig);
            let integral = noted(rec, g.mul_interval_ruled(half), ig, ig);
            let start = rec.fixed(x0.remainder());
            out.push(noted(rec, x0.add_ruled(&integral.0)?, start, integral.1));
        }
        Ok(out)
    }

    /// The plain Picard image of `y`.
    fn picard_plain(&self, y: &[TaylorModel], delta: f64) -> Result<Vec<TaylorModel>, TmError> {
        Ok(self.picard(y, delta, &mut NoTape)?.into_iter().map(|(m, ())| m).collect())
    }

    /// `P(p + J) - p` recorded once, for replays at any `J`.
    fn image(&self, p: &[TaylorModel], delta: f64) -> Result<Image, TmError> {
        let mut tape = Tape::default();
        let py = self.picard(p, delta, &mut tape)?;
        let mut bounds = Vec::with_capacity(p.len());
        let mut outputs = Vec::with_capacity(p.len());
        for ((a, ia), b) in py.into_iter().zip(p) {
            let nb = b.neg();
            let ib = tape.fixed(nb.remainder());
            let (d, id) = noted(&mut tape, a.add_ruled(&nb)?, ia, ib);
            bounds.push(d.poly_bound());
            outputs.push(id);
        }
        Ok(Image { bounds, tape, outputs, scratch: Vec::new() })
    }

    /// Attempts one sub-step of length `delta`.
    pub(crate) fn step(&self, delta: f64) -> Result<StepOutcome, TmError> {
        let s = self.settings;
        // 1. polynomial part by plain Picard iteration (remainders ignored)
        let mut p: Vec<TaylorModel> = self.x0.iter().map(|x| x.with_remainder(Interval::ZERO)).collect();
        for _ in 0..=s.order {
            p = self
                .picard_plain(&p, delta)?
                .iter()
                .map(|x| x.sweep(s.cutoff).with_remainder(Interval::ZERO))
                .collect();
        }
        // 2. remainder guess and inflation until P(p + J) - p ⊆ J; every image of a guess
        // is a replay of one recorded evaluation (the polynomial parts do not change)
        let mut image = self.image(&p, delta)?;
        let zero = vec![Interval::ZERO; p.len()];
        let est = image.at(&zero)?;
        let seed = Interval::from_bounds(-s.initial_remainder, s.initial_remainder);
        let mut j: Vec<Interval> = est.iter().map(|e| inflate(e.hull(seed))).collect();
        let mut verified = false;
        for _ in 0..s.max_inflations {
            let img = image.at(&j)?;
            if img.iter().zip(&j).all(|(a, b)| b.encloses(*a)) {
                j = img;
                verified = true;
                break;
            }
            // Inflate only the states whose image escapes: inflating the verified ones too
            // keeps the ratio of a coupled pair (x1's image growing with x3's remainder)
            // fixed, and the guess never catches up.
            j = j.iter().zip(&img).map(|(a, b)| if a.encloses(*b) { *a } else { inflate(a.hull(*b)) }).collect();
        }
        if !verified {
            return Ok(StepOutcome::Failed);
        }
        // 3. refinement: each image of a valid remainder is valid
        for _ in 0..s.refinements {
            let img = image.at(&j)?;
            j = j.iter().zip(&img).map(|(a, b)| a.intersect(*b).unwrap_or(*a)).collect();
        }
        if j.iter().any(|x| too_wide(*x, s)) {
            return Ok(StepOutcome::Failed);
        }
        Ok(StepOutcome::Verified(p.iter().zip(&j).map(|(pi, ji)| pi.with_remainder(*ji)).collect()))
    }
}

/// Widens `x` by its own width (plus a tiny absolute amount) on both sides.
fn inflate(x: Interval) -> Interval {
    let w = x.width_up() + 1e-300;
    Interval::from_bounds(crate::numeric::rounding::sub_down(x.lo(), w), crate::numeric::rounding::add_up(x.hi(), w))
}

/// `true` when `x` is wider than allowed (or its width is NaN).
fn too_wide(x: Interval, s: &FlowSettings) -> bool {
    x.width_up().partial_cmp(&s.max_remainder_width) != Some(std::cmp::Ordering::Less)
        && x.width_up() != s.max_remainder_width
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One sub-step of `x' = x^2` from `x0 = 1` (solution `1 / (1 - t)`, blow-up at 1).
    fn outcome(delta: f64, order: u32) -> StepOutcome {
        let x0 = vec![TaylorModel::constant(2, order, Interval::ONE).unwrap()];
        let rhs = vec![Expr::state(0).pow(2)];
        let settings = FlowSettings { order, ..FlowSettings::default() };
        let p = StepProblem { rhs: &rhs, x0: &x0, inputs: &[], params: &[], time_var: 1, settings: &settings };
        p.step(delta).unwrap()
    }

    /// The replayed image is the full evaluation's, bit for bit, for remainder guesses
    /// of every size, over every operation of the right-hand side (sums, differences,
    /// products, powers, interval constants, division, compositions) and inputs and
    /// parameters with remainders of their own.
    #[test]
    fn replayed_images_are_the_full_evaluations() {
        let order = 4;
        let iv = |lo: f64, hi: f64| Interval::new(lo, hi).unwrap();
        let x0 = TaylorModel::from_box(&[iv(0.5, 0.7), iv(-0.2, 0.1), iv(1.0, 1.1)], order).unwrap();
        let x0: Vec<TaylorModel> = x0.iter().map(|m| m.extend_vars(4).unwrap().widen_remainder(1e-9)).collect();
        let u = TaylorModel::variable(4, order, 0).unwrap().mul_scalar(0.1).widen_remainder(1e-3);
        let prm = TaylorModel::constant(4, order, iv(0.9, 1.1)).unwrap();
        let (x, y, z) = (Expr::state(0), Expr::state(1), Expr::state(2));
        let rhs = vec![
            y.clone() * Expr::Range(iv(0.99, 1.01)) - x.clone().sin() + Expr::input(0),
            (x.clone() * z.clone()).tanh() - y.clone().pow(3) / Expr::constant(3.0) + -Expr::param(0),
            x.clone() / z.clone() + (y.clone() * Expr::constant(0.5) + Expr::constant(0.2)).exp() * Expr::param(0),
        ];
        let settings = FlowSettings { order, ..FlowSettings::default() };
        let inputs = [u];
        let params = [prm];
        let problem =
            StepProblem { rhs: &rhs, x0: &x0, inputs: &inputs, params: &params, time_var: 3, settings: &settings };
        let delta = 0.05;
        let mut p: Vec<TaylorModel> = x0.iter().map(|m| m.with_remainder(Interval::ZERO)).collect();
        for _ in 0..=order {
            p = problem.picard_plain(&p, delta).unwrap().iter().map(|m| m.with_remainder(Interval::ZERO)).collect();
        }
        let mut image = problem.image(&p, delta).unwrap();
        let mut checked = 0;
        for scale in [0.0, 1e-12, 1e-6, 1e-3, 0.1, 0.5, 2.0] {
            let j = vec![iv(-scale, scale * 0.5), iv(-scale * 0.25, scale), iv(-scale, scale)];
            let y: Vec<TaylorModel> = p.iter().zip(&j).map(|(m, r)| m.with_remainder(*r)).collect();
            let full: Result<Vec<Interval>, TmError> = problem
                .picard_plain(&y, delta)
                .and_then(|py| py.iter().zip(&p).map(|(a, b)| Ok(a.sub(b)?.bound())).collect());
            let replayed = image.at(&j);
            assert_eq!(replayed, full, "remainder guess of size {scale}");
            checked += usize::from(full.is_ok());
        }
        assert!(checked >= 5, "{checked}");
    }

    #[test]
    fn verification_rejects_a_step_past_blow_up() {
        assert!(matches!(outcome(1.5, 5), StepOutcome::Failed));
    }

    #[test]
    fn verification_accepts_a_short_step_and_encloses_the_solution() {
        match outcome(0.1, 5) {
            StepOutcome::Verified(m) => {
                let end = m[0].eval_point(&[0.0, 1.0]);
                assert!(end.contains(1.0 / 0.9), "{end}");
                assert!(end.width_up() < 1e-5);
            }
            StepOutcome::Failed => panic!("short step must verify"),
        }
    }

    #[test]
    fn verified_steps_enclose_the_solution_near_blow_up() {
        // Whenever a step is accepted, its model must contain 1 / (1 - t).
        let mut accepted = 0;
        for (order, k) in (1..=5).flat_map(|o| (1..40).map(move |k| (o, k))) {
            let delta = 0.025 * f64::from(k);
            if let StepOutcome::Verified(m) = outcome(delta, order) {
                accepted += 1;
                for j in 0..=20 {
                    let tau = -1.0 + 0.1 * f64::from(j);
                    let t = delta * (tau + 1.0) / 2.0;
                    let exact = 1.0 / (1.0 - t);
                    let e = m[0].eval_point(&[0.0, tau]);
                    let ok = e.lo() <= exact * (1.0 + 1e-14) && exact * (1.0 - 1e-14) <= e.hi();
                    assert!(ok, "order {order}, delta {delta}, t {t}: {e} vs {exact}");
                }
            }
        }
        assert!(accepted >= 10, "{accepted}");
    }
}
