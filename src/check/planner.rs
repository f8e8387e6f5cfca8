//! `planner` items: the control period, a single control law or a hierarchical planner
//! (behavior layer, mode rules, trigger, one `mode` block per mode).

use super::exact::{Exact, Value};
use super::expr::Scope;
use super::model::{
    Assignment, BehaviorSource, Bounds, Cmp, Cond, Control, Expr, ModeDef, Origin, ParamVar, Planner, Range, Reset,
    RuleDef, Selection, TriggerSyntax, Var,
};
use super::names::Global;
use super::units::Dim;
use super::{At, Checker};
use crate::diag::{Code, Diagnostic, FileId, Span};
use crate::syntax::{self as ast, ModeSelect, PlannerMember, TriggerKind};
use std::collections::HashMap;

impl Checker<'_> {
    pub(super) fn check_planner(&mut self, at: At<ast::Planner>) {
        let planner = self.planner_body(at).unwrap_or_else(|| Planner {
            name: at.item.name.text.clone(),
            doc: None,
            system: usize::MAX,
            period: Bounds::point(0.0),
            period_exact: None,
            trigger: None,
            trigger_exact: None,
            noises: Vec::new(),
            control: Control::Single { assign: Vec::new(), reset: Vec::new() },
            origin: at.origin(at.item.name.span),
            ok: false,
        });
        self.model.planners.push(planner);
    }

    fn planner_body(&mut self, at: At<ast::Planner>) -> Option<Planner> {
        let errors_before = self.error_count();
        let p = at.item;
        let file = at.file;
        let system = self.resolve(file, &p.system, "a system", |g| match g {
            Global::System(i) => Some(*i),
            _ => None,
        });
        let mut period: Option<Value> = None;
        let mut trigger: Option<(TriggerSyntax, Option<Exact>)> = None;
        let mut behavior: Option<&ast::Behavior> = None;
        let mut assigns: Vec<&ast::Assign> = Vec::new();
        let mut modes: Vec<&ast::Mode> = Vec::new();
        let mut seen_every = false;
        for m in &p.members {
            match m {
                PlannerMember::Every(e, span) => {
                    if seen_every {
                        self.duplicate_option(file, *span, "every");
                    }
                    seen_every = true;
                    period = self.time_value(file, e, "the control period");
                }
                PlannerMember::Trigger(t) => {
                    if trigger.is_some() {
                        self.duplicate_option(file, t.span, "trigger");
                    }
                    trigger = self.trigger_syntax(file, t);
                }
                PlannerMember::Behavior(b) => {
                    if behavior.is_some() {
                        self.push(Diagnostic::error(Code::PlannerShape, "a planner has one `behavior` layer").at(
                            file,
                            b.span,
                            "second `behavior`",
                        ));
                    }
                    behavior = Some(b);
                }
                PlannerMember::Assign(a) => assigns.push(a),
                PlannerMember::Mode(m) => modes.push(m),
                PlannerMember::Noise { .. } => {}
            }
        }
        if !seen_every {
            self.push(
                Diagnostic::error(Code::MissingPeriod, format!("planner `{}` has no control period", p.name.text))
                    .at(file, p.name.span, "no `every`")
                    .hint("add `every 0.5 s` (the planner's output is held for one period)"),
            );
        }
        let system = system?;
        let noises = self.noises(file, system, p);
        let scope = Scope {
            networks: true,
            conditionals: true,
            noises: noises.iter().map(|n| (n.var.name.clone(), n.var.unit)).collect(),
            ..Scope::system(file, system, "the planner", Code::WrongKind)
        };
        let control = match behavior {
            None => {
                if !modes.is_empty() {
                    self.push(
                        Diagnostic::error(
                            Code::PlannerShape,
                            "`mode` blocks need a `behavior` layer to choose between them",
                        )
                        .at(file, modes[0].span, "mode without a behavior layer")
                        .hint("add `behavior NET(args) { MODE if CONDITION ... MODE otherwise }`"),
                    );
                }
                // With `mode` blocks the planner was meant to be hierarchical: its trigger
                // and the assignments in its modes are not errors of their own.
                let meant_hierarchical = !modes.is_empty() && assigns.is_empty();
                if let Some(t) = p.members.iter().find_map(|m| match m {
                    PlannerMember::Trigger(t) if !meant_hierarchical => Some(t),
                    _ => None,
                }) {
                    self.push(
                        Diagnostic::error(
                            Code::BadTrigger,
                            "`trigger` applies to a behavior layer, and this planner has none",
                        )
                        .at(file, t.span, "nothing to trigger"),
                    );
                }
                let (assign, reset) = if meant_hierarchical {
                    (Vec::new(), Vec::new())
                } else {
                    self.assignments(file, system, &assigns, &scope, p.name.span, &format!("planner `{}`", p.name.text))
                };
                Control::Single { assign, reset }
            }
            Some(b) => {
                if let Some(a) = assigns.first() {
                    self.push(
                        Diagnostic::error(
                            Code::PlannerShape,
                            "a hierarchical planner assigns inputs inside its `mode` blocks, not at the top",
                        )
                        .at(file, a.span, "top-level assignment")
                        .hint("move it into each `mode` block"),
                    );
                }
                self.hierarchical(file, system, b, &modes, &scope)?
            }
        };
        if let (Some((TriggerSyntax::EverySeconds(d), exact)), Some(period), Some(t)) = (
            &trigger,
            &period,
            p.members.iter().find_map(|m| match m {
                PlannerMember::Trigger(t) => Some(t),
                _ => None,
            }),
        ) {
            self.trigger_steps(file, t.span, &Value::new(*d, exact.clone()), period);
        }
        let ok = period.is_some() && self.error_count() == errors_before;
        let period = period.unwrap_or(Value::point(0.0));
        let (trigger, trigger_exact) = trigger.map_or((None, None), |(t, exact)| (Some(t), exact));
        Some(Planner {
            name: p.name.text.clone(),
            doc: self.doc(at.loaded, p.span),
            system,
            period: period.bounds,
            period_exact: period.exact,
            trigger,
            trigger_exact,
            noises,
            control,
            origin: at.origin(p.name.span),
            ok,
        })
    }

    /// The planner's `noise` declarations: names of their own (not the system's, not
    /// twice), ranges in the declared unit.
    fn noises(&mut self, file: FileId, system: usize, p: &ast::Planner) -> Vec<ParamVar> {
        let mut out: Vec<ParamVar> = Vec::new();
        let mut seen: HashMap<String, Span> = HashMap::new();
        for m in &p.members {
            let PlannerMember::Noise { name, unit, range, .. } = m else { continue };
            let sys = &self.model.systems[system];
            let taken = sys.states.iter().map(|v| &v.name).chain(sys.inputs.iter().map(|v| &v.var.name));
            let taken = taken.chain(sys.params.iter().chain(&sys.disturbances).map(|v| &v.var.name));
            if let Some(prev) = seen.get(&name.text) {
                self.push(
                    Diagnostic::error(Code::DuplicateName, format!("noise `{}` is declared twice", name.text))
                        .at(file, name.span, "declared again here")
                        .also(file, *prev, "first declared here"),
                );
                continue;
            }
            if taken.into_iter().any(|n| *n == name.text) || self.globals.contains_key(&name.text) {
                self.push(
                    Diagnostic::error(
                        Code::DuplicateName,
                        format!("noise `{}` has the name of a variable of the system or of a global item", name.text),
                    )
                    .at(file, name.span, "clashes with that name")
                    .hint("noise needs a name of its own, such as `e_x` for the error of measuring `x`"),
                );
                continue;
            }
            seen.insert(name.text.clone(), name.span);
            let var = Var {
                name: name.text.clone(),
                unit: unit.as_ref().map(super::units::Unit::from_expr),
                doc: None,
                origin: Origin { file, span: name.span },
            };
            let r = self.interval(file, range, var.unit, "a noise range");
            out.push(ParamVar { var, range: r.unwrap_or(Range::point(Bounds::point(0.0))) });
        }
        out
    }

    /// A trigger as written, with the exact value of `trigger every D` when it has one.
    pub(super) fn trigger_syntax(&mut self, file: FileId, t: &ast::Trigger) -> Option<(TriggerSyntax, Option<Exact>)> {
        Some(match &t.kind {
            TriggerKind::Once => (TriggerSyntax::Once, None),
            TriggerKind::OnUpdate => (TriggerSyntax::OnUpdate, None),
            TriggerKind::Every(e) => {
                let v = self.time_value(file, e, "the trigger interval")?;
                (TriggerSyntax::EverySeconds(v.bounds), v.exact)
            }
        })
    }

    /// Checks one set of assignments (a single planner, or one mode): each target an
    /// input or a discrete state (`der x = 0`, set at the control step), none twice, every
    /// input assigned, units agreeing.
    fn assignments(
        &mut self,
        file: FileId,
        system: usize,
        assigns: &[&ast::Assign],
        scope: &Scope,
        owner_span: Span,
        owner: &str,
    ) -> (Vec<Assignment>, Vec<Reset>) {
        let mut out: Vec<Assignment> = Vec::new();
        let mut resets: Vec<Reset> = Vec::new();
        let mut seen: HashMap<Target, Span> = HashMap::new();
        for a in assigns {
            let lowered = self.lower(&a.value, scope);
            let sys = &self.model.systems[system];
            let input = sys.inputs.iter().position(|v| v.var.name == a.target.text);
            let state = sys.states.iter().position(|v| v.name == a.target.text);
            let discrete = state.filter(|s| {
                sys.flow
                    .get(*s)
                    .and_then(|f| f.as_ref())
                    .and_then(Expr::as_const)
                    .is_some_and(|b| b == Bounds::point(0.0))
            });
            let target = match (input, discrete) {
                (Some(i), _) => Target::Input(i),
                (None, Some(s)) => Target::State(s),
                (None, None) => {
                    let inputs: Vec<String> = sys.inputs.iter().map(|v| v.var.name.clone()).collect();
                    let mut d = Diagnostic::error(
                        Code::AssignNonInput,
                        format!("`{}` is not an input of `{}`", a.target.text, sys.name),
                    )
                    .at(
                        file,
                        a.target.span,
                        if state.is_some() {
                            "a state that the plant changes: only its `der` does"
                        } else {
                            "not an input"
                        },
                    );
                    if state.is_some() {
                        d = d.note("a planner may set a discrete state, one whose derivative is 0 (`der x = 0`)");
                    }
                    if let Some(c) = crate::diag::did_you_mean(&a.target.text, inputs.iter().map(String::as_str)) {
                        d = d.hint(format!("did you mean `{c}`?"));
                    } else if !inputs.is_empty() {
                        d = d.hint(format!("the inputs are: {}", inputs.join(", ")));
                    }
                    self.push(d);
                    continue;
                }
            };
            let (kind, verb, unit) = match target {
                Target::Input(i) => ("input", "assigned", sys.inputs[i].var.unit),
                Target::State(s) => ("state", "set", sys.states[s].unit),
            };
            if let Some(prev) = seen.get(&target) {
                self.push(
                    Diagnostic::error(Code::DuplicateAssign, format!("{kind} `{}` is {verb} twice", a.target.text))
                        .at(file, a.span, format!("{verb} again here"))
                        .also(file, *prev, format!("first {verb} here")),
                );
                continue;
            }
            seen.insert(target, a.span);
            let Some((value, dim)) = lowered else {
                continue;
            };
            if let Some(u) = unit
                && !dim.fits(Dim::Known(u))
            {
                self.unit_mismatch(file, a.value.span, dim, Dim::Known(u), &format!("{kind} `{}`", a.target.text));
                continue;
            }
            match target {
                Target::Input(input) => out.push(Assignment { input, value }),
                Target::State(state) => resets.push(Reset { state, value }),
            }
        }
        let sys = &self.model.systems[system];
        let missing: Vec<String> = (0..sys.inputs.len())
            .filter(|i| !seen.contains_key(&Target::Input(*i)))
            .map(|i| sys.inputs[i].var.name.clone())
            .collect();
        if !missing.is_empty() {
            let list = missing.iter().map(|m| format!("`{m}`")).collect::<Vec<_>>().join(", ");
            self.push(
                Diagnostic::error(Code::InputNotAssigned, format!("{owner} does not assign input {list}"))
                    .at(file, owner_span, "every input must be assigned here")
                    .hint(format!("add `{} = ...`", missing[0])),
            );
        }
        out.sort_by_key(|a| a.input);
        resets.sort_by_key(|r| r.state);
        (out, resets)
    }

    fn hierarchical(
        &mut self,
        file: FileId,
        system: usize,
        b: &ast::Behavior,
        modes: &[&ast::Mode],
        scope: &Scope,
    ) -> Option<Control> {
        // The behavior source: a network, or the expert's `rule`.
        let mut rule_scope = scope.clone();
        let source = match &b.source {
            Some(ast::BehaviorCall { head: ast::CallHead::Switch { nets, index, span: sw_span }, args, span }) => {
                self.network_switch(file, nets, index, args, *span, *sw_span, scope)
            }
            Some(ast::BehaviorCall { head: ast::CallHead::Name(name), args, span }) => {
                let span = *span;
                let lowered: Vec<Option<(super::model::Expr, Dim)>> =
                    args.iter().map(|a| self.lower(a, scope)).collect();
                let args: Option<Vec<_>> = lowered.into_iter().map(|l| l.map(|x| x.0)).collect();
                match self.globals.get(&name.text).copied() {
                    Some(Global::Network(net)) => {
                        let info = &self.model.networks[net];
                        let (inputs, decl) = (info.inputs, info.origin);
                        if args.as_ref().is_some_and(|a| a.len() != inputs) {
                            self.push(
                                Diagnostic::error(
                                    Code::NetworkArity,
                                    format!(
                                        "network `{}` takes {inputs} input(s) but is given {}",
                                        name.text,
                                        args.as_ref().map_or(0, Vec::len)
                                    ),
                                )
                                .at(file, span, "behavior network call")
                                .also(
                                    decl.file,
                                    decl.span,
                                    format!("its file declares {inputs} input(s)"),
                                ),
                            );
                            return None;
                        }
                        let args = args?;
                        rule_scope.behavior = Some((name.text.clone(), net, args.clone()));
                        Some(BehaviorSource::Network { net, args })
                    }
                    _ if name.text == "rule" => Some(BehaviorSource::Rule { features: args? }),
                    Some(g) => {
                        self.push(
                            Diagnostic::error(
                                Code::WrongKind,
                                format!("`{}` is {}, not a network", name.text, g.kind()),
                            )
                            .at(
                                file,
                                name.span,
                                "expected a network, or `rule` for an expert",
                            ),
                        );
                        None
                    }
                    None => {
                        let mut nets = self.global_names(|g| matches!(g, Global::Network(_)));
                        nets.push("rule".to_string());
                        let refs: Vec<&str> = nets.iter().map(String::as_str).collect();
                        self.unknown(file, name.span, &name.text, "network", &refs);
                        None
                    }
                }
            }
            None => Some(BehaviorSource::Rule { features: Vec::new() }),
        };
        // Modes, in the order the behavior layer names them.
        let named: Vec<&ast::Name> = match &b.select {
            ModeSelect::Rules(rules) => rules.iter().map(|r| &r.mode).collect(),
            ModeSelect::Argmax(names) => names.iter().collect(),
        };
        let mut order: Vec<String> = Vec::new();
        for n in &named {
            if !order.contains(&n.text) {
                order.push(n.text.clone());
            }
        }
        let mut blocks: HashMap<&str, &ast::Mode> = HashMap::new();
        let mut complete = true;
        for m in modes {
            if let Some(prev) = blocks.get(m.name.text.as_str()) {
                self.push(
                    Diagnostic::error(Code::DuplicateName, format!("mode `{}` has two blocks", m.name.text))
                        .at(file, m.name.span, "second block")
                        .also(file, prev.name.span, "first block"),
                );
                complete = false;
                continue;
            }
            blocks.insert(&m.name.text, m);
            if !order.contains(&m.name.text) {
                self.push(
                    Diagnostic::error(Code::ModeWithoutRule, format!("no rule selects mode `{}`", m.name.text))
                        .at(file, m.name.span, "never selected")
                        .also(
                            file,
                            Span::new(b.span.start, b.span.start + "behavior".len()),
                            format!("the behavior layer selects {}", order.join(", ")),
                        )
                        .hint(format!("add a rule `{} if ...`, or remove the block", m.name.text)),
                );
                complete = false;
            }
        }
        for n in &named {
            if !blocks.contains_key(n.text.as_str()) {
                let mut d = Diagnostic::error(Code::ModeWithoutBlock, format!("mode `{}` has no `mode` block", n.text))
                    .at(file, n.span, "selected here");
                let have: Vec<&str> = blocks.keys().copied().collect();
                if let Some(c) = crate::diag::did_you_mean(&n.text, have) {
                    d = d.hint(format!("did you mean `{c}`?"));
                } else {
                    d = d.hint(format!("add `mode {} {{ ... }}`", n.text));
                }
                self.push(d);
                complete = false;
            }
        }
        let selection = match &b.select {
            ModeSelect::Rules(_) if matches!(source, Some(BehaviorSource::Switch { .. })) => {
                self.push(
                    Diagnostic::error(Code::PlannerShape, "a list of behavior networks needs `argmax`")
                        .at(file, b.span, "rules cannot name the chosen network's outputs")
                        .hint("write `behavior [n0, n1][index](args) argmax { m0, m1, ... }`"),
                );
                complete = false;
                Selection::Argmax
            }
            ModeSelect::Rules(rules) => {
                let mut out = Vec::new();
                for (k, r) in rules.iter().enumerate() {
                    let last = k + 1 == rules.len();
                    match (&r.condition, last) {
                        (None, false) => {
                            self.push(
                                Diagnostic::error(Code::RuleOrder, "`otherwise` must be the last rule")
                                    .at(file, r.span, "rules after it could never be chosen")
                                    .hint("move it to the end"),
                            );
                            complete = false;
                        }
                        (Some(_), true) => {
                            self.push(
                                Diagnostic::error(Code::RuleOrder, "the last rule must be `otherwise`")
                                    .at(file, r.span, "no rule for states that match none of the conditions")
                                    .hint(format!("end with `MODE otherwise`, e.g. `{} otherwise`", r.mode.text)),
                            );
                            complete = false;
                        }
                        _ => {}
                    }
                    let condition = match &r.condition {
                        Some(c) => match self.condition(c, &rule_scope) {
                            Some(c) => Some(c),
                            None => {
                                complete = false;
                                None
                            }
                        },
                        None => None,
                    };
                    let mode = order.iter().position(|m| *m == r.mode.text).unwrap_or(0);
                    out.push(RuleDef { mode, condition });
                }
                Selection::Rules { rules: out }
            }
            ModeSelect::Argmax(names) => {
                let net = match &source {
                    Some(BehaviorSource::Network { net, .. }) => Some(*net),
                    Some(BehaviorSource::Switch { nets, .. }) => nets.first().copied(),
                    _ => None,
                };
                if let Some(net) = net {
                    let outputs = self.model.networks[net].outputs;
                    if outputs != names.len() || order.len() != names.len() {
                        self.push(
                            Diagnostic::error(
                                Code::ArgmaxCount,
                                format!(
                                    "`argmax` names {} mode(s) but the network has {outputs} output(s)",
                                    names.len()
                                ),
                            )
                            .at(
                                file,
                                b.span,
                                "one distinct mode per output, in output order",
                            ),
                        );
                        complete = false;
                    }
                } else if source.is_none() {
                    complete = false; // the source's own error says why
                } else {
                    self.push(Diagnostic::error(Code::ArgmaxCount, "`argmax` needs a behavior network").at(
                        file,
                        b.span,
                        "no network to take the argmax of",
                    ));
                    complete = false;
                }
                Selection::Argmax
            }
        };
        let mut mode_defs = Vec::new();
        for name in &order {
            let Some(m) = blocks.get(name.as_str()) else {
                continue;
            };
            let refs: Vec<&ast::Assign> = m.assigns.iter().collect();
            let (assign, reset) = self.assignments(file, system, &refs, scope, m.name.span, &format!("mode `{name}`"));
            mode_defs.push(ModeDef { name: name.clone(), assign, reset });
        }
        let source = source?;
        complete.then_some(Control::Hierarchical { behavior: source, selection, modes: mode_defs })
    }

    /// `[n0, n1, ...][index](args)`: networks of one shape, chosen by an expression over
    /// the states (no network calls inside it).
    #[allow(clippy::too_many_arguments)]
    fn network_switch(
        &mut self,
        file: FileId,
        names: &[ast::Name],
        index: &ast::Expr,
        args: &[ast::Expr],
        span: Span,
        switch_span: Span,
        scope: &Scope,
    ) -> Option<BehaviorSource> {
        let lowered: Vec<Option<(super::model::Expr, Dim)>> = args.iter().map(|a| self.lower(a, scope)).collect();
        let index_scope = Scope { networks: false, conditionals: false, what: "a network index", ..scope.clone() };
        let index = self.lower(index, &index_scope).map(|x| x.0);
        let mut nets = Vec::new();
        let mut ok = true;
        for n in names {
            match self.resolve(file, n, "a network", |g| match g {
                Global::Network(i) => Some(*i),
                _ => None,
            }) {
                Some(net) => nets.push(net),
                None => ok = false,
            }
        }
        let args: Option<Vec<_>> = lowered.into_iter().map(|l| l.map(|x| x.0)).collect();
        if !ok {
            return None;
        }
        let first = &self.model.networks[nets[0]];
        let (inputs, outputs, decl) = (first.inputs, first.outputs, first.origin);
        for (net, n) in nets.iter().zip(names) {
            let info = &self.model.networks[*net];
            if info.ok && (info.inputs != args.as_ref().map_or(inputs, Vec::len) || info.outputs != outputs) {
                self.push(
                    Diagnostic::error(
                        Code::NetworkArity,
                        format!(
                            "network `{}` has {} input(s) and {} output(s); the list needs {} and {outputs}",
                            n.text,
                            info.inputs,
                            info.outputs,
                            args.as_ref().map_or(inputs, Vec::len)
                        ),
                    )
                    .at(file, n.span, "different shape")
                    .also(
                        decl.file,
                        decl.span,
                        format!("`{}` has {inputs} input(s), {outputs} output(s)", names[0].text),
                    )
                    .hint("every network of the list is called with the same arguments and has the same outputs"),
                );
                ok = false;
            }
        }
        if args.as_ref().is_some_and(|a| a.len() != inputs) && ok {
            self.push(
                Diagnostic::error(
                    Code::NetworkArity,
                    format!("the networks take {inputs} input(s) but are given {}", args.as_ref().map_or(0, Vec::len)),
                )
                .at(file, span, "behavior network call")
                .also(file, switch_span, "the networks"),
            );
            ok = false;
        }
        let (args, index) = (args?, index?);
        ok.then_some(BehaviorSource::Switch { nets, index, args })
    }

    /// Lowers a mode condition; comparisons must agree in units.
    pub(super) fn condition(&mut self, c: &ast::Condition, scope: &Scope) -> Option<Cond> {
        match c {
            ast::Condition::Not(inner, _) => Some(Cond::Not { arg: Box::new(self.condition(inner, scope)?) }),
            ast::Condition::And(parts, _) | ast::Condition::Or(parts, _) => {
                let args: Vec<Option<Cond>> = parts.iter().map(|p| self.condition(p, scope)).collect();
                let args: Vec<Cond> = args.into_iter().collect::<Option<_>>()?;
                Some(if matches!(c, ast::Condition::And(..)) { Cond::And { args } } else { Cond::Or { args } })
            }
            ast::Condition::Cmp(cmp) => {
                let operands: Vec<Option<(super::model::Expr, Dim)>> =
                    cmp.operands.iter().map(|e| self.lower(e, scope)).collect();
                let operands: Vec<(super::model::Expr, Dim)> = operands.into_iter().collect::<Option<_>>()?;
                let mut parts = Vec::new();
                for (k, (op, _)) in cmp.ops.iter().enumerate() {
                    let (l, r) = (&operands[k], &operands[k + 1]);
                    if let Err((a, b)) = l.1.join(r.1) {
                        self.push(
                            Diagnostic::error(Code::UnitMismatch, format!("comparison of `{a}` with `{b}`"))
                                .at(scope.file, cmp.operands[k + 1].span, format!("this has unit `{b}`"))
                                .also(scope.file, cmp.operands[k].span, format!("this has unit `{a}`")),
                        );
                        return None;
                    }
                    parts.push(Cond::Cmp { lhs: l.0.clone(), cmp: cmp_of(*op), rhs: r.0.clone() });
                }
                Some(if parts.len() == 1 { parts.pop()? } else { Cond::And { args: parts } })
            }
        }
    }
}

/// What a planner's assignment sets: an input, or a discrete state (a reset).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum Target {
    Input(usize),
    State(usize),
}

pub(super) fn cmp_of(op: ast::CmpOp) -> Cmp {
    match op {
        ast::CmpOp::Le => Cmp::Le,
        ast::CmpOp::Lt => Cmp::Lt,
        ast::CmpOp::Ge => Cmp::Ge,
        ast::CmpOp::Gt => Cmp::Gt,
        ast::CmpOp::Eq => Cmp::Eq,
    }
}
