//! The flowpipe driver: adaptive sub-steps over one control step.

use super::expr::Expr;
use super::picard::{StepOutcome, StepProblem};
use super::settings::{FlowError, FlowSettings};
use crate::numeric::interval::Interval;
use crate::numeric::rounding::{add_down, add_up, sub_up};
use crate::numeric::taylor::{MAX_VARS, TaylorModel};

/// An input of the right-hand side over the control step.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    /// Held constant over the step at some value in the interval (inside the step a
    /// symbolic variable, so the uncertainty stays correlated; forgotten in the returned
    /// models).
    Interval(Interval),
    /// Held constant over the step: a function of the cell variables (same variable count
    /// as the initial models). With `FlowSettings::symbolic_remainders` its remainder is
    /// a symbolic variable inside the step: the input's distance to the polynomial is one
    /// number per trajectory, the same at every time of the step, which an interval
    /// remainder of the Picard iterates loses (forgotten in the returned models).
    Model(TaylorModel),
    /// Any measurable signal with values in the interval, varying arbitrarily in time (a
    /// disturbance): a model with no polynomial part and the interval as its remainder,
    /// so no variable ties its value at one time to another (`soundness.md`).
    Signal(Interval),
}

/// One verified sub-step.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Encloses the real times `[t_start, t_start + step]` covered, relative to the
    /// start of the control step.
    pub t: Interval,
    /// Approximate start time (the exact start lies in `t`; see `t.lo()`).
    pub start: f64,
    /// Exact length of the sub-step.
    pub step: f64,
    /// Models of the state over the sub-step in the cell variables (for a wrapped
    /// flowpipe, the wrap's variables) plus a last variable `tau in [-1, 1]`, with time `t = start + step (tau + 1) / 2`: for every cell point
    /// `z`, every solution from the initial models at `z` satisfies
    /// `x_i(t) in models[i](z, tau)`.
    pub models: Vec<TaylorModel>,
    /// Interval hull of each state over the segment (range bound of `models`, with the
    /// linear dominated bounder when `FlowSettings::hull_ldb_iterations > 0`).
    pub hull: Vec<Interval>,
}

/// A validated flowpipe over one control step `[0, h]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Flowpipe {
    /// Consecutive sub-steps covering `[0, h]`.
    pub segments: Vec<Segment>,
    /// Models of the state at time `h` in the cell variables (same variable count as
    /// the initial models): the next step's initial set.
    pub end: Vec<TaylorModel>,
}

fn check(
    rhs: &[Expr],
    init: &[TaylorModel],
    inputs: &[Input],
    params: &[Interval],
    h: Interval,
    s: &FlowSettings,
) -> Result<usize, FlowError> {
    let n = rhs.len();
    if init.len() != n {
        return Err(FlowError::Dimension { expected: n, got: init.len(), what: "initial models" });
    }
    let ncell = init.first().map_or(0, |t| t.nvars());
    if let Some(bad) = init.iter().find(|t| t.nvars() != ncell) {
        return Err(FlowError::Dimension { expected: ncell, got: bad.nvars(), what: "initial model variables" });
    }
    if ncell + 1 > MAX_VARS {
        return Err(FlowError::Dimension { expected: MAX_VARS - 1, got: ncell, what: "cell variables" });
    }
    for f in rhs {
        let (xs, us, ps) = f.arity();
        if xs > n {
            return Err(FlowError::Dimension { expected: n, got: xs, what: "states used" });
        }
        if us > inputs.len() {
            return Err(FlowError::Dimension { expected: inputs.len(), got: us, what: "inputs used" });
        }
        if ps > params.len() {
            return Err(FlowError::Dimension { expected: params.len(), got: ps, what: "parameters used" });
        }
    }
    for u in inputs {
        if let Input::Model(m) = u
            && m.nvars() != ncell
        {
            return Err(FlowError::Dimension { expected: ncell, got: m.nvars(), what: "input model variables" });
        }
    }
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !positive(h.lo()) || !h.is_bounded() {
        return Err(FlowError::Settings("horizon must be positive and finite"));
    }
    if !positive(s.max_step) || !positive(s.min_step) || s.min_step > s.max_step {
        return Err(FlowError::Settings("need 0 < min_step <= max_step"));
    }
    if s.order == 0 || s.order > 40 {
        return Err(FlowError::Settings("order must be in 1..=40"));
    }
    Ok(ncell)
}

/// Computes a validated flowpipe of `x_i' = rhs[i](x, u, p)` over `[0, h]` from the
/// initial set modelled by `init` (Taylor models in the cell variables), for inputs
/// `inputs` held constant over the step and parameters in `params`.
///
/// Sub-steps start at `settings.max_step`, are halved on failure down to
/// `settings.min_step` and grow again by 1.5 after a success. Errors: dimension or
/// settings mismatch, [`FlowError::NotVerified`] when no sub-step at or above the
/// minimum verifies, [`FlowError::Model`] when the right-hand side cannot be evaluated
/// even at the minimum step. Sound under rounding (see `soundness.md`).
pub fn flowpipe(
    rhs: &[Expr],
    init: &[TaylorModel],
    inputs: &[Input],
    params: &[Interval],
    h: f64,
    settings: &FlowSettings,
) -> Result<Flowpipe, FlowError> {
    flowpipe_until(rhs, init, inputs, params, Interval::point(h), settings)
}

/// [`flowpipe`] over a control step whose exact length is only known to lie in `h` (a
/// period like 0.1 s): the segments cover `[0, h.hi()]` and the end models enclose the
/// state at every time in `h`.
pub fn flowpipe_until(
    rhs: &[Expr],
    init: &[TaylorModel],
    inputs: &[Input],
    params: &[Interval],
    h: Interval,
    settings: &FlowSettings,
) -> Result<Flowpipe, FlowError> {
    let ncell = check(rhs, init, inputs, params, h, settings)?;
    // Variables: cell variables, then time, then one symbolic variable per non-degenerate
    // interval input, model input remainder or parameter (while they fit), so that
    // uncertainty stays correlated within the control step; they are forgotten
    // (substituted by [-1, 1]) in the returned models.
    let nt = ncell + 1;
    let wanted = inputs.iter().filter(|u| uncertain_width(u, settings) > 0.0).count()
        + params.iter().filter(|p| p.width_up() > 0.0).count();
    let symbolic = nt + wanted <= MAX_VARS;
    let nv = if symbolic { nt + wanted } else { nt };
    let order = settings.order;
    let embed = |t: &TaylorModel| -> Result<TaylorModel, FlowError> { Ok(t.extend_vars(nv)?.with_order(order)) };
    let mut x: Vec<TaylorModel> = init.iter().map(embed).collect::<Result<_, _>>()?;
    let mut next_var = nt;
    let mut uncertain = |iv: Interval| -> Result<TaylorModel, FlowError> {
        if symbolic && iv.width_up() > 0.0 && iv.is_bounded() {
            next_var += 1;
            Ok(affine_variable(nv, order, next_var - 1, iv)?)
        } else {
            Ok(TaylorModel::constant(nv, order, iv)?)
        }
    };
    let mut us: Vec<TaylorModel> = Vec::with_capacity(inputs.len());
    for u in inputs {
        us.push(match u {
            Input::Interval(iv) => uncertain(*iv)?,
            // m = p + r with r in the remainder: p + (the variable over r)
            Input::Model(m) if symbolic && settings.symbolic_remainders => {
                embed(&m.with_remainder(Interval::ZERO))?.add(&uncertain(m.remainder())?)?
            }
            Input::Model(m) => embed(m)?,
            Input::Signal(iv) => TaylorModel::constant(nv, order, *iv)?,
        });
    }
    let ps: Vec<TaylorModel> = params.iter().map(|p| uncertain(*p)).collect::<Result<_, _>>()?;
    let forget = |m: &TaylorModel| -> Result<TaylorModel, FlowError> {
        let mut m = m.clone();
        for v in nt..nv {
            m = m.substitute(v, Interval::UNIT)?;
        }
        Ok(m.drop_trailing_vars(nt)?)
    };

    let mut segments = Vec::new();
    let (mut t_lo, mut t_hi) = (0.0f64, 0.0f64); // encloses the exact elapsed time
    let mut delta = settings.max_step.min(h.hi());
    loop {
        if settings.deadline.is_some_and(|d| std::time::Instant::now() >= d) {
            return Err(FlowError::Deadline);
        }
        if segments.len() >= settings.max_segments {
            return Err(FlowError::TooManySegments { at: t_lo, limit: settings.max_segments });
        }
        // a non-final step must end strictly before h.lo(); otherwise step to (at least)
        // h.hi(), so the last segment holds every time in h
        let remaining_up = sub_up(h.hi(), t_lo);
        let is_final = add_up(t_hi, delta) >= h.lo();
        let d = if is_final { remaining_up } else { delta };
        let problem = StepProblem { rhs, x0: &x, inputs: &us, params: &ps, time_var: ncell, settings };
        let outcome = problem.step(d);
        let models = match outcome {
            Ok(StepOutcome::Verified(m)) => m,
            Ok(StepOutcome::Failed) | Err(_) => {
                delta = d * 0.5;
                if delta < settings.min_step {
                    return Err(match outcome {
                        Err(e) => FlowError::Model(e),
                        _ => FlowError::NotVerified { at: t_lo, step: d },
                    });
                }
                continue;
            }
        };
        let public: Vec<TaylorModel> = models.iter().map(forget).collect::<Result<_, _>>()?;
        let hull = models
            .iter()
            .zip(&public)
            .map(|(full, p)| {
                let b = if settings.hull_ldb_iterations > 0 {
                    p.bound_ldb(settings.hull_ldb_iterations)
                } else {
                    p.bound()
                };
                full.bound().intersect(b).unwrap_or(b)
            })
            .collect();
        segments.push(Segment {
            t: Interval::from_bounds(t_lo, add_up(t_hi, d)),
            start: t_lo,
            step: d,
            models: public,
            hull,
        });
        if is_final {
            // tau of time h: 2 (h - T) / d - 1 for the exact start T in [t_lo, t_hi]
            let elapsed = Interval::from_bounds(t_lo, t_hi);
            let scaled = ((h - elapsed) * 2.0).checked_div(Interval::point(d));
            let tau =
                (scaled.unwrap_or(Interval::UNIT) - Interval::ONE).intersect(Interval::UNIT).unwrap_or(Interval::UNIT);
            let end = models
                .iter()
                .map(|m| Ok(forget(&m.substitute(ncell, tau)?)?.drop_trailing_vars(ncell)?))
                .collect::<Result<Vec<_>, FlowError>>()?;
            return Ok(Flowpipe { segments, end });
        }
        x = models.iter().map(|m| m.substitute(ncell, Interval::ONE)).collect::<Result<_, _>>()?;
        t_lo = add_down(t_lo, d);
        t_hi = add_up(t_hi, d);
        delta = (d * 1.5).min(settings.max_step);
    }
}

/// The width of the part of an input held constant over the step but unknown that a
/// symbolic variable holds: an interval's, a model's remainder's when remainders are
/// symbolic (0 for a signal, which no variable can hold).
fn uncertain_width(u: &Input, settings: &FlowSettings) -> f64 {
    match u {
        Input::Interval(iv) => iv.width_up(),
        Input::Model(m) if settings.symbolic_remainders => m.remainder().width_up(),
        Input::Model(_) | Input::Signal(_) => 0.0,
    }
}

/// The model `mid + rad z_var` whose image contains `iv`.
pub(super) fn affine_variable(nv: usize, order: u32, var: usize, iv: Interval) -> Result<TaylorModel, FlowError> {
    let mid = iv.mid();
    let rad = sub_up(iv.hi(), mid).max(sub_up(mid, iv.lo()));
    let z = TaylorModel::variable(nv, order, var)?;
    Ok(z.mul_scalar(rad).add_interval(Interval::point(mid)))
}

/// Runs `steps` consecutive control steps of length `h` with the same inputs: the end
/// models of one step are the initial models of the next (they are in the same cell
/// variables, so no re-parametrisation is needed; the remainder carries over).
pub fn flowpipe_steps(
    rhs: &[Expr],
    init: &[TaylorModel],
    inputs: &[Input],
    params: &[Interval],
    h: f64,
    steps: usize,
    settings: &FlowSettings,
) -> Result<Vec<Flowpipe>, FlowError> {
    let mut out: Vec<Flowpipe> = Vec::with_capacity(steps);
    let mut current = init.to_vec();
    for _ in 0..steps {
        let fp = flowpipe(rhs, &current, inputs, params, h, settings)?;
        current = fp.end.clone();
        out.push(fp);
    }
    Ok(out)
}
