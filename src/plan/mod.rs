//! The reachability plan: one self-contained, versioned, serialisable description per
//! `verify` block, holding everything the engine needs without the source.
//!
//! Invariant: built only from a model without errors; it re-checks nothing (dimensions
//! were checked once, by the checker). Networks are named by path and sha256, and
//! renumbered to the ones this plan's planner uses.

use crate::check::model::{
    Bounds, Control, Expectation, Expr, LinearConstraint, LinearSet, Method, Model, Origin, Partition, Range, Trigger,
};
use crate::check::netfile::{Activation, NetFormat};
use crate::diag::SourceMap;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The version of the plan schema (`docs/plan.md`).
pub const PLAN_VERSION: u32 = 2;

/// What `hnnc plan` writes: every verify block of the root file, in source order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    pub format: String,
    pub version: u32,
    pub spec: String,
    pub plans: Vec<ReachPlan>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReachPlan {
    /// `verify NAME: ...` (absent when unnamed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// 1-based among the unnamed blocks of this planner and scenario (`P on S #2`); absent
    /// when 1.
    #[serde(default = "first_index", skip_serializing_if = "is_first_index")]
    pub index: usize,
    pub planner: String,
    pub scenario: String,
    pub source: SourceRef,
    pub system: SystemPlan,
    pub networks: Vec<NetworkPlan>,
    pub controller: ControllerPlan,
    #[serde(rename = "scenario_plan")]
    pub setup: ScenarioPlan,
    pub settings: Settings,
}

/// Where something was written: file, 1-based line and column, byte range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceRef {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub start: usize,
    pub end: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VarPlan {
    pub name: String,
    pub unit: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputPlan {
    pub name: String,
    pub unit: Option<String>,
    /// Saturation bounds applied to the planner's output (each end the interval holding
    /// its exact value); `null` for none.
    pub bounds: Option<Range>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamPlan {
    pub name: String,
    pub unit: Option<String>,
    pub range: Range,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SystemPlan {
    pub name: String,
    pub states: Vec<VarPlan>,
    pub inputs: Vec<InputPlan>,
    pub params: Vec<ParamPlan>,
    /// Signals with values in their ranges, varying arbitrarily in time (`disturbance`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub disturbances: Vec<ParamPlan>,
    /// `flow[i]` is the derivative of `states[i]`.
    pub flow: Vec<Expr>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetworkPlan {
    pub name: String,
    pub path: String,
    pub sha256: String,
    pub format: NetFormat,
    pub inputs: usize,
    pub outputs: usize,
    pub activations: Vec<Activation>,
    /// This network's own method (`method ... for NAME`); absent: `settings.method`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerPlan {
    /// Control period in seconds (the exact value lies inside).
    pub period: Bounds,
    pub control: Control,
    /// When the behavior layer runs; `null` for a single planner.
    pub trigger: Option<Trigger>,
    /// Sensor noise (`noise`): a fresh value of each range at every control step.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub noises: Vec<ParamPlan>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateAssign {
    pub state: usize,
    pub value: Expr,
}

/// Discrete updates applied at the start of control step `step` (step 0 is the initial
/// time), before the planner runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UpdatePlan {
    pub step: usize,
    pub assign: Vec<StateAssign>,
    pub source: SourceRef,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetPlan {
    pub name: String,
    pub constraints: Vec<LinearConstraint>,
    pub source: SourceRef,
    /// `during [a, b]` (unsafe sets and `reach_during` obligations): the time window, in
    /// seconds after the initial time, each end the interval holding its exact value.
    /// Absent: every time (unsafe sets; goals, reach targets at a step and avoided sets
    /// never have one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub during: Option<Range>,
}

impl SetPlan {
    /// Whether the set counts at some time of `t` (seconds after the start): `t` meets the
    /// window's outer reading `[a.lo, b.hi]` (every time the exact window may hold); always
    /// without a window.
    pub fn active_during(&self, t_lo: f64, t_hi: f64) -> bool {
        self.during.is_none_or(|w| {
            let o = w.outer();
            t_hi >= o.lo && t_lo <= o.hi
        })
    }

    /// Whether `[t_lo, t_hi]` lies inside the window's inner reading `[a.hi, b.lo]` (times
    /// provably in the exact window); always without a window.
    pub fn surely_active(&self, t_lo: f64, t_hi: f64) -> bool {
        self.during.is_none_or(|w| w.inner().is_some_and(|i| i.lo <= t_lo && t_hi <= i.hi))
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReachObligation {
    pub set: SetPlan,
    /// Every trajectory must be inside `set` at the end of this many control steps.
    pub step: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowPlan {
    pub name: String,
    pub state: usize,
    pub range: Range,
    pub avoid: SetPlan,
}

impl WindowPlan {
    /// The avoided set restricted to `lo <= state <= hi`: the states that refute a window
    /// `[lo, hi]` (over `n` states).
    pub fn avoided_within(&self, lo: f64, hi: f64, n: usize) -> SetPlan {
        use crate::check::model::Bounds;
        let unit = |sign: f64| {
            let mut c = vec![Bounds::point(0.0); n];
            if let Some(slot) = c.get_mut(self.state) {
                *slot = Bounds::point(sign);
            }
            c
        };
        let mut set = self.avoid.clone();
        // lo <= x: -x <= -lo; x <= hi
        set.constraints.push(LinearConstraint { coeffs: unit(-1.0), bound: Bounds::point(-lo), strict: false });
        set.constraints.push(LinearConstraint { coeffs: unit(1.0), bound: Bounds::point(hi), strict: false });
        set
    }
}

fn first_index() -> usize {
    1
}

fn is_first_index(i: &usize) -> bool {
    *i == 1
}

impl ReachPlan {
    /// How the block is called: its name, else `P on S` (`P on S #2` for the second
    /// unnamed block of that pair).
    pub fn label(&self) -> String {
        match (&self.name, self.index) {
            (Some(n), _) => n.clone(),
            (None, 1) => format!("{} on {}", self.planner, self.scenario),
            (None, i) => format!("{} on {} #{i}", self.planner, self.scenario),
        }
    }

    /// [`Expr::map_leaves`] over every expression of the loop: the flow, the updates and
    /// the control law (sets are linear rows, not expressions).
    pub fn map_leaves(&mut self, f: &dyn Fn(&Expr) -> Option<Expr>) {
        self.system.flow.iter_mut().for_each(|e| e.map_leaves(f));
        for u in &mut self.setup.updates {
            u.assign.iter_mut().for_each(|a| a.value.map_leaves(f));
        }
        self.controller.control.map_leaves(f);
    }

    /// The window range a block's expectation names, `expect window [a, b]` or `expect no
    /// window [a, b]`: its window's index and the range.
    pub fn queried_window(&self) -> Option<(usize, f64, f64)> {
        match &self.settings.expect {
            Some(Expectation::Window { window, lo, hi }) => Some((*window, *lo, *hi)),
            Some(Expectation::NoWindow { window, holding: Some([lo, hi]) }) => Some((*window, *lo, *hi)),
            _ => None,
        }
        .filter(|(w, _, _)| *w < self.setup.windows.len())
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioPlan {
    /// One range per state (each end the interval holding its exact value).
    pub initial: Vec<Range>,
    pub updates: Vec<UpdatePlan>,
    #[serde(rename = "unsafe")]
    pub unsafe_sets: Vec<SetPlan>,
    pub goals: Vec<SetPlan>,
    pub reach: Vec<ReachObligation>,
    /// `reach ... during [a, b]`: every trajectory is inside the set at every time of its
    /// `during` window (always `Some`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reach_during: Vec<SetPlan>,
    pub horizon_steps: usize,
    pub windows: Vec<WindowPlan>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub expect: Option<Expectation>,
    /// `null`: the engine chooses for the network sizes.
    pub method: Option<Method>,
    pub partition: Partition,
    pub samples: Option<u64>,
    pub time_limit_s: Option<f64>,
}

/// Plans for every verify block of the root file. The model must be free of errors.
pub fn build(model: &Model, sources: &SourceMap, spec: &str) -> PlanFile {
    let plans = model.verifies.iter().filter(|v| v.root).map(|v| plan_one(model, sources, v)).collect();
    PlanFile { format: "hnnc-plan".to_string(), version: PLAN_VERSION, spec: spec.to_string(), plans }
}

fn source_ref(sources: &SourceMap, o: Origin) -> SourceRef {
    let lc = sources.line_col(o.file, o.span.start);
    SourceRef {
        file: sources.name(o.file).to_string(),
        line: lc.line,
        column: lc.column,
        start: o.span.start,
        end: o.span.end,
    }
}

fn set_plan(sources: &SourceMap, s: &LinearSet) -> SetPlan {
    SetPlan {
        name: s.name.clone(),
        constraints: s.constraints.clone(),
        source: source_ref(sources, s.origin),
        during: s.during,
    }
}

fn plan_one(model: &Model, sources: &SourceMap, v: &crate::check::model::Verify) -> ReachPlan {
    let planner = &model.planners[v.planner];
    let scenario = &model.scenarios[v.scenario];
    let sys = &model.systems[planner.system];

    // The networks this planner calls, numbered in order of first use.
    let mut control = planner.control.clone();
    let mut order: Vec<usize> = Vec::new();
    control.visit_nets(&mut |net| {
        if !order.contains(net) {
            order.push(*net);
        }
    });
    let renumber: BTreeMap<usize, usize> = order.iter().enumerate().map(|(new, old)| (*old, new)).collect();
    control.visit_nets(&mut |net| *net = renumber.get(net).copied().unwrap_or(*net));
    let networks = order
        .iter()
        .map(|i| {
            let n = &model.networks[*i];
            NetworkPlan {
                name: n.name.clone(),
                path: n.path.clone(),
                sha256: n.sha256.clone(),
                format: n.format,
                inputs: n.inputs,
                outputs: n.outputs,
                activations: n.activations.clone(),
                method: v.network_methods.iter().find(|(net, _)| net == i).map(|(_, m)| *m),
            }
        })
        .collect();

    let unit = |u: Option<crate::check::units::Unit>| u.map(|u| u.to_string());
    let system = SystemPlan {
        name: sys.name.clone(),
        states: sys.states.iter().map(|s| VarPlan { name: s.name.clone(), unit: unit(s.unit) }).collect(),
        inputs: sys
            .inputs
            .iter()
            .map(|i| InputPlan { name: i.var.name.clone(), unit: unit(i.var.unit), bounds: i.bounds })
            .collect(),
        params: sys
            .params
            .iter()
            .map(|p| ParamPlan { name: p.var.name.clone(), unit: unit(p.var.unit), range: p.range })
            .collect(),
        disturbances: sys
            .disturbances
            .iter()
            .map(|p| ParamPlan { name: p.var.name.clone(), unit: unit(p.var.unit), range: p.range })
            .collect(),
        flow: sys.flow.iter().map(|f| f.clone().unwrap_or(Expr::constant(Bounds::point(0.0)))).collect(),
    };
    // By step, and in source order within a step (a stable sort): the order they apply in.
    let mut updates: Vec<UpdatePlan> = scenario
        .updates
        .iter()
        .zip(&v.update_steps)
        .map(|(u, step)| UpdatePlan {
            step: *step,
            assign: u.assign.iter().map(|(s, e)| StateAssign { state: *s, value: e.clone() }).collect(),
            source: source_ref(sources, u.origin),
        })
        .collect();
    updates.sort_by_key(|u| u.step);
    let setup = ScenarioPlan {
        initial: scenario.initial.clone(),
        updates,
        unsafe_sets: scenario.unsafe_sets.iter().map(|s| set_plan(sources, s)).collect(),
        goals: scenario.goals.iter().map(|s| set_plan(sources, s)).collect(),
        reach: scenario
            .reach
            .iter()
            .zip(&v.reach_steps)
            .map(|(r, step)| ReachObligation { set: set_plan(sources, &r.set), step: *step })
            .collect(),
        reach_during: scenario.reach_during.iter().map(|s| set_plan(sources, s)).collect(),
        horizon_steps: v.horizon_steps,
        windows: scenario
            .windows
            .iter()
            .map(|w| WindowPlan {
                name: w.name.clone(),
                state: w.state,
                range: w.range,
                avoid: set_plan(sources, &w.avoid),
            })
            .collect(),
    };
    ReachPlan {
        name: v.name.clone(),
        index: v.index,
        planner: planner.name.clone(),
        scenario: scenario.name.clone(),
        source: source_ref(sources, v.origin),
        system,
        networks,
        controller: ControllerPlan {
            period: v.period,
            control,
            trigger: v.trigger,
            noises: planner
                .noises
                .iter()
                .map(|p| ParamPlan { name: p.var.name.clone(), unit: unit(p.var.unit), range: p.range })
                .collect(),
        },
        setup,
        settings: Settings {
            expect: v.expect.clone(),
            method: v.method,
            partition: v.partition,
            samples: v.samples,
            time_limit_s: v.time_limit_s,
        },
    }
}

/// The blocks `only` selects (the block's name, `P on S #2`, a planner, a scenario or
/// `PLANNER on SCENARIO`; all without it),
/// or an error message listing the blocks.
pub fn select<'a>(
    plans: &'a [ReachPlan],
    only: Option<&str>,
    spec: &std::path::Path,
) -> Result<Vec<&'a ReachPlan>, String> {
    let selected: Vec<&ReachPlan> = plans
        .iter()
        .filter(|p| {
            only.is_none_or(|o| {
                let pair = format!("{} on {}", p.planner, p.scenario);
                o == p.planner || o == p.scenario || o == pair || o == p.label()
            })
        })
        .collect();
    if !selected.is_empty() || (only.is_none() && plans.is_empty()) {
        return Ok(selected);
    }
    let names: Vec<String> = plans.iter().map(|p| format!("`{}`", p.label())).collect();
    Err(match only {
        Some(o) if !names.is_empty() => format!("no verify block matches `{o}`; the blocks are {}", names.join(", ")),
        _ => format!("`{}` has no verify block", spec.display()),
    })
}
