//! Parameters as states: the engine analyses a plan whose parameters are appended to the
//! states with derivative 0. A parameter then is a variable of the cell's Taylor models
//! from t = 0 (no remainder in time, its correlation kept across control steps), and the
//! partition splits along it by the same rules as along the states.

use crate::check::model::{Bounds, Cond, Control, Expr, LinearConstraint, Range};
use crate::plan::{ReachPlan, SetPlan, VarPlan};

/// The plan with every parameter `p_j` turned into state `n + j` (`n` states before):
/// `der p_j = 0`, initial range the parameter's range, every `param j` read as that state,
/// every set given a zero coefficient for it. Without parameters, the plan itself.
pub fn as_states(plan: &ReachPlan) -> ReachPlan {
    let mut p = plan.clone();
    let n = plan.system.states.len();
    if plan.system.params.is_empty() {
        return p;
    }
    for q in &plan.system.params {
        p.system.states.push(VarPlan { name: q.name.clone(), unit: q.unit.clone() });
        p.system.flow.push(Expr::constant(Bounds::point(0.0)));
        p.setup.initial.push(q.range);
    }
    let np = plan.system.params.len();
    p.system.params.clear();
    p.system.flow.iter_mut().for_each(|e| expr(e, n));
    for u in &mut p.setup.updates {
        u.assign.iter_mut().for_each(|a| expr(&mut a.value, n));
    }
    control(&mut p.controller.control, n);
    let pad = |s: &mut SetPlan| s.constraints.iter_mut().for_each(|c| widen(c, np));
    p.setup.unsafe_sets.iter_mut().for_each(pad);
    p.setup.goals.iter_mut().for_each(pad);
    p.setup.reach.iter_mut().for_each(|r| pad(&mut r.set));
    p.setup.windows.iter_mut().for_each(|w| pad(&mut w.avoid));
    p
}

/// The parameters' ranges, outer reading (for reports).
pub fn ranges(plan: &ReachPlan) -> Vec<Range> {
    plan.system.params.iter().map(|q| q.range).collect()
}

fn widen(c: &mut LinearConstraint, np: usize) {
    c.coeffs.extend(std::iter::repeat_n(Bounds::point(0.0), np));
}

fn control(c: &mut Control, n: usize) {
    match c {
        Control::Single { assign, reset } => {
            assign.iter_mut().for_each(|a| expr(&mut a.value, n));
            reset.iter_mut().for_each(|r| expr(&mut r.value, n));
        }
        Control::Hierarchical { behavior, selection, modes } => {
            use crate::check::model::{BehaviorSource, Selection};
            match behavior {
                BehaviorSource::Network { args, .. } | BehaviorSource::Rule { features: args } => {
                    args.iter_mut().for_each(|a| expr(a, n))
                }
                BehaviorSource::Switch { index, args, .. } => {
                    expr(index, n);
                    args.iter_mut().for_each(|a| expr(a, n));
                }
            }
            if let Selection::Rules { rules } = selection {
                rules.iter_mut().filter_map(|r| r.condition.as_mut()).for_each(|c| cond(c, n));
            }
            for m in modes {
                m.assign.iter_mut().for_each(|a| expr(&mut a.value, n));
                m.reset.iter_mut().for_each(|r| expr(&mut r.value, n));
            }
        }
    }
}

fn expr(e: &mut Expr, n: usize) {
    match e {
        Expr::Param { index } => *e = Expr::State { index: n + *index },
        Expr::Const { .. } | Expr::State { .. } | Expr::Input { .. } => {}
        Expr::Neg { arg } => expr(arg, n),
        Expr::Bin { lhs, rhs, .. } => {
            expr(lhs, n);
            expr(rhs, n);
        }
        Expr::Pow { base, .. } => expr(base, n),
        Expr::Call { args, .. } | Expr::Net { args, .. } => args.iter_mut().for_each(|a| expr(a, n)),
        Expr::If { arms, otherwise } => {
            for a in arms {
                cond(&mut a.cond, n);
                expr(&mut a.value, n);
            }
            expr(otherwise, n);
        }
    }
}

fn cond(c: &mut Cond, n: usize) {
    match c {
        Cond::Cmp { lhs, rhs, .. } => {
            expr(lhs, n);
            expr(rhs, n);
        }
        Cond::And { args } | Cond::Or { args } => args.iter_mut().for_each(|a| cond(a, n)),
        Cond::Not { arg } => cond(arg, n),
    }
}
