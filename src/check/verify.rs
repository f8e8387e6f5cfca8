//! `verify` and `train` items: a planner on a scenario, with the checks that need both
//! (control steps), the expectation and the analysis options.

use super::bounds;
use super::exact::{Exact, Value};
use super::methods::OwnMethods;
use super::model::{BinOp, Bounds, Control, Expectation, Partition, Range, Train, Trigger, TriggerSyntax, Verify};
use super::names::Global;
use super::netfile::Activation;
use super::system::NOT_EXACT;
use super::{At, Checker};
use crate::diag::{Code, Diagnostic, FileId, Span};
use crate::syntax::{self as ast, Expect, TrainOption, VerifyOption};

/// Defaults when a method is named without its parameter.
pub const DEFAULT_BERNSTEIN_DEGREE: u32 = 3;
pub const DEFAULT_TAYLOR_ORDER: u32 = 4;
/// Defaults of `train`.
pub const DEFAULT_TRAIN_SAMPLES: u64 = 10_000;

/// The most control steps a horizon may have (the engine and the simulator keep per-step
/// results; beyond this a hostile or mistyped horizon would exhaust memory).
pub const MAX_HORIZON_STEPS: usize = 100_000;

/// How many control periods a duration is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steps {
    /// A whole number `k >= 0` of periods (saturated at `usize::MAX`).
    Whole(usize),
    /// Not a whole number of periods, or negative.
    Off,
    /// The interval of the ratio holds a whole number, but a time has no exact value, so
    /// that the ratio is one cannot be shown.
    Unproven,
}

/// `duration / period` in whole periods, decided exactly in decimal when both have exact
/// values (`1.2 / 0.1` is 12, `1.00000000000000001 / 0.1` is not whole). Otherwise only a
/// ratio whose interval holds no whole number is decided (`Off`); any other is `Unproven`:
/// an interval cannot show that a value is exactly whole.
pub fn steps(duration: &Value, period: &Value) -> Steps {
    if let (Some(d), Some(p)) = (&duration.exact, &period.exact) {
        return match d.ratio(p) {
            Some(r) => r.whole().map_or(Steps::Off, Steps::Whole),
            None => Steps::Off,
        };
    }
    match bounds::bin(BinOp::Div, duration.bounds, period.bounds) {
        Some(r) if r.hi < 0.0 || r.lo.ceil() > r.hi.floor() => Steps::Off,
        _ => Steps::Unproven,
    }
}

impl Checker<'_> {
    pub(super) fn check_verify(&mut self, at: At<ast::Verify>) {
        let v = at.item;
        let file = at.file;
        let index = self.verify_index(at);
        let planner = self.resolve(file, &v.planner, "a planner", |g| match g {
            Global::Planner(i) => Some(*i),
            _ => None,
        });
        let scenario = self.resolve(file, &v.scenario, "a scenario", |g| match g {
            Global::Scenario(i) => Some(*i),
            _ => None,
        });
        let mut seen: Vec<(&'static str, Span)> = Vec::new();
        let mut once = |this: &mut Self, key: &'static str, span: Span| {
            if seen.iter().any(|(k, _)| *k == key) {
                this.duplicate_option(file, span, key);
            }
            seen.push((key, span));
        };
        let mut expect = None;
        let mut method = None;
        let mut own_methods = OwnMethods::default();
        let mut partition = Partition::Auto;
        let mut samples = None;
        let mut time_limit_s = None;
        let mut period_override = None;
        let mut trigger_override: Option<(TriggerSyntax, Option<Exact>, Span)> = None;
        for o in &v.options {
            match o {
                VerifyOption::Expect(e, span) => {
                    once(self, "expect", *span);
                    expect = Some((e, *span));
                }
                VerifyOption::Method(m, nets, span) if nets.is_empty() => {
                    once(self, "method", *span);
                    method = self.method_value(file, m);
                }
                VerifyOption::Method(m, nets, _) => {
                    let value = self.method_value(file, m);
                    for name in nets {
                        if let Some(net) = self.network_for_method(file, name) {
                            own_methods.note(self, file, net, name.span, value);
                        }
                    }
                }
                VerifyOption::Partition(p, span) => {
                    once(self, "partition", *span);
                    if let Some(e) = p
                        && let Some((b, _)) = self.const_expr(file, e, "a partition width")
                    {
                        if b.lo > 0.0 && b.hi <= 1.0 {
                            partition = Partition::Fixed { width: b.lo };
                        } else {
                            self.push(
                                    Diagnostic::error(Code::BadOption, "a partition width is a fraction of the initial box, in (0, 1]")
                                        .at(file, e.span, "out of range")
                                        .hint("`partition 0.05` starts from cells 1/20 of the initial box wide; `partition auto` chooses"),
                                );
                        }
                    }
                }
                VerifyOption::Samples(e, span) => {
                    once(self, "samples", *span);
                    samples = self.whole_number(file, e, "the number of samples", 0, 1_000_000_000_000);
                }
                VerifyOption::TimeLimit(e, span) => {
                    once(self, "time limit", *span);
                    time_limit_s = self.time_value(file, e, "the time limit").map(|v| v.bounds.hi);
                }
                VerifyOption::Every(e, span) => {
                    once(self, "every", *span);
                    period_override = self.time_value(file, e, "the control period").map(|v| (v, *span));
                }
                VerifyOption::Trigger(t) => {
                    once(self, "trigger", t.span);
                    trigger_override = self.trigger_syntax(file, t).map(|(s, exact)| (s, exact, t.span));
                }
            }
        }
        let (Some(pi), Some(si)) = (planner, scenario) else {
            return;
        };
        let (p, s) = (&self.model.planners[pi], &self.model.scenarios[si]);
        if !p.ok || !s.ok {
            return;
        }
        if p.system != s.system {
            let (ps, ss) = (self.model.systems[p.system].name.clone(), self.model.systems[s.system].name.clone());
            self.push(
                Diagnostic::error(
                    Code::SystemMismatch,
                    format!("planner `{}` is for `{ps}` but scenario `{}` is for `{ss}`", p.name, s.name),
                )
                .at(file, v.planner.span, format!("for `{ps}`"))
                .also(file, v.scenario.span, format!("for `{ss}`")),
            );
            return;
        }
        let errors_before = self.error_count();
        let override_span = period_override.as_ref().map(|o| o.1);
        let period = period_override.map_or(Value::new(p.period, p.period_exact.clone()), |o| o.0);
        // Where the trigger, and a period it must fit, were chosen: the overrides, if any.
        let trigger_span = trigger_override.as_ref().map_or(v.span, |t| t.2);
        let fit_span = trigger_override.as_ref().map(|t| t.2).or(override_span).unwrap_or(v.span);
        let hierarchical = matches!(p.control, Control::Hierarchical { .. });
        let (p_name, p_trigger) = (p.name.clone(), p.trigger.map(|t| (t, p.trigger_exact.clone())));
        if let (Some((_, _, span)), false) = (&trigger_override, hierarchical) {
            let span = *span;
            self.push(
                Diagnostic::error(Code::BadTrigger, format!("planner `{p_name}` has no behavior layer to trigger")).at(
                    file,
                    span,
                    "nothing to trigger",
                ),
            );
        }
        let trigger_syntax = trigger_override.map(|t| (t.0, t.1)).or(p_trigger);
        let trigger = if hierarchical {
            self.resolve_trigger(file, (trigger_span, fit_span), trigger_syntax, &period, si)
        } else {
            None
        };
        let s = &self.model.scenarios[si];
        let horizon = Value::new(s.horizon, s.horizon_exact.clone());
        let horizon_in_steps = steps(&horizon, &period);
        let horizon_steps = match horizon_in_steps {
            Steps::Whole(k) if k > 0 => Some(k),
            _ => None,
        };
        let (s_origin, s_name) = (s.origin, s.name.clone());
        // A horizon taken from a reach obligation's time is reported with that obligation.
        let from_reach = s.reach.iter().any(|r| r.time == s.horizon);
        if horizon_steps.is_none() && !from_reach {
            let d = if horizon_in_steps == Steps::Unproven {
                Diagnostic::error(
                    Code::BadTime,
                    format!("the horizon of `{s_name}` cannot be shown to be a whole number of control periods"),
                )
                .note(NOT_EXACT)
                .hint("write the horizon and the period with decimals (e.g. `horizon 1.2 s`), so that the step count is decided exactly")
            } else {
                Diagnostic::error(
                    Code::BadTime,
                    format!("the horizon of `{s_name}` is not a whole number of control periods"),
                )
                .hint("make the horizon a multiple of the period (the engine analyses whole steps)")
            };
            self.push(d.at(file, v.span, format!("control period {} s", show(&period))).also(
                s_origin.file,
                s_origin.span,
                format!("horizon {} s", show(&horizon)),
            ));
        }
        if let Some(k) = horizon_steps.filter(|k| *k > MAX_HORIZON_STEPS) {
            let count = if k == usize::MAX { format!("more than {}", usize::MAX - 1) } else { k.to_string() };
            self.push(
                Diagnostic::error(
                    Code::TooManySteps,
                    format!(
                        "the horizon of `{s_name}` is {count} control periods; at most {MAX_HORIZON_STEPS} are supported"
                    ),
                )
                .at(file, v.span, format!("control period {} s", show(&period)))
                .also(s_origin.file, s_origin.span, format!("horizon {} s", show(&horizon)))
                .hint("shorten the horizon or lengthen the control period (`every`)"),
            );
        }
        let mut update_steps = Vec::new();
        let updates = self.model.scenarios[si].updates.clone();
        let initial = self.model.scenarios[si].initial.clone();
        for u in &updates {
            let start = initial.get(u.clock).map_or(Bounds::point(0.0), |r| r.lo);
            let after = bounds::bin(BinOp::Sub, u.time, start).map(|b| Value::new(b, u.since_start.clone()));
            let at_step = after.as_ref().map_or(Steps::Off, |a| steps(a, &period));
            let label = format!(
                "{} s after the clock's start",
                after.as_ref().map_or_else(|| show(&Value::new(u.time, None)), show)
            );
            let d = match at_step {
                Steps::Whole(k) if horizon_steps.is_none_or(|h| k <= h) => {
                    update_steps.push(k);
                    continue;
                }
                Steps::Unproven => Diagnostic::error(Code::UpdateOffStep, "this update cannot be shown to fall on a control step")
                    .note(NOT_EXACT)
                    .hint("write the update time and the clock's start with decimals, so that the step is decided exactly"),
                _ => Diagnostic::error(Code::UpdateOffStep, "this update does not fall on a control step within the horizon")
                    .hint("updates happen at control steps: the time since the clock's start must be a multiple of the period"),
            };
            self.push(d.at(u.origin.file, u.origin.span, label).also(
                file,
                v.span,
                format!("control period {} s", show(&period)),
            ));
        }
        let mut reach_steps = Vec::new();
        for r in &self.model.scenarios[si].reach.clone() {
            let time = Value::new(r.time, r.time_exact.clone());
            let d = match steps(&time, &period) {
                Steps::Whole(k) => {
                    reach_steps.push(k);
                    continue;
                }
                Steps::Unproven => Diagnostic::error(
                    Code::BadTime,
                    format!("reach obligation `{}` cannot be shown to be at a control step", r.set.name),
                )
                .note(NOT_EXACT)
                .hint("write its time and the period with decimals, so that the step is decided exactly"),
                Steps::Off => Diagnostic::error(
                    Code::BadTime,
                    format!("reach obligation `{}` is not at a control step", r.set.name),
                ),
            };
            self.push(d.at(r.set.origin.file, r.set.origin.span, format!("at {} s", show(&time))).also(
                file,
                v.span,
                format!("control period {} s", show(&period)),
            ));
        }
        let network_methods = own_methods.of_called(self, file, pi);
        let expectation = expect.and_then(|(e, span)| self.expectation(file, e, span, si));
        if self.error_count() != errors_before {
            return;
        }
        self.model.verifies.push(Verify {
            name: v.name.as_ref().map(|n| n.text.clone()),
            index,
            planner: pi,
            scenario: si,
            expect: expectation,
            method,
            network_methods,
            partition,
            samples,
            time_limit_s,
            horizon_steps: horizon_steps.unwrap_or(0),
            update_steps,
            reach_steps,
            trigger,
            period: period.bounds,
            root: at.loaded.root,
            origin: at.origin(v.span),
        });
    }

    /// `spans`: where the trigger was chosen, and where the period that a `trigger every`
    /// must fit was chosen.
    fn resolve_trigger(
        &mut self,
        file: FileId,
        spans: (Span, Span),
        t: Option<(TriggerSyntax, Option<Exact>)>,
        period: &Value,
        scenario: usize,
    ) -> Option<Trigger> {
        Some(match t {
            None => Trigger::Every { steps: 1 },
            Some((TriggerSyntax::Once, _)) => Trigger::Once,
            Some((TriggerSyntax::OnUpdate, _)) => {
                if self.model.scenarios[scenario].updates.is_empty() {
                    let name = self.model.scenarios[scenario].name.clone();
                    self.push(
                        Diagnostic::warning(
                            Code::UnusedUpdateTrigger,
                            format!("`trigger on update`, but scenario `{name}` has no `at` updates"),
                        )
                        .at(file, spans.0, "the behavior layer runs only at the first step")
                        .hint("use `trigger once` to say so, or add `at` updates to the scenario"),
                    );
                }
                Trigger::OnUpdate
            }
            Some((TriggerSyntax::EverySeconds(d), exact)) => {
                Trigger::Every { steps: self.trigger_steps(file, spans.1, &Value::new(d, exact), period)? }
            }
        })
    }

    /// The control steps of `trigger every D` with `period`, reported at `span` when `D`
    /// is not (or not provably) a whole number of periods.
    pub(super) fn trigger_steps(&mut self, file: FileId, span: Span, every: &Value, period: &Value) -> Option<usize> {
        let d = match steps(every, period) {
            Steps::Whole(k) if k > 0 => return Some(k),
            Steps::Unproven => Diagnostic::error(
                Code::BadTrigger,
                "the trigger interval cannot be shown to be a whole number of control periods",
            )
            .note(NOT_EXACT)
            .hint("write the trigger interval and the period with decimals, so that the steps are decided exactly"),
            _ => Diagnostic::error(Code::BadTrigger, "the trigger interval is not a whole number of control periods")
                .hint("the behavior layer runs at control steps: use a multiple of the period"),
        };
        self.push(d.at(file, span, format!("trigger every {} s, control period {} s", show(every), show(period))));
        None
    }

    fn expectation(&mut self, file: FileId, e: &Expect, span: Span, scenario: usize) -> Option<Expectation> {
        let windows: Vec<String> = self.model.scenarios[scenario].windows.iter().map(|w| w.name.clone()).collect();
        let pick = |this: &mut Self, name: Option<&ast::Name>| -> Option<usize> {
            match name {
                Some(n) => match windows.iter().position(|w| *w == n.text) {
                    Some(i) => Some(i),
                    None => {
                        let refs: Vec<&str> = windows.iter().map(String::as_str).collect();
                        this.unknown(file, n.span, &n.text, "window", &refs);
                        None
                    }
                },
                None if windows.len() == 1 => Some(0),
                None => {
                    let sname = this.model.scenarios[scenario].name.clone();
                    let d = if windows.is_empty() {
                        Diagnostic::error(Code::ExpectWindow, format!("scenario `{sname}` has no `window` to expect"))
                            .at(file, span, "window expectation")
                            .hint("add `window NAME over STATE in [a, b] avoiding { ... }` to the scenario, or expect `safe`")
                    } else {
                        Diagnostic::error(
                            Code::ExpectWindow,
                            format!("scenario `{sname}` has {} windows: say which", windows.len()),
                        )
                        .at(file, span, "which window?")
                        .hint(format!("write `expect window {} [a, b]`", windows[0]))
                    };
                    this.push(d);
                    None
                }
            }
        };
        Some(match e {
            Expect::Safe => Expectation::Safe,
            Expect::Unsafe => Expectation::Unsafe,
            Expect::Unknown => Expectation::Unknown,
            Expect::NoWindow(name, None) => Expectation::NoWindow { window: pick(self, name.as_ref())?, holding: None },
            Expect::NoWindow(name, Some(range)) => {
                let w = pick(self, name.as_ref())?;
                // "No window holds [a, b]" is claimed for the exact range: a window holding
                // the inner reading [a.hi, b.lo] already refutes it.
                let r = self.window_range(file, scenario, w, range)?;
                let b = r.inner().unwrap_or_else(|| r.outer());
                Expectation::NoWindow { window: w, holding: Some([b.lo, b.hi]) }
            }
            Expect::Window(name, range) => {
                let w = pick(self, name.as_ref())?;
                let b = self.window_range(file, scenario, w, range)?.outer();
                Expectation::Window { window: w, lo: b.lo, hi: b.hi }
            }
        })
    }

    /// The range `[a, b]` of an expectation about window `w`, in its state's unit.
    fn window_range(&mut self, file: FileId, scenario: usize, w: usize, range: &ast::Interval) -> Option<Range> {
        let state = self.model.scenarios[scenario].windows[w].state;
        let system = self.model.scenarios[scenario].system;
        let unit = self.model.systems[system].states[state].unit;
        self.interval(file, range, unit, "an expected window")
    }

    pub(super) fn check_train(&mut self, at: At<ast::Train>) {
        let t = at.item;
        let file = at.file;
        let pick_planner = |g: &Global| match g {
            Global::Planner(i) => Some(*i),
            _ => None,
        };
        let target = self.resolve(file, &t.target, "a planner", pick_planner);
        let expert = self.resolve(file, &t.expert, "a planner", pick_planner);
        let scenarios: Vec<Option<usize>> = t
            .scenarios
            .iter()
            .map(|s| {
                self.resolve(file, s, "a scenario", |g| match g {
                    Global::Scenario(i) => Some(*i),
                    _ => None,
                })
            })
            .collect();
        let mut seen: Vec<&'static str> = Vec::new();
        let (mut hidden, mut hidden_act, mut output_act) = (vec![10, 10], Activation::Relu, Activation::Tanh);
        let (mut samples, mut seed, mut epochs) = (DEFAULT_TRAIN_SAMPLES, 0, None);
        for o in &t.options {
            let (key, span) = match o {
                TrainOption::Hidden(_, _, s) => ("hidden", *s),
                TrainOption::Output(_, s) => ("output", *s),
                TrainOption::Samples(_, s) => ("samples", *s),
                TrainOption::Seed(_, s) => ("seed", *s),
                TrainOption::Epochs(_, s) => ("epochs", *s),
            };
            if seen.contains(&key) {
                self.duplicate_option(file, span, key);
            }
            seen.push(key);
            match o {
                TrainOption::Hidden(sizes, act, _) => {
                    hidden = sizes
                        .iter()
                        .filter_map(|e| self.whole_number(file, e, "a hidden layer size", 1, 4096))
                        .map(|x| x as usize)
                        .collect();
                    if let Some(a) = act {
                        hidden_act = self.activation_word(file, a).unwrap_or(hidden_act);
                    }
                }
                TrainOption::Output(a, _) => output_act = self.activation_word(file, a).unwrap_or(output_act),
                TrainOption::Samples(e, _) => {
                    samples = self.whole_number(file, e, "the number of samples", 1, 100_000_000).unwrap_or(samples)
                }
                TrainOption::Seed(e, _) => {
                    seed = self.whole_number(file, e, "the seed", 0, u32::MAX as u64).unwrap_or(seed)
                }
                TrainOption::Epochs(e, _) => epochs = self.whole_number(file, e, "the number of epochs", 1, 1_000_000),
            }
        }
        let (Some(ti), Some(ei)) = (target, expert) else {
            return;
        };
        let Some(sis) = scenarios.into_iter().collect::<Option<Vec<usize>>>() else {
            return;
        };
        let (tp, ep) = (&self.model.planners[ti], &self.model.planners[ei]);
        if !tp.ok || !ep.ok || sis.iter().any(|s| !self.model.scenarios[*s].ok) {
            return;
        }
        // (message, span, label) of each problem; the expert's declaration is shown too.
        let mut problems: Vec<(String, Span, &str)> = Vec::new();
        if tp.system != ep.system || sis.iter().any(|s| self.model.scenarios[*s].system != tp.system) {
            let last = t.scenarios.last().map_or(t.expert.span, |s| s.span);
            problems.push((
                "the target planner, the expert and the scenarios must be for the same system".into(),
                t.target.span.to(last),
                "not all for one system",
            ));
        }
        let mut expert_nets = Vec::new();
        ep.control.clone().visit_nets(&mut |n| expert_nets.push(*n));
        if let Some(n) = expert_nets.first() {
            problems.push((
                format!(
                    "the expert `{}` calls network `{}`; an expert is written with expressions only",
                    ep.name, self.model.networks[*n].name
                ),
                t.expert.span,
                "this expert calls a network",
            ));
        }
        match (&tp.control, &ep.control) {
            (Control::Hierarchical { modes: a, .. }, Control::Hierarchical { modes: b, .. }) => {
                let mut x: Vec<&str> = a.iter().map(|m| m.name.as_str()).collect();
                let mut y: Vec<&str> = b.iter().map(|m| m.name.as_str()).collect();
                x.sort_unstable();
                y.sort_unstable();
                if x != y {
                    problems.push((
                        format!("the target's modes ({}) and the expert's ({}) differ", x.join(", "), y.join(", ")),
                        t.target.span.to(t.expert.span),
                        "different modes",
                    ));
                }
            }
            (Control::Hierarchical { .. }, Control::Single { .. }) => {
                problems.push((
                    "a hierarchical target needs a hierarchical expert (with the same modes)".into(),
                    t.expert.span,
                    "a single control law",
                ));
            }
            _ => {}
        }
        if !problems.is_empty() {
            let expert = ep.origin;
            for (m, span, label) in problems {
                self.push(Diagnostic::error(Code::TrainMismatch, m).at(file, span, label).also(
                    expert.file,
                    expert.span,
                    "the expert is declared here",
                ));
            }
            return;
        }
        self.model.trains.push(Train {
            target: ti,
            expert: ei,
            scenarios: sis,
            hidden,
            hidden_activation: hidden_act,
            output_activation: output_act,
            samples,
            seed,
            epochs,
            root: at.loaded.root,
            origin: at.origin(t.span),
        });
    }

    fn activation_word(&mut self, file: FileId, a: &ast::Name) -> Option<Activation> {
        match Activation::from_word(&a.text) {
            Some(act) => Some(act),
            None => {
                self.push(
                    Diagnostic::error(Code::UnknownOption, format!("unknown activation `{}`", a.text))
                        .at(file, a.span, "not an activation")
                        .hint("activations: relu, tanh, sigmoid, linear"),
                );
                None
            }
        }
    }
}

/// A constant for messages: its exact decimal when it has a short one, else `about` the
/// interval's midpoint to 9 places.
pub(super) fn show(v: &Value) -> String {
    if let Some(s) = v.exact.as_ref().and_then(|q| q.to_decimal(30)).filter(|s| s.len() <= 40) {
        return s;
    }
    let b = v.bounds;
    let m = if b.is_point() { b.lo } else { (b.lo + b.hi) / 2.0 };
    let s = format!("{m:.9}");
    format!("about {}", s.trim_end_matches('0').trim_end_matches('.'))
}
