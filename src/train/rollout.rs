//! Plain `f64` evaluation of model expressions and the expert's closed-loop rollout.

use super::mlp::Data;
use super::target::{JobKind, Plan};
use crate::check::model::{
    BehaviorSource, BinOp, Bounds, Cmp, Cond, Control, Expr, Func, Model, Planner, Scenario, Selection, Train,
    TriggerSyntax,
};

pub fn mid(b: Bounds) -> f64 {
    0.5 * b.lo + 0.5 * b.hi
}

/// What expressions read: states, inputs, parameters, and network outputs `(net, output)`.
pub struct Env<'a> {
    pub x: &'a [f64],
    pub u: &'a [f64],
    pub p: &'a [f64],
    pub net: &'a dyn Fn(usize, usize) -> Option<f64>,
}

fn get(v: &[f64], i: usize, what: &str) -> Result<f64, String> {
    v.get(i).copied().ok_or_else(|| format!("the expression reads {what} {i}, which is not available here"))
}

/// The value of `e` (constants at their midpoints).
#[allow(clippy::disallowed_methods)]
pub fn eval(e: &Expr, env: &Env) -> Result<f64, String> {
    Ok(match e {
        Expr::Const { lo, hi } => 0.5 * lo + 0.5 * hi,
        Expr::State { index } => get(env.x, *index, "state")?,
        Expr::Input { index } => get(env.u, *index, "input")?,
        Expr::Param { index } => get(env.p, *index, "parameter")?,
        Expr::Disturbance { .. } | Expr::Noise { .. } => {
            return Err("training rolls out the expert's loop without time-varying uncertainty: a `disturbance` \
                        or `noise` cannot be read there (train on a system without it)"
                .into());
        }
        Expr::Neg { arg } => -eval(arg, env)?,
        Expr::Bin { kind, lhs, rhs } => {
            let (a, b) = (eval(lhs, env)?, eval(rhs, env)?);
            match kind {
                BinOp::Add => a + b,
                BinOp::Sub => a - b,
                BinOp::Mul => a * b,
                BinOp::Div => a / b,
            }
        }
        Expr::Pow { base, exp } => eval(base, env)?.powi(*exp),
        Expr::Call { func, args } => {
            let v: Vec<f64> = args.iter().map(|a| eval(a, env)).collect::<Result<_, _>>()?;
            let first = v.first().copied().unwrap_or(0.0);
            match func {
                Func::Abs => first.abs(),
                Func::Min => v.iter().copied().fold(f64::INFINITY, f64::min),
                Func::Max => v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                Func::Clamp => {
                    let (lo, hi) =
                        (v.get(1).copied().unwrap_or(f64::NEG_INFINITY), v.get(2).copied().unwrap_or(f64::INFINITY));
                    first.max(lo).min(hi)
                }
                Func::Sin => first.sin(),
                Func::Cos => first.cos(),
                Func::Exp => first.exp(),
                Func::Tanh => first.tanh(),
                Func::Sqrt => first.sqrt(),
            }
        }
        Expr::Net { net, output, .. } => (env.net)(*net, *output)
            .ok_or_else(|| "the expression calls a network, which is not available here".to_string())?,
        Expr::If { arms, otherwise } => {
            for a in arms {
                if holds(&a.cond, env)? {
                    return eval(&a.value, env);
                }
            }
            eval(otherwise, env)?
        }
    })
}

pub fn holds(c: &Cond, env: &Env) -> Result<bool, String> {
    Ok(match c {
        Cond::Cmp { lhs, cmp, rhs } => {
            let (a, b) = (eval(lhs, env)?, eval(rhs, env)?);
            match cmp {
                Cmp::Le => a <= b,
                Cmp::Lt => a < b,
                Cmp::Ge => a >= b,
                Cmp::Gt => a > b,
                Cmp::Eq => a == b,
            }
        }
        Cond::And { args } => {
            for a in args {
                if !holds(a, env)? {
                    return Ok(false);
                }
            }
            true
        }
        Cond::Or { args } => {
            for a in args {
                if holds(a, env)? {
                    return Ok(true);
                }
            }
            false
        }
        Cond::Not { arg } => !holds(arg, env)?,
    })
}

/// The mode the rules pick (`None`: no rule holds).
pub fn select(rules: &[crate::check::model::RuleDef], env: &Env) -> Result<Option<usize>, String> {
    for r in rules {
        match &r.condition {
            None => return Ok(Some(r.mode)),
            Some(c) if holds(c, env)? => return Ok(Some(r.mode)),
            Some(_) => {}
        }
    }
    Ok(None)
}

/// Collected training rows, one data set per job of the plan.
pub struct Samples {
    pub steps: usize,
    pub data: Vec<Data>,
}

fn no_net(_: usize, _: usize) -> Option<f64> {
    None
}

/// Rolls out the expert from `t.samples` initial states of each scenario and collects the
/// rows. The trajectories of scenario `k` draw their starts with sample indices
/// `k * samples ..`, so that no two scenarios share a random stream.
pub fn run(model: &Model, ep: &Planner, scenarios: &[&Scenario], t: &Train, plan: &Plan) -> Result<Samples, String> {
    let mut out = Samples { steps: 0, data: plan.jobs.iter().map(|_| Data::default()).collect() };
    for (k, sc) in scenarios.iter().enumerate() {
        run_scenario(model, ep, sc, t, plan, k as u64 * t.samples, &mut out)?;
    }
    Ok(out)
}

fn run_scenario(
    model: &Model,
    ep: &Planner,
    sc: &Scenario,
    t: &Train,
    plan: &Plan,
    first: u64,
    out: &mut Samples,
) -> Result<(), String> {
    let sys = &model.systems[ep.system];
    let period = mid(ep.period);
    if period <= 0.0 || period.is_nan() {
        return Err(format!("the expert `{}` has no positive control period", ep.name));
    }
    let horizon = ((mid(sc.horizon) / period).round() as usize).max(1);
    let updates: Vec<(usize, &crate::check::model::Update)> = sc
        .updates
        .iter()
        .filter_map(|u| {
            let start = sc.initial.get(u.clock).map_or(0.0, |b| mid(b.lo));
            let k = ((mid(u.time) - start) / period).round();
            (k >= 0.0 && (k as usize) < horizon).then_some((k as usize, u))
        })
        .collect();
    let trigger_at = |k: usize| -> bool {
        match ep.trigger {
            None => true,
            Some(TriggerSyntax::Once) => k == 0,
            Some(TriggerSyntax::EverySeconds(d)) => {
                let every = ((mid(d) / period).round() as usize).max(1);
                k.is_multiple_of(every)
            }
            Some(TriggerSyntax::OnUpdate) => k == 0 || updates.iter().any(|(s, _)| *s == k),
        }
    };
    let (ns, ni) = (sys.states.len(), sys.inputs.len());
    let flow: Vec<Expr> = sys.flow.iter().map(|f| f.clone().unwrap_or(Expr::Const { lo: 0.0, hi: 0.0 })).collect();
    let (data, steps) = (&mut out.data, &mut out.steps);
    let nets = no_net;
    for i in first..first + t.samples {
        let mut x: Vec<f64> = (0..ns)
            .map(|j| {
                let b = sc.initial.get(j).map_or(Bounds::point(0.0), |r| r.outer());
                b.lo + (b.hi - b.lo) * crate::sim::uniform(t.seed, i, j as u64)
            })
            .collect();
        let p: Vec<f64> = sys
            .params
            .iter()
            .enumerate()
            .map(|(j, q)| {
                let r = q.range.outer();
                r.lo + (r.hi - r.lo) * crate::sim::uniform(t.seed, i, (ns + j) as u64)
            })
            .collect();
        let mut mode: Option<usize> = None;
        for k in 0..horizon {
            // Updates at this step in source order; the assignments of one update are
            // simultaneous (all read before any is written).
            for (_, u) in updates.iter().filter(|(s, _)| *s == k) {
                let zero = vec![0.0; ni];
                let env = Env { x: &x, u: &zero, p: &p, net: &nets };
                let vals: Vec<(usize, f64)> =
                    u.assign.iter().map(|(s, e)| eval(e, &env).map(|v| (*s, v))).collect::<Result<_, _>>()?;
                for (s, v) in vals {
                    x[s] = v;
                }
            }
            let mut u = vec![0.0; ni];
            let triggered = trigger_at(k);
            // What the expert's rules decide on this state, triggered or not: the behavior
            // network learns it at every control step (also after updates, where a
            // re-triggered planner calls it).
            let mut decided = None;
            let (assign, reset) = match &ep.control {
                Control::Single { assign, reset } => (assign, reset),
                Control::Hierarchical { behavior, selection, modes } => {
                    if let BehaviorSource::Network { .. } | BehaviorSource::Switch { .. } = behavior {
                        return Err(format!("the expert `{}` calls a network", ep.name));
                    }
                    let Selection::Rules { rules } = selection else {
                        return Err(format!("the expert `{}` uses `argmax`, which needs a network", ep.name));
                    };
                    let env = Env { x: &x, u: &u, p: &p, net: &nets };
                    decided = select(rules, &env)?.or(mode).or(Some(0));
                    if triggered || mode.is_none() {
                        mode = decided;
                    }
                    let m = mode.unwrap_or(0);
                    match modes.get(m) {
                        Some(md) => (&md.assign, &md.reset),
                        None => return Err(format!("the expert `{}` has no mode {m}", ep.name)),
                    }
                }
            };
            for a in assign {
                let env = Env { x: &x, u: &u, p: &p, net: &nets };
                let v = eval(&a.value, &env)?;
                u[a.input] = v;
            }
            for (j, iv) in sys.inputs.iter().enumerate() {
                if let Some(b) = iv.bounds {
                    u[j] = u[j].max(mid(b.lo)).min(mid(b.hi));
                }
            }
            if x.iter().chain(&u).any(|v| !v.is_finite()) {
                break;
            }
            let name_of = |m: Option<usize>| match &ep.control {
                Control::Hierarchical { modes, .. } => m.and_then(|m| modes.get(m)).map(|m| m.name.as_str()),
                Control::Single { .. } => None,
            };
            let (mode_name, decided_name) = (name_of(mode), name_of(decided));
            *steps += 1;
            for (job, d) in plan.jobs.iter().zip(data.iter_mut()) {
                let env = Env { x: &x, u: &u, p: &p, net: &nets };
                match &job.kind {
                    JobKind::Behavior { levels, modes, .. } => {
                        let Some(target) = decided_name.and_then(|n| modes.iter().position(|m| m == n)) else {
                            continue;
                        };
                        let xin: Vec<f64> = job.args.iter().map(|a| eval(a, &env)).collect::<Result<_, _>>()?;
                        let y: Vec<f64> = levels[target].iter().map(|l| l.unwrap_or(0.0)).collect();
                        let mask = levels[target].iter().map(Option::is_some).collect();
                        d.push(xin, y, mask);
                    }
                    JobKind::Motion { uses } => {
                        let mut y = vec![0.0; job.outputs];
                        let mut mask = vec![false; job.outputs];
                        // A single planner's network learns the expert's control in every mode.
                        for us in uses.iter().filter(|us| us.mode.is_none() || us.mode.as_deref() == mode_name) {
                            y[us.output] = u[us.input] / us.scale;
                            mask[us.output] = true;
                        }
                        if mask.iter().any(|m| *m) {
                            let xin: Vec<f64> = job.args.iter().map(|a| eval(a, &env)).collect::<Result<_, _>>()?;
                            d.push(xin, y, mask);
                        }
                    }
                }
            }
            // The planner's resets, all read from the state the decision was made in.
            let env = Env { x: &x, u: &u, p: &p, net: &nets };
            let set: Vec<(usize, f64)> =
                reset.iter().map(|r| eval(&r.value, &env).map(|v| (r.state, v))).collect::<Result<_, _>>()?;
            for (s, v) in set {
                if let Some(xs) = x.get_mut(s) {
                    *xs = v;
                }
            }
            x = integrate(&flow, &x, &u, &p, period)?;
        }
    }
    Ok(())
}

/// RK4 over one control period with 8 sub-steps, inputs held.
fn integrate(flow: &[Expr], x: &[f64], u: &[f64], p: &[f64], period: f64) -> Result<Vec<f64>, String> {
    let nets = no_net;
    let f = |x: &[f64]| -> Result<Vec<f64>, String> {
        let env = Env { x, u, p, net: &nets };
        flow.iter().map(|e| eval(e, &env)).collect()
    };
    let n = 8;
    let h = period / n as f64;
    let mut x = x.to_vec();
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> { a.iter().zip(b).map(|(a, b)| a + s * b).collect() };
    for _ in 0..n {
        let k1 = f(&x)?;
        let k2 = f(&add(&x, &k1, h / 2.0))?;
        let k3 = f(&add(&x, &k2, h / 2.0))?;
        let k4 = f(&add(&x, &k3, h))?;
        x = (0..x.len()).map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).collect();
    }
    Ok(x)
}
