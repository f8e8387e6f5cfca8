//! Expressions: names resolved, units inferred, constants folded (outward).

use super::Checker;
use super::bounds;
use super::exact::{Exact, Value};
use super::model::{BinOp, Bounds, Expr, Func, IfArm};
use super::names::{ConstState, Global};
use super::units::{Dim, Unit};
use crate::diag::{Code, Diagnostic, FileId, Span, did_you_mean};
use crate::syntax::{self as ast, ExprKind};

/// What an expression may refer to, and what it is called in messages.
#[derive(Clone)]
pub(super) struct Scope {
    pub file: FileId,
    pub system: Option<usize>,
    pub states: bool,
    pub inputs: bool,
    pub params: bool,
    pub networks: bool,
    /// The behavior network's name in mode rules, with its call (net index, lowered args).
    pub behavior: Option<(String, usize, Vec<Expr>)>,
    /// Parameters stand for their whole range (sets: the coefficient is an interval).
    pub param_ranges: bool,
    /// The system's disturbances may be read (derivatives only).
    pub disturbances: bool,
    /// The planner's noise names and units (planner expressions only).
    pub noises: Vec<(String, Option<Unit>)>,
    /// `a constant`, `a derivative`, `the planner`, `a set`, ...
    pub what: &'static str,
    /// Code for names that are not allowed here.
    pub not_allowed: Code,
    /// `if ... then ... else ...` is allowed (planners; a plant's dynamics must stay smooth
    /// for the validated integrator).
    pub conditionals: bool,
}

impl Scope {
    /// Expressions over a system's states and parameters (not its inputs, no networks);
    /// callers widen it with struct update syntax.
    pub fn system(file: FileId, system: usize, what: &'static str, not_allowed: Code) -> Scope {
        Scope {
            file,
            system: Some(system),
            states: true,
            inputs: false,
            params: true,
            networks: false,
            behavior: None,
            param_ranges: false,
            disturbances: false,
            noises: Vec::new(),
            what,
            not_allowed,
            conditionals: false,
        }
    }

    pub fn constant(file: FileId, what: &'static str) -> Scope {
        Scope {
            file,
            system: None,
            states: false,
            inputs: false,
            params: false,
            networks: false,
            behavior: None,
            param_ranges: false,
            disturbances: false,
            noises: Vec::new(),
            what,
            not_allowed: Code::NonConstant,
            conditionals: false,
        }
    }
}

/// A name found in a system.
enum SysVar {
    State(usize),
    Input(usize),
    Param(usize),
    Disturbance(usize),
}

impl Checker<'_> {
    /// Lowers a constant expression to its interval and unit.
    pub(super) fn const_expr(&mut self, file: FileId, e: &ast::Expr, what: &'static str) -> Option<(Bounds, Dim)> {
        let (ir, dim) = self.lower(e, &Scope::constant(file, what))?;
        match ir.as_const() {
            Some(b) => Some((b, dim)),
            None => {
                self.push(Diagnostic::error(Code::NonConstant, format!("{what} must be a constant")).at(
                    file,
                    e.span,
                    "depends on something that is not constant",
                ));
                None
            }
        }
    }

    /// Lowers a constant expression to its value (its interval, and its exact value when
    /// it has one) and unit.
    pub(super) fn constant(&mut self, file: FileId, e: &ast::Expr, what: &'static str) -> Option<(Value, Dim)> {
        let (b, dim) = self.const_expr(file, e, what)?;
        Some((Value::new(b, self.exact(e, None)), dim))
    }

    /// The exact value of an expression that lowered to a constant, when it has one:
    /// decimals, constants, `+ - * /`, whole powers, `abs`, `min`, `max` and `clamp` of
    /// exact values; nothing else (`sin`, `sqrt`, ...) is exact. Names of `system`'s
    /// states, inputs and parameters shadow constants, as in [`Checker::lower`]. Reports
    /// nothing: the expression has been lowered (and any problem reported) already.
    pub(super) fn exact(&self, e: &ast::Expr, system: Option<usize>) -> Option<Exact> {
        match &e.kind {
            ExprKind::Num(q) => Exact::decimal(&q.text),
            ExprKind::Var(name) => {
                if self.sys_var(system, &name.text).is_some() {
                    return None;
                }
                self.const_exact(&name.text)
            }
            ExprKind::Neg(a) => Some(self.exact(a, system)?.neg()),
            ExprKind::Bin(op, a, b) => {
                let x = self.exact(a, system)?;
                if *op == ast::BinOp::Pow {
                    // Exponents are constants (lowered in a constant scope).
                    let k = self.exact(b, None)?.integer().filter(|k| k.abs() <= 64)?;
                    return x.powi(i32::try_from(k).ok()?);
                }
                let y = self.exact(b, system)?;
                match op {
                    ast::BinOp::Add => x.add(&y),
                    ast::BinOp::Sub => x.sub(&y),
                    ast::BinOp::Mul => x.mul(&y),
                    _ => x.div(&y),
                }
            }
            ExprKind::Call(f, args) => {
                let func = Func::from_name(&f.text)?;
                let (min, max) = func.arity();
                if args.len() < min || args.len() > max {
                    return None;
                }
                let v: Vec<Exact> = args.iter().map(|a| self.exact(a, system)).collect::<Option<_>>()?;
                match (func, v.as_slice()) {
                    (Func::Abs, [x]) => Some(x.abs()),
                    (Func::Min, _) => v.iter().min().cloned(),
                    (Func::Max, _) => v.iter().max().cloned(),
                    (Func::Clamp, [x, lo, hi]) => Some(x.clamp_to(lo, hi)),
                    _ => None,
                }
            }
            ExprKind::Index(..) | ExprKind::If(..) => None,
        }
    }

    /// A constant time in seconds (`every 0.5 s`, `horizon 12 s`); a number without unit
    /// is taken as seconds.
    pub(super) fn time_value(&mut self, file: FileId, e: &ast::Expr, what: &'static str) -> Option<Value> {
        let (v, dim) = self.constant(file, e, what)?;
        let b = v.bounds;
        if !dim.fits(Dim::Known(Unit::SECOND)) {
            self.unit_mismatch(file, e.span, dim, Dim::Known(Unit::SECOND), what);
            return None;
        }
        if b.lo <= 0.0 {
            self.push(
                Diagnostic::error(Code::BadTime, format!("{what} must be positive"))
                    .at(file, e.span, "not positive")
                    .hint("give a positive time, e.g. `0.5 s`"),
            );
            return None;
        }
        Some(v)
    }

    /// A constant whole number (`samples 100000`, `degree 3`) within `[min, max]`.
    pub(super) fn whole_number(
        &mut self,
        file: FileId,
        e: &ast::Expr,
        what: &'static str,
        min: u64,
        max: u64,
    ) -> Option<u64> {
        let (b, dim) = self.const_expr(file, e, what)?;
        if !dim.fits(Dim::Known(Unit::NONE)) {
            self.unit_mismatch(file, e.span, dim, Dim::Known(Unit::NONE), what);
            return None;
        }
        let v = b.lo;
        let whole = b.is_point() && v.fract() == 0.0;
        if !(whole && v >= min as f64 && v <= max as f64) {
            self.push(
                Diagnostic::error(Code::BadOption, format!("{what} must be a whole number from {min} to {max}")).at(
                    file,
                    e.span,
                    if whole { "out of range" } else { "not a whole number" },
                ),
            );
            return None;
        }
        Some(v as u64)
    }

    pub(super) fn unit_mismatch(&mut self, file: FileId, span: Span, got: Dim, want: Dim, context: &str) {
        let show = |d: Dim| match d {
            Dim::Known(u) if u != Unit::NONE => format!("`{u}`"),
            _ => "no unit".to_string(),
        };
        let label = match got {
            Dim::Known(u) if u != Unit::NONE => format!("this has unit `{u}`"),
            _ => "this has no unit".to_string(),
        };
        self.push(
            Diagnostic::error(
                Code::UnitMismatch,
                format!("unit mismatch: {} where {context} needs {}", show(got), show(want)),
            )
            .at(file, span, label)
            .hint("check the formula, or the units declared on the states, inputs and constants"),
        );
    }

    /// Lowers an expression in `scope`. Reports every problem in it; `None` if any.
    pub(super) fn lower(&mut self, e: &ast::Expr, scope: &Scope) -> Option<(Expr, Dim)> {
        let file = scope.file;
        match &e.kind {
            ExprKind::Num(q) => {
                if !q.value.is_finite() {
                    return None;
                }
                let dim = q.unit.as_ref().map_or(Dim::Free, |u| Dim::Known(Unit::from_expr(u)));
                Some((Expr::constant(bounds::decimal(&q.text, q.value)), dim))
            }
            ExprKind::Var(name) => self.lower_name(name, scope),
            ExprKind::Neg(a) => {
                let (a, d) = self.lower(a, scope)?;
                Some((fold(Expr::Neg { arg: Box::new(a) }), d))
            }
            ExprKind::Bin(op, a, b) => {
                let la = self.lower(a, scope);
                let lb = if *op == ast::BinOp::Pow { None } else { self.lower(b, scope) };
                if *op == ast::BinOp::Pow {
                    let (base, d) = la?;
                    let k = self.exponent(b, scope)?;
                    let dim = match d {
                        Dim::Known(u) => Dim::Known(u.pow(k)),
                        Dim::Free => Dim::Free,
                    };
                    return self.folded(Expr::Pow { base: Box::new(base), exp: k }, dim, e.span, file);
                }
                let ((a_ir, da), (b_ir, db)) = (la?, lb?);
                let (kind, dim) = match op {
                    ast::BinOp::Add | ast::BinOp::Sub => {
                        let dim = match da.join(db) {
                            Ok(d) => d,
                            Err((x, y)) => {
                                self.push(
                                    Diagnostic::error(
                                        Code::UnitMismatch,
                                        format!("unit mismatch: `{x}` {} `{y}`", op.symbol()),
                                    )
                                    .at(file, b.span, format!("this has unit `{y}`"))
                                    .also(file, a.span, format!("this has unit `{x}`"))
                                    .hint("both sides of `+` and `-` need the same unit"),
                                );
                                return None;
                            }
                        };
                        (if *op == ast::BinOp::Add { BinOp::Add } else { BinOp::Sub }, dim)
                    }
                    ast::BinOp::Mul => (BinOp::Mul, da * db),
                    _ => (BinOp::Div, da / db),
                };
                self.folded(Expr::Bin { kind, lhs: Box::new(a_ir), rhs: Box::new(b_ir) }, dim, e.span, file)
            }
            ExprKind::Call(f, args) => self.lower_call(e, f, args, scope, None),
            ExprKind::If(arms, otherwise) => self.lower_if(e.span, arms, otherwise, scope),
            ExprKind::Index(target, index) => {
                let idx = self.const_expr(file, index, "an output index");
                match &target.kind {
                    ExprKind::Call(f, args) if self.is_network(&f.text) => {
                        let idx = self.output_index(file, index.span, idx?)?;
                        self.lower_call(target, f, args, scope, Some((idx, index.span)))
                    }
                    ExprKind::Var(n) if scope.behavior.as_ref().is_some_and(|b| b.0 == n.text) => {
                        let idx = self.output_index(file, index.span, idx?)?;
                        self.behavior_output(n, scope, Some((idx, index.span)))
                    }
                    _ => {
                        self.push(
                            Diagnostic::error(Code::NetworkOutput, "only a network call can be indexed")
                                .at(file, e.span, "not a network call")
                                .hint("`net(x, y)[1]` picks output 1 (counting from 0) of a multi-output network"),
                        );
                        None
                    }
                }
            }
        }
    }

    /// A conditional expression: every condition checked, every branch lowered, the
    /// branches' units agreeing.
    fn lower_if(
        &mut self,
        span: Span,
        arms: &[(ast::Condition, ast::Expr)],
        otherwise: &ast::Expr,
        scope: &Scope,
    ) -> Option<(Expr, Dim)> {
        if !scope.conditionals {
            self.push(
                Diagnostic::error(Code::ConditionalNotAllowed, format!("a conditional expression in {}", scope.what))
                    .at(scope.file, span, "`if` is allowed in planners only")
                    .note("the validated integrator needs smooth dynamics; a planner's output is held for a period")
                    .hint("compute the value in the planner and pass it to the plant as an input"),
            );
            return None;
        }
        let mut out = Vec::new();
        let lowered = self.lower(otherwise, scope);
        let mut ok = lowered.is_some();
        let (last, mut dim) = lowered.unwrap_or((Expr::constant(Bounds::point(0.0)), Dim::Free));
        let mut dim_span = otherwise.span;
        for (c, v) in arms {
            let cond = self.condition(c, scope);
            let value = self.lower(v, scope);
            let (Some(cond), Some((value, d))) = (cond, value) else {
                ok = false;
                continue;
            };
            match dim.join(d) {
                Ok(j) => dim = j,
                Err((a, b)) => {
                    self.push(
                        Diagnostic::error(Code::UnitMismatch, format!("the branches have units `{b}` and `{a}`"))
                            .at(scope.file, v.span, format!("this has unit `{b}`"))
                            .also(scope.file, dim_span, format!("this has unit `{a}`"))
                            .hint("every branch of a conditional needs the same unit"),
                    );
                    ok = false;
                }
            }
            dim_span = v.span;
            out.push(IfArm { cond, value });
        }
        ok.then(|| (Expr::If { arms: out, otherwise: Box::new(last) }, dim))
    }

    fn output_index(&mut self, file: FileId, span: Span, b: (Bounds, Dim)) -> Option<usize> {
        let v = b.0.lo;
        if b.0.is_point() && v.fract() == 0.0 && (0.0..1e9).contains(&v) {
            Some(v as usize)
        } else {
            self.push(Diagnostic::error(Code::NetworkOutput, "an output index is a whole number from 0").at(
                file,
                span,
                "not an output index",
            ));
            None
        }
    }

    fn exponent(&mut self, e: &ast::Expr, scope: &Scope) -> Option<i32> {
        let (b, _) = self.const_expr(scope.file, e, "an exponent")?;
        if b.is_point() && b.lo.fract() == 0.0 && b.lo.abs() <= 64.0 {
            Some(b.lo as i32)
        } else {
            self.push(
                Diagnostic::error(Code::BadExponent, "an exponent must be a whole number from -64 to 64")
                    .at(scope.file, e.span, "not a whole number")
                    .hint("use `sqrt(x)` for a square root"),
            );
            None
        }
    }

    /// Folds a node whose operands are constants, reporting undefined constants.
    fn folded(&mut self, e: Expr, dim: Dim, span: Span, file: FileId) -> Option<(Expr, Dim)> {
        let was_foldable = foldable(&e);
        let e = fold(e);
        if was_foldable && e.as_const().is_none() {
            let why = match &e {
                Expr::Bin { kind: BinOp::Div, .. } => "a division by a value that may be 0 (or an overflow)",
                Expr::Pow { exp, .. } if *exp < 0 => "a negative power of a value that may be 0 (or an overflow)",
                Expr::Call { func: Func::Sqrt, .. } => "a square root of a value that may be negative",
                _ => "the value overflows",
            };
            self.push(
                Diagnostic::error(Code::ConstUndefined, "this constant expression is undefined or too large")
                    .at(file, span, why),
            );
            return None;
        }
        Some((e, dim))
    }

    fn is_network(&self, name: &str) -> bool {
        matches!(self.globals.get(name), Some(Global::Network(_)))
    }

    fn sys_var(&self, system: Option<usize>, name: &str) -> Option<SysVar> {
        let sys = self.model.systems.get(system?)?;
        if let Some(i) = sys.states.iter().position(|v| v.name == name) {
            return Some(SysVar::State(i));
        }
        if let Some(i) = sys.inputs.iter().position(|v| v.var.name == name) {
            return Some(SysVar::Input(i));
        }
        if let Some(i) = sys.params.iter().position(|v| v.var.name == name) {
            return Some(SysVar::Param(i));
        }
        sys.disturbances.iter().position(|v| v.var.name == name).map(SysVar::Disturbance)
    }

    fn var_unit(&self, system: Option<usize>, v: &SysVar) -> Dim {
        let Some(sys) = system.and_then(|s| self.model.systems.get(s)) else {
            return Dim::Free;
        };
        let unit = match v {
            SysVar::State(i) => sys.states.get(*i).and_then(|v| v.unit),
            SysVar::Input(i) => sys.inputs.get(*i).and_then(|v| v.var.unit),
            SysVar::Param(i) => sys.params.get(*i).and_then(|v| v.var.unit),
            SysVar::Disturbance(i) => sys.disturbances.get(*i).and_then(|v| v.var.unit),
        };
        unit.map_or(Dim::Free, Dim::Known)
    }

    fn lower_name(&mut self, name: &ast::Name, scope: &Scope) -> Option<(Expr, Dim)> {
        let file = scope.file;
        if let Some(v) = self.sys_var(scope.system, &name.text) {
            let dim = self.var_unit(scope.system, &v);
            let (allowed, kind, ir) = match v {
                SysVar::State(i) => (scope.states, "a state", Expr::State { index: i }),
                SysVar::Input(i) => (scope.inputs, "an input", Expr::Input { index: i }),
                SysVar::Param(i) => (scope.params, "a parameter", Expr::Param { index: i }),
                SysVar::Disturbance(i) => (scope.disturbances, "a disturbance", Expr::Disturbance { index: i }),
            };
            if !allowed && kind == "a disturbance" && scope.not_allowed == Code::WrongKind {
                self.push(
                    Diagnostic::error(
                        Code::UncertaintyOutOfPlace,
                        format!("`{}` is a disturbance: only the plant's `der` equations can read it", name.text),
                    )
                    .at(file, name.span, format!("a disturbance used in {}", scope.what))
                    .hint(if scope.what == "the planner" {
                        "a disturbance acts on the plant and is not measured; for a measurement error declare \
                         `noise NAME in [lo, hi]` in the planner"
                    } else {
                        "a disturbance varies in time; for an uncertain constant declare a `param`"
                    }),
                );
                return None;
            }
            if !allowed {
                let why = match kind {
                    "an input" if scope.what == "the planner" => {
                        "the planner assigns inputs; it cannot read them".to_string()
                    }
                    _ => format!("{} cannot depend on {kind}", scope.what),
                };
                self.push(Diagnostic::error(scope.not_allowed, format!("`{}` is {kind}: {why}", name.text)).at(
                    file,
                    name.span,
                    format!("{kind} used in {}", scope.what),
                ));
                return None;
            }
            if let SysVar::Param(i) = v
                && scope.param_ranges
            {
                let range = self.model.systems.get(scope.system?)?.params.get(i)?.range;
                return Some((Expr::constant(range.outer()), dim));
            }
            return Some((ir, dim));
        }
        if let Some(i) = scope.noises.iter().position(|(n, _)| *n == name.text) {
            let dim = scope.noises[i].1.map_or(Dim::Free, Dim::Known);
            return Some((Expr::Noise { index: i }, dim));
        }
        if let Some((_, _, _)) = scope.behavior.as_ref().filter(|b| b.0 == name.text) {
            return self.behavior_output(name, scope, None);
        }
        match self.globals.get(&name.text).copied() {
            Some(Global::Const { .. }) => {
                if let Some(ConstState::InProgress) = self.consts.get(&name.text) {
                    self.const_cycle(file, name.span, &name.text);
                    return None;
                }
                let (b, dim) = self.const_value(&name.text)?;
                Some((Expr::constant(b), dim))
            }
            Some(Global::Network(_)) => {
                self.push(
                    Diagnostic::error(
                        Code::WrongKind,
                        format!("network `{}` must be called with its inputs", name.text),
                    )
                    .at(file, name.span, "a network, not a value")
                    .hint(format!("write `{}(x1, x2, ...)`", name.text)),
                );
                None
            }
            Some(g) => {
                self.push(
                    Diagnostic::error(Code::WrongKind, format!("`{}` is {}, not a value", name.text, g.kind())).at(
                        file,
                        name.span,
                        "not a value",
                    ),
                );
                None
            }
            None if scope.system.is_none() && scope.not_allowed == Code::NonConstant => {
                if let Some((kind, system)) = self.system_var_anywhere(&name.text) {
                    self.push(
                        Diagnostic::error(
                            Code::NonConstant,
                            format!("`{}` is {kind} of `{system}`: {} must be a constant", name.text, scope.what),
                        )
                        .at(file, name.span, "not a constant")
                        .hint("write a number with its unit, or a `const` item"),
                    );
                    return None;
                }
                let refs: Vec<String> = self.global_names(|g| matches!(g, Global::Const { .. }));
                let refs: Vec<&str> = refs.iter().map(String::as_str).collect();
                self.unknown(file, name.span, &name.text, "name", &refs);
                None
            }
            None if scope.system.is_some() && self.noise_anywhere(&name.text).is_some() => {
                let planner = self.noise_anywhere(&name.text).unwrap_or_default();
                self.push(
                    Diagnostic::error(
                        Code::UncertaintyOutOfPlace,
                        format!("`{}` is a noise of planner `{planner}`: only that planner can read it", name.text),
                    )
                    .at(file, name.span, format!("a planner's noise used in {}", scope.what))
                    .hint(
                        "noise is a measurement error of the planner; for uncertainty acting on the plant declare \
                         `disturbance NAME in [lo, hi]` (varying in time) or `param NAME in [lo, hi]` (constant) in \
                         the system",
                    ),
                );
                None
            }
            None => {
                let mut candidates: Vec<String> = Vec::new();
                if let Some(sys) = scope.system.and_then(|s| self.model.systems.get(s)) {
                    candidates.extend(sys.states.iter().map(|v| v.name.clone()));
                    candidates.extend(sys.inputs.iter().map(|v| v.var.name.clone()));
                    candidates.extend(sys.params.iter().map(|v| v.var.name.clone()));
                }
                candidates.extend(self.global_names(|g| matches!(g, Global::Const { .. })));
                if let Some(b) = &scope.behavior {
                    candidates.push(b.0.clone());
                }
                let refs: Vec<&str> = candidates.iter().map(String::as_str).collect();
                self.unknown(file, name.span, &name.text, "name", &refs);
                None
            }
        }
    }

    /// The planner (in any file) that declares a noise named `name`.
    fn noise_anywhere(&self, name: &str) -> Option<String> {
        self.loaded.iter().flat_map(|l| &l.module.items).find_map(|item| match item {
            crate::syntax::Item::Planner(p) => p
                .members
                .iter()
                .any(|m| matches!(m, ast::PlannerMember::Noise { name: n, .. } if n.text == name))
                .then(|| p.name.text.clone()),
            _ => None,
        })
    }

    /// Whether `name` is declared in some system (in any file), as what, in which
    /// system: for names used where only constants may stand.
    fn system_var_anywhere(&self, name: &str) -> Option<(&'static str, String)> {
        self.loaded.iter().flat_map(|l| &l.module.items).find_map(|item| match item {
            crate::syntax::Item::System(s) => s.members.iter().find_map(|m| match m {
                ast::SysMember::State { name: n, .. } if n.text == name => Some(("a state", s.name.text.clone())),
                ast::SysMember::Input { name: n, .. } if n.text == name => Some(("an input", s.name.text.clone())),
                ast::SysMember::Param { name: n, .. } if n.text == name => Some(("a parameter", s.name.text.clone())),
                _ => None,
            }),
            _ => None,
        })
    }

    fn behavior_output(
        &mut self,
        name: &ast::Name,
        scope: &Scope,
        index: Option<(usize, Span)>,
    ) -> Option<(Expr, Dim)> {
        let (_, net, args) = scope.behavior.clone()?;
        let output = self.pick_output(scope.file, name, net, index)?;
        Some((Expr::Net { net, args, output }, Dim::Free))
    }

    /// The output a call reads: the index given, or the only one.
    fn pick_output(
        &mut self,
        file: FileId,
        name: &ast::Name,
        net: usize,
        index: Option<(usize, Span)>,
    ) -> Option<usize> {
        let outputs = self.model.networks.get(net).filter(|n| n.ok)?.outputs;
        match index {
            Some((i, span)) if i >= outputs => {
                self.push(
                    Diagnostic::error(
                        Code::NetworkOutput,
                        format!("network `{}` has {outputs} output(s); index {i} is out of range", name.text),
                    )
                    .at(
                        file,
                        span,
                        format!("valid indices are 0 to {}", outputs.saturating_sub(1)),
                    ),
                );
                None
            }
            Some((i, _)) => Some(i),
            None if outputs == 1 => Some(0),
            None => {
                self.push(
                    Diagnostic::error(
                        Code::NetworkOutput,
                        format!("network `{}` has {outputs} outputs; pick one", name.text),
                    )
                    .at(file, name.span, "which output?")
                    .hint(format!(
                        "write `{}(...)[i]` with i from 0 to {}",
                        name.text,
                        outputs - 1
                    )),
                );
                None
            }
        }
    }

    fn lower_call(
        &mut self,
        e: &ast::Expr,
        f: &ast::Name,
        args: &[ast::Expr],
        scope: &Scope,
        index: Option<(usize, Span)>,
    ) -> Option<(Expr, Dim)> {
        let file = scope.file;
        if let Some(func) = Func::from_name(&f.text) {
            return self.lower_builtin(e, f, func, args, scope);
        }
        match self.globals.get(&f.text).copied() {
            Some(Global::Network(net)) => {
                let lowered: Vec<Option<(Expr, Dim)>> = args.iter().map(|a| self.lower(a, scope)).collect();
                if !scope.networks {
                    self.push(
                        Diagnostic::error(scope.not_allowed, format!("{} cannot call a network", scope.what))
                            .at(file, e.span, "network call")
                            .hint("networks are called in planners; plants and sets use states directly"),
                    );
                    return None;
                }
                let info = self.model.networks.get(net).filter(|n| n.ok)?;
                let (inputs, decl) = (info.inputs, info.origin);
                if args.len() != inputs {
                    self.push(
                        Diagnostic::error(
                            Code::NetworkArity,
                            format!("network `{}` takes {inputs} input(s) but is given {}", f.text, args.len()),
                        )
                        .at(file, e.span, format!("{} argument(s)", args.len()))
                        .also(
                            decl.file,
                            decl.span,
                            format!("its file declares {inputs} input(s)"),
                        ),
                    );
                    return None;
                }
                let output = self.pick_output(file, f, net, index)?;
                let args: Option<Vec<Expr>> = lowered.into_iter().map(|a| a.map(|x| x.0)).collect();
                Some((Expr::Net { net, args: args?, output }, Dim::Free))
            }
            Some(g) => {
                self.push(
                    Diagnostic::error(Code::WrongKind, format!("`{}` is {}, not a function", f.text, g.kind())).at(
                        file,
                        f.span,
                        "cannot be called",
                    ),
                );
                None
            }
            None => {
                let nets = self.global_names(|g| matches!(g, Global::Network(_)));
                let mut candidates: Vec<&str> = Func::NAMES.to_vec();
                candidates.extend(nets.iter().map(String::as_str));
                let mut d = Diagnostic::error(
                    Code::UnknownFunction,
                    format!("unknown function or network `{}`", f.text),
                )
                .at(file, f.span, "not a built-in function or a declared network");
                if let Some(s) = did_you_mean(&f.text, candidates.iter().copied()) {
                    d = d.hint(format!("did you mean `{s}`?"));
                } else {
                    d = d.hint(format!("built-in functions: {}", Func::NAMES.join(", ")));
                }
                self.push(d);
                None
            }
        }
    }

    fn lower_builtin(
        &mut self,
        e: &ast::Expr,
        f: &ast::Name,
        func: Func,
        args: &[ast::Expr],
        scope: &Scope,
    ) -> Option<(Expr, Dim)> {
        let file = scope.file;
        let (min, max) = func.arity();
        let lowered: Vec<Option<(Expr, Dim)>> = args.iter().map(|a| self.lower(a, scope)).collect();
        if args.len() < min || args.len() > max {
            let want = if min == max { format!("{min}") } else { format!("at least {min}") };
            self.push(
                Diagnostic::error(
                    Code::WrongArgCount,
                    format!("`{}` takes {want} argument(s), not {}", f.text, args.len()),
                )
                .at(file, e.span, "wrong number of arguments"),
            );
            return None;
        }
        let lowered: Vec<(Expr, Dim)> = lowered.into_iter().collect::<Option<_>>()?;
        let dims: Vec<Dim> = lowered.iter().map(|l| l.1).collect();
        let dim = match func {
            Func::Abs | Func::Min | Func::Max | Func::Clamp => {
                let mut d = Dim::Free;
                for (i, x) in dims.iter().enumerate() {
                    match d.join(*x) {
                        Ok(j) => d = j,
                        Err(_) => {
                            self.unit_mismatch(file, args[i].span, *x, d, &format!("`{}`", f.text));
                            return None;
                        }
                    }
                }
                d
            }
            Func::Sin | Func::Cos => match dims[0] {
                Dim::Known(u) if !u.is_angle_or_none() => {
                    self.unit_mismatch(file, args[0].span, dims[0], Dim::Known(Unit::NONE), &format!("`{}`", f.text));
                    return None;
                }
                _ => Dim::Known(Unit::NONE),
            },
            Func::Exp | Func::Tanh => match dims[0] {
                Dim::Known(u) if u != Unit::NONE => {
                    self.unit_mismatch(file, args[0].span, dims[0], Dim::Known(Unit::NONE), &format!("`{}`", f.text));
                    return None;
                }
                _ => Dim::Known(Unit::NONE),
            },
            Func::Sqrt => match dims[0] {
                Dim::Known(u) => match u.sqrt() {
                    Some(r) => Dim::Known(r),
                    None => {
                        self.push(
                            Diagnostic::error(Code::UnitMismatch, format!("`sqrt` of a value in `{u}` has no unit"))
                                .at(file, args[0].span, "unit exponents must be even"),
                        );
                        return None;
                    }
                },
                Dim::Free => Dim::Free,
            },
        };
        if let (Func::Clamp, [_, (lo, _), (hi, _)]) = (func, lowered.as_slice())
            && let (Some(lo), Some(hi)) = (lo.as_const(), hi.as_const())
        {
            let lo = Value::new(lo, self.exact(&args[1], scope.system));
            let hi = Value::new(hi, self.exact(&args[2], scope.system));
            if lo.above(&hi) == Some(true) {
                self.push(
                    Diagnostic::error(
                        Code::ClampBounds,
                        format!(
                            "`clamp` bounds are out of order: the lower bound {} is above the upper bound {}",
                            super::verify::show(&lo),
                            super::verify::show(&hi)
                        ),
                    )
                    .at(file, e.span, "lower bound above upper bound")
                    .hint("swap the bounds: clamp(x, lo, hi) needs lo <= hi"),
                );
                return None;
            }
        }
        let args = lowered.into_iter().map(|l| l.0).collect();
        self.folded(Expr::Call { func, args }, dim, e.span, file)
    }
}

/// Whether every operand of the node is a constant.
fn foldable(e: &Expr) -> bool {
    match e {
        Expr::Neg { arg } => arg.as_const().is_some(),
        Expr::Bin { lhs, rhs, .. } => lhs.as_const().is_some() && rhs.as_const().is_some(),
        Expr::Pow { base, .. } => base.as_const().is_some(),
        Expr::Call { args, .. } => args.iter().all(|a| a.as_const().is_some()),
        _ => false,
    }
}

/// Replaces a node of constant operands by its enclosing interval; leaves it when the
/// value is undefined (the caller reports that).
fn fold(e: Expr) -> Expr {
    if !foldable(&e) {
        return e;
    }
    let value = match &e {
        Expr::Neg { arg } => arg.as_const().map(bounds::neg),
        Expr::Bin { kind, lhs, rhs } => match (lhs.as_const(), rhs.as_const()) {
            (Some(a), Some(b)) => bounds::bin(*kind, a, b),
            _ => None,
        },
        Expr::Pow { base, exp } => base.as_const().and_then(|b| bounds::powi(b, *exp)),
        Expr::Call { func, args } => {
            let vals: Option<Vec<Bounds>> = args.iter().map(Expr::as_const).collect();
            vals.and_then(|v| bounds::call(*func, &v))
        }
        _ => None,
    };
    value.map_or(e, Expr::constant)
}
