//! What to fit: the target planner's networks, the inputs each reads, and how the expert's
//! mode or control becomes each network's target output.

use super::mlp::{Data, Mlp};
use super::rollout::{Env, select};
use crate::check::model::{BehaviorSource, BinOp, Cond, Control, Expr, Model, Planner, RuleDef, Selection};

/// One use of a motion network output: `input = scale * net(...)[output]` in `mode`
/// (`None`: a single planner).
#[derive(Debug, Clone)]
pub struct Use {
    pub mode: Option<String>,
    pub input: usize,
    pub output: usize,
    pub scale: f64,
}

#[derive(Debug, Clone)]
pub enum JobKind {
    /// `levels[m][o]`: the target output `o` for target mode `m` (`None`: not trained).
    Behavior {
        levels: Vec<Vec<Option<f64>>>,
        modes: Vec<String>,
        selection: Selection,
    },
    Motion {
        uses: Vec<Use>,
    },
}

/// One network to fit.
#[derive(Debug, Clone)]
pub struct Job {
    pub net: usize,
    pub inputs: usize,
    pub outputs: usize,
    pub role: String,
    /// The argument expressions of its calls.
    pub args: Vec<Expr>,
    pub kind: JobKind,
}

#[derive(Debug, Clone)]
pub struct Plan {
    pub jobs: Vec<Job>,
}

fn unsupported(planner: &str, net: &str) -> String {
    format!(
        "planner `{planner}`: an assignment calls network `{net}` in a form training does not support; \
         write `u = net(...)`, `u = c * net(...)`, `u = net(...) * c`, `u = net(...) / c` or `u = -net(...)`"
    )
}

fn has_net(e: &Expr) -> Option<usize> {
    let mut found = None;
    e.clone().visit_nets(&mut |n| {
        found.get_or_insert(*n);
    });
    found
}

/// `(net, args, output, scale)` of an assignment value of a supported form.
fn motion_form(e: &Expr) -> Option<(usize, &Vec<Expr>, usize, f64)> {
    let konst = |e: &Expr| e.as_const().map(super::rollout::mid);
    match e {
        Expr::Net { net, args, output } => Some((*net, args, *output, 1.0)),
        Expr::Neg { arg } => motion_form(arg).map(|(n, a, o, s)| (n, a, o, -s)),
        Expr::Bin { kind: BinOp::Mul, lhs, rhs } => match (konst(lhs), konst(rhs)) {
            (Some(c), None) => motion_form(rhs).map(|(n, a, o, s)| (n, a, o, s * c)),
            (None, Some(c)) => motion_form(lhs).map(|(n, a, o, s)| (n, a, o, s * c)),
            _ => None,
        },
        Expr::Bin { kind: BinOp::Div, lhs, rhs } => {
            konst(rhs).and_then(|c| motion_form(lhs).map(|(n, a, o, s)| (n, a, o, s / c)))
        }
        _ => None,
    }
    .filter(|(_, args, _, s)| s.is_finite() && *s != 0.0 && args.iter().all(|a| has_net(a).is_none()))
}

/// The jobs of the target planner.
pub fn analyse(model: &Model, tp: &Planner) -> Result<Plan, String> {
    let mut jobs: Vec<Job> = Vec::new();
    let name = |n: usize| model.networks[n].name.clone();
    let motion = |assign: &[crate::check::model::Assignment], mode: Option<&str>, jobs: &mut Vec<Job>| {
        for a in assign {
            let Some(first) = has_net(&a.value) else {
                continue;
            };
            let Some((net, args, out, scale)) = motion_form(&a.value) else {
                return Err(unsupported(&tp.name, &name(first)));
            };
            let us = Use { mode: mode.map(str::to_string), input: a.input, output: out, scale };
            match jobs.iter_mut().find(|j| j.net == net) {
                Some(j) => {
                    if &j.args != args {
                        return Err(format!(
                            "planner `{}`: network `{}` is called with different arguments; training needs one input vector per network",
                            tp.name,
                            name(net)
                        ));
                    }
                    match &mut j.kind {
                        JobKind::Motion { uses } => uses.push(us),
                        JobKind::Behavior { .. } => {
                            return Err(format!(
                                "planner `{}`: network `{}` is both the behavior network and a motion network",
                                tp.name,
                                name(net)
                            ));
                        }
                    }
                }
                None => jobs.push(Job {
                    net,
                    inputs: model.networks[net].inputs,
                    outputs: model.networks[net].outputs,
                    role: match mode {
                        Some(m) => format!("motion network of mode {m}"),
                        None => "control network".to_string(),
                    },
                    args: args.clone(),
                    kind: JobKind::Motion { uses: vec![us] },
                }),
            }
        }
        Ok(())
    };
    match &tp.control {
        Control::Single { assign, .. } => motion(assign, None, &mut jobs)?,
        Control::Hierarchical { behavior, selection, modes } => {
            let names: Vec<String> = modes.iter().map(|m| m.name.clone()).collect();
            if let BehaviorSource::Switch { .. } = behavior {
                return Err(format!(
                    "planner `{}` chooses its behavior network from a list: `hnnc train` fits one behavior network \
                     per planner, not a list",
                    tp.name
                ));
            }
            if let BehaviorSource::Network { net, args } = behavior {
                let outputs = model.networks[*net].outputs;
                let levels = match selection {
                    Selection::Argmax => (0..modes.len())
                        .map(|m| (0..outputs).map(|o| Some(if o == m { 1.0 } else { 0.0 })).collect())
                        .collect(),
                    Selection::Rules { rules } => rule_levels(tp, &name(*net), *net, outputs, rules, modes.len())?,
                };
                jobs.push(Job {
                    net: *net,
                    inputs: model.networks[*net].inputs,
                    outputs,
                    role: "behavior network".to_string(),
                    args: args.clone(),
                    kind: JobKind::Behavior { levels, modes: names.clone(), selection: selection.clone() },
                });
            }
            for m in modes {
                motion(&m.assign, Some(&m.name), &mut jobs)?;
            }
        }
    }
    if jobs.is_empty() {
        return Err(format!("planner `{}` calls no network: there is nothing to train", tp.name));
    }
    Ok(Plan { jobs })
}

/// Thresholds of conditions that compare output `o` of `net` with constants.
fn thresholds(c: &Cond, net: usize, out: &mut Option<usize>, th: &mut Vec<f64>) -> Result<(), ()> {
    match c {
        Cond::Cmp { lhs, rhs, .. } => {
            let side = |e: &Expr| match e {
                Expr::Net { net: n, output, .. } if *n == net => Some(*output),
                _ => None,
            };
            let (o, k) = match (side(lhs), side(rhs), lhs.as_const(), rhs.as_const()) {
                (Some(o), None, None, Some(k)) | (None, Some(o), Some(k), None) => (o, k),
                _ => return Err(()),
            };
            if out.is_some_and(|x| x != o) {
                return Err(());
            }
            *out = Some(o);
            th.push(super::rollout::mid(k));
            Ok(())
        }
        Cond::And { args } | Cond::Or { args } => args.iter().try_for_each(|a| thresholds(a, net, out, th)),
        Cond::Not { arg } => thresholds(arg, net, out, th),
    }
}

/// Target levels for rules over one network output compared with constants: the midpoint
/// of each mode's interval of that output (the outer intervals extend by the mean gap).
fn rule_levels(
    tp: &Planner,
    net_name: &str,
    net: usize,
    outputs: usize,
    rules: &[RuleDef],
    modes: usize,
) -> Result<Vec<Vec<Option<f64>>>, String> {
    let mut out = None;
    let mut th = Vec::new();
    for c in rules.iter().filter_map(|r| r.condition.as_ref()) {
        thresholds(c, net, &mut out, &mut th).map_err(|()| {
            format!(
                "planner `{}`: training needs mode rules that compare one output of `{net_name}` with constants",
                tp.name
            )
        })?;
    }
    th.sort_by(f64::total_cmp);
    th.dedup();
    let o = out.unwrap_or(0);
    let mut candidates = Vec::new();
    match th.as_slice() {
        [] => candidates.push(0.0),
        [t] => candidates.extend([t - 1.0, t + 1.0, *t]),
        [first, .., last] => {
            let gap = (last - first) / (th.len() - 1) as f64;
            candidates.push(first - gap);
            for w in th.windows(2) {
                candidates.push(0.5 * (w[0] + w[1]));
            }
            candidates.push(last + gap);
            candidates.extend(th.iter().copied());
        }
    }
    let mut levels: Vec<Vec<Option<f64>>> = vec![vec![None; outputs]; modes];
    for v in candidates {
        let f = move |n: usize, k: usize| (n == net && k == o).then_some(v);
        let env = Env { x: &[], u: &[], p: &[], net: &f };
        if let Some(m) = select(rules, &env)?
            && m < modes
            && o < outputs
            && levels[m][o].is_none()
        {
            levels[m][o] = Some(v);
        }
    }
    if let Some(m) = levels.iter().position(|l| l.iter().all(Option::is_none)) {
        return Err(format!("planner `{}`: no value of `{net_name}` selects mode {m} under its rules", tp.name));
    }
    Ok(levels)
}

impl Job {
    /// For a behavior network: the share of `rows` whose predicted mode is the expert's.
    pub fn mode_accuracy(&self, net: &Mlp, d: &Data, rows: &[usize], oscale: &[f64]) -> Option<f64> {
        let JobKind::Behavior { levels, selection, .. } = &self.kind else {
            return None;
        };
        let mut ok = 0usize;
        for &r in rows {
            let truth = levels
                .iter()
                .enumerate()
                .map(|(m, l)| {
                    let dist: f64 = l
                        .iter()
                        .zip(&d.y[r])
                        .zip(oscale)
                        .map(|((l, y), s)| l.map_or(0.0, |l| (l - y * s) * (l - y * s)))
                        .sum();
                    (m, dist)
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(m, _)| m);
            let out: Vec<f64> = net.forward(&d.x[r]).iter().zip(oscale).map(|(y, s)| y * s).collect();
            let predicted = match selection {
                Selection::Argmax => out.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map(|(m, _)| m),
                Selection::Rules { rules } => {
                    let netid = self.net;
                    let f = |n: usize, k: usize| if n == netid { out.get(k).copied() } else { None };
                    let env = Env { x: &[], u: &[], p: &[], net: &f };
                    select(rules, &env).ok().flatten()
                }
            };
            if truth.is_some() && truth == predicted {
                ok += 1;
            }
        }
        Some(ok as f64 / rows.len().max(1) as f64)
    }
}
