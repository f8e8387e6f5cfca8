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
use crate::numeric::taylor::{TaylorModel, TmError};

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

impl StepProblem<'_> {
    /// The Picard operator applied to `y`. Sound under rounding.
    fn picard(&self, y: &[TaylorModel], delta: f64) -> Result<Vec<TaylorModel>, TmError> {
        let env = Env { states: y, inputs: self.inputs, params: self.params };
        let half = Interval::point(delta * 0.5); // exact: power-of-two scaling of a normal number
        let mut out = Vec::with_capacity(y.len());
        for (f, x0) in self.rhs.iter().zip(self.x0) {
            let g = f.eval_tm(&env, x0)?.sweep(self.settings.cutoff);
            let integral = g.integrate(self.time_var)?.mul_interval(half);
            out.push(x0.add(&integral)?);
        }
        Ok(out)
    }

    /// `bound(P(y) - p)` per state.
    fn remainder_image(&self, p: &[TaylorModel], j: &[Interval], delta: f64) -> Result<Vec<Interval>, TmError> {
        let y: Vec<TaylorModel> = p.iter().zip(j).map(|(pi, ji)| pi.with_remainder(*ji)).collect();
        let py = self.picard(&y, delta)?;
        py.iter().zip(p).map(|(a, b)| Ok(a.sub(b)?.bound())).collect()
    }

    /// Attempts one sub-step of length `delta`.
    pub(crate) fn step(&self, delta: f64) -> Result<StepOutcome, TmError> {
        let s = self.settings;
        // 1. polynomial part by plain Picard iteration (remainders ignored)
        let mut p: Vec<TaylorModel> = self.x0.iter().map(|x| x.with_remainder(Interval::ZERO)).collect();
        for _ in 0..=s.order {
            p = self.picard(&p, delta)?.iter().map(|x| x.sweep(s.cutoff).with_remainder(Interval::ZERO)).collect();
        }
        // 2. remainder guess and inflation until P(p + J) - p ⊆ J
        let zero = vec![Interval::ZERO; p.len()];
        let est = self.remainder_image(&p, &zero, delta)?;
        let seed = Interval::from_bounds(-s.initial_remainder, s.initial_remainder);
        let mut j: Vec<Interval> = est.iter().map(|e| inflate(e.hull(seed))).collect();
        let mut verified = false;
        for _ in 0..s.max_inflations {
            let img = self.remainder_image(&p, &j, delta)?;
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
            let img = self.remainder_image(&p, &j, delta)?;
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
