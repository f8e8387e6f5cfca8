//! The plan against the source it was compiled from: the generator knows what it wrote
//! (its own expression trees and numbers), so every plan expression is evaluated at
//! random points next to the generator's tree, and the plan's steps, triggers, ranges and
//! sets are compared with what the text says. This catches a checker that reads a
//! construct differently from the language reference, which the simulators (both
//! reading the plan) would share.

use super::expr::{self, Cond as GCond, E};
use super::generate::{Body, Draft, Init, Select, Source, Trigger as GTrigger};
use super::net::Net;
use super::rng::Rng;
use super::run::Finding;
use super::sim::{Side, Sim, excess, side};
use hnnc::check::model::{BehaviorSource, Control, Expr, Method, Range, Selection, Trigger};
use hnnc::plan::ReachPlan;

/// Random points per compared expression.
const POINTS: usize = 24;

struct Env<'a> {
    d: &'a Draft,
    x: &'a [f64],
    u: &'a [f64],
    k: f64,
    /// The behavior network and its argument values (inside rules).
    behavior: Option<(String, Vec<f64>)>,
}

impl Env<'_> {
    fn net(&self, name: &str) -> Option<&Net> {
        self.d.nets.iter().find(|n| n.0 == name).map(|n| &n.1)
    }
}

impl expr::Env for Env<'_> {
    fn var(&self, name: &str) -> f64 {
        if let Some(i) = self.d.states.iter().position(|s| s == name) {
            return self.x[i];
        }
        if let Some(i) = self.d.inputs.iter().position(|s| s.0 == name) {
            return self.u[i];
        }
        if name == "k" {
            return self.k;
        }
        if let Some((_, v)) = self.d.consts.iter().find(|c| c.0 == name) {
            return parse(v);
        }
        self.out(name, 0)
    }
    fn net(&self, name: &str, args: &[f64]) -> Vec<f64> {
        self.net(name).map_or_else(Vec::new, |n| n.eval(args))
    }
    fn out(&self, name: &str, i: usize) -> f64 {
        match &self.behavior {
            Some((n, args)) if n == name => self.net(name).map_or(f64::NAN, |net| net.eval(args)[i]),
            _ => f64::NAN,
        }
    }
}

fn parse(t: &str) -> f64 {
    t.parse().unwrap_or(f64::NAN)
}

/// Whether the exact decimal `text` may be the value `b` holds (its nearest double lies in
/// `b`, which holds the exact value and is at most an ulp wide around it).
fn holds(lo: f64, hi: f64, text: &str) -> bool {
    let v = parse(text);
    lo <= v && v <= hi
}

fn range_holds(r: &Range, lo: &str, hi: &str) -> bool {
    holds(r.lo.lo, r.lo.hi, lo) && holds(r.hi.lo, r.hi.hi, hi)
}

struct Ctx<'a> {
    d: &'a Draft,
    plan: &'a ReachPlan,
    sim: Sim<'a>,
    rng: Rng,
    block: String,
    out: Vec<Finding>,
}

impl Ctx<'_> {
    fn fail(&mut self, detail: String) {
        if self.out.len() < 6 {
            self.out.push(Finding { kind: "plan", block: self.block.clone(), detail });
        }
    }

    /// A random point: states, inputs, parameter.
    fn point(&mut self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let d = self.d;
        let x = d
            .states
            .iter()
            .map(|s| {
                if let Some(c) = d.clocks.iter().find(|c| c.0 == *s) {
                    c.1 as f64 / 100.0 + self.rng.range(0.0, 3.0)
                } else if s == "m" {
                    *self.rng.pick(&[0.0, 0.5, 1.0, 1.5, 2.0, 0.3])
                } else {
                    self.rng.range(-1.5, 1.5)
                }
            })
            .collect();
        let u = d.inputs.iter().map(|_| self.rng.range(-2.0, 2.0)).collect();
        let p = self.plan.system.params.iter().map(|p| self.rng.range(p.range.lo.lo, p.range.hi.hi)).collect();
        (x, u, p)
    }

    /// Compares a plan expression with the generator's tree at random points.
    fn same(&mut self, what: &str, plan: &Expr, src: &E, behavior: Option<(&str, &[E])>) {
        for _ in 0..POINTS {
            let (x, u, p) = self.point();
            let k = p.first().copied().unwrap_or(1.0);
            let (a, tie) = self.sim.value(plan, &x, &u, &p);
            let mut env = Env { d: self.d, x: &x, u: &u, k, behavior: None };
            if let Some((n, args)) = behavior {
                let v: Vec<f64> = args.iter().map(|e| expr::eval(e, &env)).collect();
                env.behavior = Some((n.to_string(), v));
            }
            let b = expr::eval(src, &env);
            if tie < 1e-6 || (a.is_nan() && b.is_nan()) {
                continue;
            }
            if (a - b).abs() > 1e-9 * (1.0 + a.abs() + b.abs()) || a.is_nan() != b.is_nan() {
                self.fail(format!(
                    "{what}: the plan gives {a} where `{}` is {b} at states {:?}, inputs {u:?}, params {p:?}",
                    expr::text(src),
                    x
                ));
                return;
            }
        }
    }

    fn same_cond(&mut self, what: &str, plan: &hnnc::check::model::Cond, src: &GCond, behavior: Option<(&str, &[E])>) {
        for _ in 0..POINTS {
            let (x, u, p) = self.point();
            let k = p.first().copied().unwrap_or(1.0);
            let (a, tie) = self.sim.truth(plan, &x, &p);
            let mut env = Env { d: self.d, x: &x, u: &u, k, behavior: None };
            if let Some((n, args)) = behavior {
                let v: Vec<f64> = args.iter().map(|e| expr::eval(e, &env)).collect();
                env.behavior = Some((n.to_string(), v));
            }
            let b = expr::holds(src, &env);
            if tie >= 1e-6 && a != b {
                self.fail(format!(
                    "{what}: the plan's condition is {a} where `{}` is {b} at {x:?}",
                    expr::cond_text(src)
                ));
                return;
            }
        }
    }

    /// A control law: every assignment of the source by target name.
    fn law(
        &mut self,
        what: &str,
        assign: &[hnnc::check::model::Assignment],
        reset: &[hnnc::check::model::Reset],
        src: &[(String, E)],
    ) {
        if assign.len() + reset.len() != src.len() {
            self.fail(format!(
                "{what}: {} assignments in the plan, {} in the source",
                assign.len() + reset.len(),
                src.len()
            ));
            return;
        }
        for (target, e) in src {
            let plan_e = if let Some(i) = self.d.inputs.iter().position(|u| u.0 == *target) {
                assign.iter().find(|a| a.input == i).map(|a| a.value.clone())
            } else {
                let s = self.d.states.iter().position(|s| s == target).unwrap_or(usize::MAX);
                reset.iter().find(|r| r.state == s).map(|r| r.value.clone())
            };
            match plan_e {
                Some(pe) => self.same(&format!("{what}, `{target} = ...`"), &pe, e, None),
                None => self.fail(format!("{what}: `{target}` is not assigned in the plan")),
            }
        }
    }
}

/// Findings of every plan against the draft it came from.
pub fn source_vs_plan(d: &Draft, plans: &[ReachPlan]) -> Vec<Finding> {
    let mut out = Vec::new();
    if plans.len() != d.verifies.len() {
        out.push(Finding {
            kind: "plan",
            block: String::new(),
            detail: format!("{} plans for {} verify blocks", plans.len(), d.verifies.len()),
        });
        return out;
    }
    for (b, (plan, v)) in plans.iter().zip(&d.verifies).enumerate() {
        let Ok(sim) = Sim::new(plan) else { continue };
        let mut cx = Ctx {
            d,
            plan,
            sim,
            rng: Rng::new(d.seed ^ (0xc705 + b as u64)),
            block: format!("{} on {}", plan.planner, plan.scenario),
            out: Vec::new(),
        };
        block(&mut cx, v);
        out.extend(cx.out);
    }
    out
}

fn block(cx: &mut Ctx<'_>, v: &super::generate::Verify) {
    let d = cx.d;
    let plan = cx.plan;
    let p = &d.planners[v.planner];
    let s = &d.scenarios[v.scenario];
    if plan.planner != p.name || plan.scenario != s.name {
        cx.fail(format!("the plan is `{} on {}`, the block `{} on {}`", plan.planner, plan.scenario, p.name, s.name));
        return;
    }
    // System.
    for (i, (st, e)) in d.states.iter().zip(&d.der).enumerate() {
        if plan.system.states[i].name != *st {
            cx.fail(format!("state {i} is `{}` in the plan, `{st}` in the source", plan.system.states[i].name));
            return;
        }
        let f = plan.system.flow[i].clone();
        cx.same(&format!("der {st}"), &f, e, None);
    }
    for (i, (u, bounds)) in d.inputs.iter().enumerate() {
        let pb = plan.system.inputs[i].bounds;
        match (bounds, pb) {
            (None, None) => {}
            (Some((lo, hi)), Some(r)) if range_holds(&r, lo, hi) => {}
            _ => cx.fail(format!("input `{u}`: bounds {pb:?} in the plan, {bounds:?} in the source")),
        }
    }
    if let Some((lo, hi)) = &d.param
        && !plan.system.params.first().is_some_and(|p| range_holds(&p.range, lo, hi))
    {
        cx.fail(format!("param `k`: {:?} in the plan, [{lo}, {hi}] in the source", plan.system.params.first()));
    }
    let period = super::generate::secs(d.period);
    if !holds(plan.controller.period.lo, plan.controller.period.hi, &period) {
        cx.fail(format!("period {:?} in the plan, {period} s in the source", plan.controller.period));
    }
    // Planner.
    let expect_trigger = match (&p.body, v.trigger.as_ref().or(p.trigger.as_ref())) {
        (Body::Single(_), _) => None,
        (_, None) => Some(Trigger::Every { steps: 1 }),
        (_, Some(GTrigger::Once)) => Some(Trigger::Once),
        (_, Some(GTrigger::Every(k))) => Some(Trigger::Every { steps: *k as usize }),
        (_, Some(GTrigger::OnUpdate)) => Some(Trigger::OnUpdate),
    };
    if plan.controller.trigger != expect_trigger {
        cx.fail(format!("trigger {:?} in the plan, {expect_trigger:?} in the source", plan.controller.trigger));
    }
    // Methods of their own: `method M for a, b` names each network once.
    let own: Vec<(&str, &str)> = v
        .options
        .iter()
        .filter_map(|o| o.strip_prefix("method ")?.split_once(" for "))
        .flat_map(|(m, names)| names.split(", ").map(move |n| (n, m)))
        .collect();
    for n in &plan.networks {
        let want = own.iter().find(|(name, _)| *name == n.name).map(|(_, m)| m.to_string());
        let got = n.method.map(|m| match m {
            Method::Interval => "interval".to_string(),
            Method::Bernstein { degree } => format!("bernstein(degree {degree})"),
            Method::Taylor { order } => format!("taylor(order {order})"),
        });
        if got != want {
            cx.fail(format!("network `{}`: method {got:?} in the plan, {want:?} in the source", n.name));
        }
    }
    match (&p.body, &plan.controller.control) {
        (Body::Single(law), Control::Single { assign, reset }) => cx.law("the planner", assign, reset, law),
        (Body::Hier { source, select, modes }, Control::Hierarchical { behavior, selection, modes: pmodes }) => {
            let net_name = |i: usize| plan.networks.get(i).map(|n| n.name.clone()).unwrap_or_default();
            let mut rule_behavior: Option<(String, Vec<E>)> = None;
            match (source, behavior) {
                (Source::Net(n, args), BehaviorSource::Network { net, args: pargs }) => {
                    if net_name(*net) != *n || args.len() != pargs.len() {
                        cx.fail(format!("behavior network `{}` in the plan, `{n}` in the source", net_name(*net)));
                    }
                    for (k, (a, pa)) in args.iter().zip(pargs).enumerate() {
                        cx.same(&format!("behavior argument {k}"), pa, a, None);
                    }
                    rule_behavior = Some((n.clone(), args.clone()));
                }
                (
                    Source::Switch(nets, index, args),
                    BehaviorSource::Switch { nets: pnets, index: pindex, args: pargs },
                ) => {
                    let names: Vec<String> = pnets.iter().map(|i| net_name(*i)).collect();
                    if names != *nets {
                        cx.fail(format!("network list {names:?} in the plan, {nets:?} in the source"));
                    }
                    cx.same("network index", pindex, index, None);
                    for (k, (a, pa)) in args.iter().zip(pargs).enumerate() {
                        cx.same(&format!("behavior argument {k}"), pa, a, None);
                    }
                }
                (Source::Rule(f), BehaviorSource::Rule { features }) => {
                    for (k, (a, pa)) in f.iter().zip(features).enumerate() {
                        cx.same(&format!("feature {k}"), pa, a, None);
                    }
                }
                (Source::Bare, BehaviorSource::Rule { features }) if features.is_empty() => {}
                (a, b) => cx.fail(format!("behavior {b:?} in the plan, {a:?} in the source")),
            }
            match (select, selection) {
                (Select::Rules(rules), Selection::Rules { rules: prules }) => {
                    if rules.len() != prules.len() {
                        cx.fail(format!("{} rules in the plan, {} in the source", prules.len(), rules.len()));
                    }
                    for (k, ((m, c), pr)) in rules.iter().zip(prules).enumerate() {
                        if pmodes.get(pr.mode).map(|x| &x.name) != Some(m) {
                            cx.fail(format!("rule {k} selects mode {} in the plan, `{m}` in the source", pr.mode));
                        }
                        match (c, &pr.condition) {
                            (None, None) => {}
                            (Some(c), Some(pc)) => {
                                let b = rule_behavior.as_ref().map(|(n, a)| (n.as_str(), a.as_slice()));
                                cx.same_cond(&format!("rule {k}"), pc, c, b);
                            }
                            _ => cx.fail(format!("rule {k}: `otherwise` differs")),
                        }
                    }
                }
                (Select::Argmax(names), Selection::Argmax) => {
                    let pn: Vec<&String> = pmodes.iter().map(|m| &m.name).collect();
                    if pn != names.iter().collect::<Vec<_>>() {
                        cx.fail(format!("argmax modes {pn:?} in the plan, {names:?} in the source"));
                    }
                }
                (a, b) => cx.fail(format!("selection {b:?} in the plan, {a:?} in the source")),
            }
            for (name, law) in modes {
                match pmodes.iter().find(|m| m.name == *name) {
                    Some(pm) => cx.law(&format!("mode `{name}`"), &pm.assign, &pm.reset, law),
                    None => cx.fail(format!("mode `{name}` is not in the plan")),
                }
            }
        }
        (_, c) => cx.fail(format!("control {c:?} in the plan does not match the source")),
    }
    // Scenario.
    if plan.setup.horizon_steps != s.steps {
        cx.fail(format!("{} horizon steps in the plan, {} in the source", plan.setup.horizon_steps, s.steps));
    }
    for (st, init) in &s.initial {
        let i = d.states.iter().position(|x| x == st).unwrap_or(0);
        let r = plan.setup.initial[i];
        let ok = match init {
            Init::In(lo, hi) => range_holds(&r, lo, hi),
            Init::Eq(v) => range_holds(&r, v, v),
        };
        if !ok {
            cx.fail(format!("initial `{st}`: {r:?} in the plan, {init:?} in the source"));
        }
    }
    let mut pu: Vec<&hnnc::plan::UpdatePlan> = plan.setup.updates.iter().collect();
    pu.sort_by_key(|u| u.source.start);
    if pu.len() != s.updates.len() {
        cx.fail(format!("{} updates in the plan, {} in the source", pu.len(), s.updates.len()));
        return;
    }
    for (k, (u, src)) in pu.iter().zip(&s.updates).enumerate() {
        let start = d.clocks.iter().find(|c| c.0 == src.clock).map_or(0, |c| c.1);
        let step = ((src.time - start) / d.period) as usize;
        if u.step != step {
            cx.fail(format!(
                "update {k} (`at {} = {}`) is at step {} in the plan, {step} in the source",
                src.clock,
                super::generate::secs(src.time),
                u.step
            ));
        }
        for (target, e) in &src.assigns {
            let si = d.states.iter().position(|x| x == target).unwrap_or(usize::MAX);
            match u.assign.iter().find(|a| a.state == si) {
                Some(a) => {
                    let v = a.value.clone();
                    cx.same(&format!("update {k}, `{target} = ...`"), &v, e, None);
                }
                None => cx.fail(format!("update {k}: `{target}` is not assigned in the plan")),
            }
        }
    }
    for set in &s.sets {
        let plan_set = match set.kind {
            "unsafe" => plan.setup.unsafe_sets.iter().find(|p| p.name == set.name),
            "goal" => plan.setup.goals.iter().find(|p| p.name == set.name),
            _ => plan.setup.reach.iter().find(|p| p.set.name == set.name).map(|r| &r.set),
        };
        let Some(ps) = plan_set.cloned() else {
            cx.fail(format!("{} `{}` is not in the plan", set.kind, set.name));
            continue;
        };
        if let Some(k) = set.step
            && !plan.setup.reach.iter().any(|r| r.set.name == set.name && r.step == k)
        {
            cx.fail(format!("reach `{}` is not at step {k} in the plan", set.name));
        }
        same_set(cx, &format!("{} `{}`", set.kind, set.name), &ps, &set.constraints);
    }
    for w in &s.windows {
        match plan.setup.windows.iter().find(|p| p.name == w.name) {
            None => cx.fail(format!("window `{}` is not in the plan", w.name)),
            Some(pw) => {
                let pw = pw.clone();
                if d.states.get(pw.state) != Some(&w.state) || !range_holds(&pw.range, &w.lo, &w.hi) {
                    cx.fail(format!("window `{}`: state {} range {:?} in the plan", w.name, pw.state, pw.range));
                }
                same_set(cx, &format!("window `{}`", w.name), &pw.avoid, &w.avoid);
            }
        }
    }
}

/// A plan set against the source's comparisons, at random points away from its boundary.
fn same_set(cx: &mut Ctx<'_>, what: &str, ps: &hnnc::plan::SetPlan, src: &[expr::Cmp]) {
    for _ in 0..POINTS * 2 {
        let (x, u, p) = cx.point();
        let k = p.first().copied().unwrap_or(1.0);
        // Near the boundary (relative 1e-6) the readings may differ: skip.
        let near = ps.constraints.iter().any(|c| {
            let e = excess(c, &x, true).abs().min(excess(c, &x, false).abs());
            e <= 1e-6 * (1.0 + x.iter().map(|v| v.abs()).sum::<f64>())
        });
        if near {
            continue;
        }
        let a = side(ps, &x, true, 0.0) != Side::Out && side(ps, &x, false, 0.0) != Side::Out;
        let a_outer = side(ps, &x, true, 0.0) != Side::Out;
        let env = Env { d: cx.d, x: &x, u: &u, k, behavior: None };
        let b = src.iter().all(|c| expr::holds(&GCond(vec![vec![c.clone()]]), &env));
        // With parameters the readings differ on a band: only compare where they agree.
        if a == a_outer && a != b {
            let text: Vec<String> = src.iter().map(|c| expr::cond_text(&GCond(vec![vec![c.clone()]]))).collect();
            cx.fail(format!("{what}: the plan's set says {a} where `{}` is {b} at {x:?}", text.join("; ")));
            return;
        }
    }
}
