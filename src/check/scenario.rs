//! `scenario` items: the initial box, timed updates, unsafe / goal / reach sets, the
//! horizon and merge windows.

use super::exact::Value;
use super::expr::Scope;
use super::model::{Bounds, Expr, LinearSet, Range, Reach, Scenario, Update, Window};
use super::names::Global;
use super::units::{Dim, Unit};
use super::verify::show;
use super::{At, Checker};
use crate::diag::{Code, Diagnostic, Span};
use crate::syntax::{self as ast, InitValue, ScenarioMember};
use std::collections::HashMap;

impl Checker<'_> {
    pub(super) fn check_scenario(&mut self, at: At<ast::Scenario>) {
        let errors_before = self.error_count();
        let s = at.item;
        let mut scenario = Scenario {
            name: s.name.text.clone(),
            doc: self.doc(at.loaded, s.span),
            system: usize::MAX,
            initial: Vec::new(),
            updates: Vec::new(),
            unsafe_sets: Vec::new(),
            goals: Vec::new(),
            reach: Vec::new(),
            reach_during: Vec::new(),
            horizon: Bounds::point(0.0),
            horizon_exact: None,
            windows: Vec::new(),
            origin: at.origin(s.name.span),
            ok: false,
        };
        let mut complete = false;
        if let Some(system) = self.resolve(at.file, &s.system, "a system", |g| match g {
            Global::System(i) => Some(*i),
            _ => None,
        }) {
            scenario.system = system;
            complete = self.scenario_body(at, &mut scenario);
        }
        scenario.ok = complete && self.error_count() == errors_before;
        self.model.scenarios.push(scenario);
    }

    /// Checks the members into `out`; false when a part has no value although nothing new
    /// was reported (a number the parser already rejected, say).
    fn scenario_body(&mut self, at: At<ast::Scenario>, out: &mut Scenario) -> bool {
        let s = at.item;
        let file = at.file;
        let system = out.system;
        let n = self.model.systems[system].states.len();
        let mut initial: Vec<Option<Initial>> = vec![None; n];
        let mut initial_span: Option<Span> = None;
        let mut horizon: Option<Value> = None;
        // A horizon that was given but is invalid is reported where it stands, not as missing.
        let mut horizon_given = false;
        let mut complete = true;
        let mut set_names: HashMap<String, Span> = HashMap::new();
        // `during` windows to check against the horizon: (index, is a reach obligation, window).
        let mut windows: Vec<(usize, bool, TimeWindow)> = Vec::new();
        let mut name_set = |this: &mut Self, name: &ast::Name| {
            if let Some(prev) = set_names.get(&name.text) {
                this.push(
                    Diagnostic::error(
                        Code::DuplicateName,
                        format!("`{}` is defined twice in `{}`", name.text, s.name.text),
                    )
                    .at(file, name.span, "defined again here")
                    .also(file, *prev, "first defined here"),
                );
            } else {
                set_names.insert(name.text.clone(), name.span);
            }
        };
        for m in &s.members {
            match m {
                ScenarioMember::Initial(entries, span) => {
                    if initial_span.is_some() {
                        self.duplicate_option(file, *span, "initial");
                    }
                    initial_span = Some(*span);
                    for e in entries {
                        self.initial_entry(file, system, e, &mut initial);
                    }
                }
                ScenarioMember::Horizon(e, span) => {
                    if horizon_given {
                        self.duplicate_option(file, *span, "horizon");
                    }
                    horizon_given = true;
                    if let Some(h) = self.time_value(file, e, "the horizon") {
                        horizon = Some(h);
                    }
                }
                ScenarioMember::Unsafe { set, during } => {
                    name_set(self, &set.name);
                    let window = during.as_ref().map(|d| self.during_window(file, d));
                    let ls = self.linear_set(file, system, &set.name.text, &set.constraints, set.span);
                    match (ls, window) {
                        (Some(ls), None) => out.unsafe_sets.push(ls),
                        (Some(ls), Some(Some(w))) => {
                            windows.push((out.unsafe_sets.len(), false, w.clone()));
                            out.unsafe_sets.push(LinearSet { during: Some(w.range), ..ls });
                        }
                        _ => {}
                    }
                }
                ScenarioMember::Goal(set) => {
                    name_set(self, &set.name);
                    if let Some(ls) = self.linear_set(file, system, &set.name.text, &set.constraints, set.span) {
                        out.goals.push(ls);
                    }
                }
                ScenarioMember::Reach { set, time: ast::ReachTime::During(d) } => {
                    name_set(self, &set.name);
                    let window = self.during_window(file, d);
                    let ls = self.linear_set(file, system, &set.name.text, &set.constraints, set.span);
                    if let (Some(ls), Some(w)) = (ls, window) {
                        windows.push((out.reach_during.len(), true, w.clone()));
                        out.reach_during.push(LinearSet { during: Some(w.range), ..ls });
                    }
                }
                ScenarioMember::Reach { set, time: ast::ReachTime::At(time) } => {
                    name_set(self, &set.name);
                    let t = self.time_value(file, time, "the time of a reach obligation");
                    let ls = self.linear_set(file, system, &set.name.text, &set.constraints, set.span);
                    if let (Some(set), Some(time)) = (ls, t) {
                        out.reach.push(Reach { set, time: time.bounds, time_exact: time.exact });
                    }
                }
                ScenarioMember::Window { name, var, range, avoid, span } => {
                    name_set(self, name);
                    let states = &self.model.systems[system].states;
                    let Some(state) = states.iter().position(|v| v.name == var.text) else {
                        let names: Vec<String> = states.iter().map(|v| v.name.clone()).collect();
                        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
                        self.unknown(file, var.span, &var.text, "state", &refs);
                        continue;
                    };
                    let unit = states[state].unit;
                    let r = self.interval(file, range, unit, "the window range");
                    let a = self.linear_set(file, system, &name.text, avoid, *span);
                    if let (Some(range), Some(avoid)) = (r, a) {
                        out.windows.push(Window {
                            name: name.text.clone(),
                            doc: self.doc(at.loaded, *span),
                            state,
                            range,
                            avoid,
                        });
                    }
                }
                ScenarioMember::At { .. } => {}
            }
        }
        // Updates after the initial set: their clock must have a point initial value.
        for m in &s.members {
            if let ScenarioMember::At { clock, time, assigns, span } = m
                && let Some(u) = self.update(file, system, clock, time, assigns, *span, &initial)
            {
                out.updates.push(u);
            }
        }
        // Updates stay in source order: updates of one step apply in that order (each
        // update's time is in its own clock, so times do not order them; the plan orders
        // them by step, stably).
        let missing: Vec<String> = (0..n)
            .filter(|i| initial[*i].is_none())
            .map(|i| self.model.systems[system].states[i].name.clone())
            .collect();
        if !missing.is_empty() {
            let list = missing.iter().map(|m| format!("`{m}`")).collect::<Vec<_>>().join(", ");
            self.push(
                Diagnostic::error(Code::InitialIncomplete, format!("the initial set does not give {list}"))
                    .at(file, initial_span.unwrap_or(s.name.span), "every state needs an initial interval or value")
                    .hint(format!("add `{} in [lo, hi]` or `{} = value` to `initial`", missing[0], missing[0])),
            );
        }
        out.initial =
            initial.iter().map(|b| b.as_ref().map_or(Range::point(Bounds::point(0.0)), |b| b.range)).collect();
        let horizon = match horizon {
            Some(h) => h,
            None => match out.reach.iter().max_by(|a, b| a.time.hi.total_cmp(&b.time.hi)) {
                Some(r) => Value::new(r.time, r.time_exact.clone()),
                None if horizon_given => {
                    complete = false;
                    Value::point(0.0)
                }
                None => {
                    self.push(
                        Diagnostic::error(Code::MissingHorizon, format!("scenario `{}` has no horizon", s.name.text))
                            .at(file, s.name.span, "how long should the analysis run?")
                            .hint(
                                "add `horizon 10 s` (or a `reach ... at T` obligation, whose time is then the horizon; \
                                 a `during` window does not set it)",
                            ),
                    );
                    Value::point(0.0)
                }
            },
        };
        for r in &out.reach {
            if Value::new(r.time, r.time_exact.clone()).above(&horizon) == Some(true) {
                let origin = r.set.origin;
                self.push(
                    Diagnostic::error(Code::BadTime, format!("reach obligation `{}` is after the horizon", r.set.name))
                        .at(origin.file, origin.span, "its time is later than the horizon")
                        .hint("raise the horizon or move the obligation earlier"),
                );
            }
        }
        for (i, reach, w) in &windows {
            if w.end.above(&horizon) == Some(true) {
                let set = if *reach { out.reach_during.get(*i) } else { out.unsafe_sets.get(*i) };
                let name = set.map_or("", |s| s.name.as_str());
                self.push(
                    Diagnostic::error(
                        Code::WindowOutside,
                        format!("the time window of `{name}` ends after the horizon"),
                    )
                    .at(file, w.span, format!("ends at {} s", show(&w.end)))
                    .hint(format!(
                        "end the window at most at the horizon ({} s), or raise the horizon",
                        show(&horizon)
                    )),
                );
            }
        }
        out.horizon = horizon.bounds;
        out.horizon_exact = horizon.exact;
        complete
    }

    /// A `during [a, b]` window: two constant times in seconds (a number without a unit
    /// means seconds), `0 <= a <= b` (ordered exactly, as every interval).
    fn during_window(&mut self, file: crate::diag::FileId, d: &ast::During) -> Option<TimeWindow> {
        let [a, b] = self.interval_ends(file, &d.window, Some(Unit::SECOND), "a time window")?;
        // 0 <= a, decided exactly (a start that cannot be ordered with 0 is refused too).
        if Value::point(0.0).above(&a) != Some(false) {
            self.push(
                Diagnostic::error(Code::WindowOutside, "this time window starts before the initial time")
                    .at(file, d.window.lo.span, format!("starts at {} s", show(&a)))
                    .hint("times are seconds after the initial time: start the window at 0 s or later"),
            );
            return None;
        }
        Some(TimeWindow { range: Range { lo: a.bounds, hi: b.bounds }, end: b, span: d.span })
    }

    fn initial_entry(
        &mut self,
        file: crate::diag::FileId,
        system: usize,
        e: &ast::InitEntry,
        initial: &mut [Option<Initial>],
    ) {
        let sys = &self.model.systems[system];
        let Some(i) = sys.states.iter().position(|v| v.name == e.state.text) else {
            let other = if sys.inputs.iter().any(|v| v.var.name == e.state.text) {
                Some("an input: the planner sets it")
            } else if sys.params.iter().any(|v| v.var.name == e.state.text) {
                Some("a parameter: its range is given in the system")
            } else {
                None
            };
            if let Some(other) = other {
                self.push(
                    Diagnostic::error(
                        Code::WrongKind,
                        format!("`{}` is not a state: the initial set gives states only", e.state.text),
                    )
                    .at(file, e.state.span, other),
                );
            } else {
                let names: Vec<String> = sys.states.iter().map(|v| v.name.clone()).collect();
                let refs: Vec<&str> = names.iter().map(String::as_str).collect();
                self.unknown(file, e.state.span, &e.state.text, "state", &refs);
            }
            return;
        };
        let unit = sys.states[i].unit;
        if let Some(prev) = initial[i].as_ref().map(|p| p.span) {
            self.push(
                Diagnostic::error(
                    Code::InitialDuplicate,
                    format!("state `{}` is given twice in the initial set", e.state.text),
                )
                .at(file, e.span, "given again here")
                .also(file, prev, "first given here"),
            );
            return;
        }
        let value = match &e.value {
            InitValue::In(iv) => self.interval_ends(file, iv, unit, "an initial interval").map(|[lo, hi]| {
                let range = Range { lo: lo.bounds, hi: hi.bounds };
                // `[v, v]` is a single value only when its ends are exactly equal.
                let single = (lo.exact.is_some() && lo.exact == hi.exact).then_some(lo);
                Initial { range, span: e.span, single }
            }),
            InitValue::Eq(v) => {
                let c = self.constant(file, v, "an initial value");
                c.and_then(|(b, d)| {
                    let want = unit.map_or(Dim::Free, Dim::Known);
                    if d.fits(want) {
                        Some(Initial { range: Range::point(b.bounds), span: e.span, single: Some(b) })
                    } else {
                        self.unit_mismatch(file, v.span, d, want, &format!("state `{}`", e.state.text));
                        None
                    }
                })
            }
        };
        // When it was reported already, it is marked as given so the coverage check does
        // not repeat it.
        initial[i] = Some(value.unwrap_or(Initial {
            range: Range::point(Bounds::point(0.0)),
            span: e.span,
            single: Some(Value::point(0.0)),
        }));
    }

    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        file: crate::diag::FileId,
        system: usize,
        clock: &ast::Name,
        time: &ast::Expr,
        assigns: &[ast::Assign],
        span: Span,
        initial: &[Option<Initial>],
    ) -> Option<Update> {
        let sys = &self.model.systems[system];
        let Some(c) = sys.states.iter().position(|v| v.name == clock.text) else {
            let names: Vec<String> = sys.states.iter().map(|v| v.name.clone()).collect();
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            self.unknown(file, clock.span, &clock.text, "state", &refs);
            return None;
        };
        let is_clock = matches!(sys.flow.get(c), Some(Some(Expr::Const { lo, hi })) if *lo == 1.0 && *hi == 1.0);
        if !is_clock {
            self.push(
                Diagnostic::error(
                    Code::NotAClock,
                    format!(
                        "`{}` is not a clock: updates are timed by a state with `der {} = 1`",
                        clock.text, clock.text
                    ),
                )
                .at(file, clock.span, "not a clock")
                .hint("time updates by a clock state, e.g. `state t: s` with `der t = 1`"),
            );
            return None;
        }
        let start = match initial.get(c).and_then(Option::as_ref) {
            Some(Initial { single: Some(v), .. }) => v.clone(),
            Some(Initial { span: at, .. }) => {
                let at = *at;
                self.push(
                    Diagnostic::error(Code::NotAClock, format!("clock `{}` must start at a single value", clock.text))
                        .at(file, clock.span, "update timed by this clock")
                        .also(file, at, "initial interval given here")
                        .hint(format!("write `{} = value` in `initial`", clock.text)),
                );
                return None;
            }
            None => return None,
        };
        let unit = sys.states[c].unit;
        let (t, dim) = self.constant(file, time, "an update time")?;
        let want = unit.map_or(Dim::Free, Dim::Known);
        if !dim.fits(want) {
            self.unit_mismatch(file, time.span, dim, want, &format!("clock `{}`", clock.text));
            return None;
        }
        let scope = Scope::system(file, system, "an update", Code::WrongKind);
        let mut assign = Vec::new();
        let mut seen: HashMap<usize, Span> = HashMap::new();
        for a in assigns {
            let lowered = self.lower(&a.value, &scope);
            let sys = &self.model.systems[system];
            let Some(i) = sys.states.iter().position(|v| v.name == a.target.text) else {
                let names: Vec<String> = sys.states.iter().map(|v| v.name.clone()).collect();
                let refs: Vec<&str> = names.iter().map(String::as_str).collect();
                self.unknown(file, a.target.span, &a.target.text, "state", &refs);
                continue;
            };
            if let Some(prev) = seen.insert(i, a.span) {
                self.push(
                    Diagnostic::error(
                        Code::DuplicateAssign,
                        format!("state `{}` is updated twice at once", a.target.text),
                    )
                    .at(file, a.span, "again here")
                    .also(file, prev, "first here"),
                );
                continue;
            }
            let Some((v, d)) = lowered else { continue };
            let want = self.model.systems[system].states[i].unit.map_or(Dim::Free, Dim::Known);
            if !d.fits(want) {
                self.unit_mismatch(file, a.value.span, d, want, &format!("state `{}`", a.target.text));
                continue;
            }
            assign.push((i, v));
        }
        let since_start = t.exact.as_ref().zip(start.exact.as_ref()).and_then(|(t, s)| t.sub(s));
        Some(Update { time: t.bounds, since_start, clock: c, assign, origin: super::Origin { file, span } })
    }
}

/// A checked `during` window.
#[derive(Clone)]
struct TimeWindow {
    range: Range,
    /// Its end, exactly when it can be.
    end: Value,
    span: Span,
}

/// One state's entry in the initial set, as the scenario's updates need it.
#[derive(Clone)]
struct Initial {
    range: Range,
    span: Span,
    /// The value, when the entry is a single one (`t = v`, or `t in [v, v]`).
    single: Option<Value>,
}
