//! pest pairs -> syntax tree, one item at a time.

use super::ast::*;
use crate::diag::{Code, Diagnostic, FileId, Span};
use pest::Parser;
use pest::iterators::{Pair, Pairs};
use pest::pratt_parser::{Assoc, Op, PrattParser};
use std::cell::RefCell;
use std::sync::OnceLock;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/hnn.pest"]
pub struct HnnParser;

/// Deepest expression tree accepted (operators and calls, counted from the root).
pub const MAX_EXPR_DEPTH: usize = 256;

/// Parses one item's text, which starts at `offset` in the file.
pub fn parse_item(file: FileId, text: &str, offset: usize, owner: &str, diags: &mut Vec<Diagnostic>) -> Option<Item> {
    pest::set_error_detail(true);
    match HnnParser::parse(Rule::item_only, text) {
        Ok(pairs) => {
            let mut b = Builder { file, offset, diags };
            let pair = pairs.into_iter().find(|p| p.as_rule() != Rule::EOI)?;
            b.item(pair).ok()
        }
        Err(e) => {
            diags.push(super::errors::syntax_error(file, text, offset, owner, &e));
            None
        }
    }
}

/// Building stopped; the reason is already in the diagnostics.
pub(super) struct Stop;
type R<T> = Result<T, Stop>;

struct Builder<'d> {
    file: FileId,
    offset: usize,
    diags: &'d mut Vec<Diagnostic>,
}

/// Keyword tokens carry no information beyond their position in the rule.
fn is_keyword(rule: Rule) -> bool {
    use Rule::*;
    matches!(
        rule,
        k_import
            | k_const
            | k_system
            | k_state
            | k_input
            | k_param
            | k_disturbance
            | k_noise
            | k_during
            | k_der
            | k_network
            | k_planner
            | k_for
            | k_every
            | k_behavior
            | k_otherwise
            | k_argmax
            | k_trigger
            | k_mode
            | k_scenario
            | k_initial
            | k_at
            | k_unsafe
            | k_goal
            | k_reach
            | k_horizon
            | k_window
            | k_over
            | k_avoiding
            | k_verify
            | k_expect
            | k_method
            | k_partition
            | k_train
            | k_from
            | k_on
            | k_in
            | k_if
            | k_then
            | k_elseif
            | k_else
            | k_and
            | k_or
            | k_not
            | k_format
            | k_activation
            | k_once
            | k_update
            | k_safe
            | k_unknown
            | k_no
            | k_bernstein
            | k_degree
            | k_taylor
            | k_order
            | k_interval
            | k_auto
            | k_samples
            | k_time
            | k_limit
            | k_hidden
            | k_output
            | k_seed
            | k_epochs
    )
}

/// The meaningful children of a pair.
struct Kids<'i> {
    inner: std::iter::Peekable<Pairs<'i, Rule>>,
}

impl<'i> Kids<'i> {
    fn of(pair: Pair<'i, Rule>) -> Kids<'i> {
        Kids { inner: pair.into_inner().peekable() }
    }

    fn next(&mut self) -> Option<Pair<'i, Rule>> {
        loop {
            let p = self.inner.next()?;
            if !is_keyword(p.as_rule()) {
                return Some(p);
            }
        }
    }

    fn peek_rule(&mut self) -> Option<Rule> {
        while let Some(p) = self.inner.peek() {
            if is_keyword(p.as_rule()) {
                self.inner.next();
            } else {
                return Some(p.as_rule());
            }
        }
        None
    }

    fn next_if(&mut self, rule: Rule) -> Option<Pair<'i, Rule>> {
        if self.peek_rule() == Some(rule) { self.next() } else { None }
    }
}

fn pratt() -> &'static PrattParser<Rule> {
    static P: OnceLock<PrattParser<Rule>> = OnceLock::new();
    P.get_or_init(|| {
        PrattParser::new()
            .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
            .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
            .op(Op::prefix(Rule::neg))
            .op(Op::infix(Rule::pow, Assoc::Right))
            .op(Op::postfix(Rule::index))
    })
}

impl Builder<'_> {
    /// The pair's span, ending at its last token: a rule that ends in a repetition also
    /// holds the whitespace and comments pest skipped before trying it once more.
    fn span(&self, p: &Pair<Rule>) -> Span {
        let s = p.as_span();
        let text = p.as_str();
        let len = match text.as_bytes().last() {
            Some(b) if b.is_ascii_whitespace() || *b == b'/' => super::split::code_end(text),
            _ => text.len(),
        };
        Span::new(s.start() + self.offset, s.start() + len + self.offset)
    }

    /// The grammar guarantees the shape; if it is ever broken, say so instead of panicking.
    fn bug<T>(&mut self, at: Span, what: &str) -> R<T> {
        self.diags.push(
            Diagnostic::error(Code::Syntax, format!("internal parser error: {what}"))
                .at(self.file, at, "here")
                .note("this is a bug in hnnc; please report it with this file"),
        );
        Err(Stop)
    }

    fn need<'i>(&mut self, kids: &mut Kids<'i>, at: Span, what: &str) -> R<Pair<'i, Rule>> {
        match kids.next() {
            Some(p) => Ok(p),
            None => self.bug(at, what),
        }
    }

    fn item(&mut self, pair: Pair<Rule>) -> R<Item> {
        let span = self.span(&pair);
        let rule = pair.as_rule();
        let mut k = Kids::of(pair);
        Ok(match rule {
            Rule::import => {
                let t = self.need(&mut k, span, "import target")?;
                let target = match t.as_rule() {
                    Rule::string => ImportTarget::Path(self.string(t)?),
                    _ => ImportTarget::Std(Kids::of(t).inner.map(|p| self.name_of(&p)).collect()),
                };
                Item::Import(Import { target, span })
            }
            Rule::const_item => {
                let name = self.name(&mut k, span)?;
                let unit = match k.next_if(Rule::unit_ann) {
                    Some(u) => Some(self.unit_ann(u)?),
                    None => None,
                };
                let value = self.expr_next(&mut k, span)?;
                Item::Const(Const { name, unit, value, span })
            }
            Rule::system => {
                let name = self.name(&mut k, span)?;
                let mut members = Vec::new();
                while let Some(m) = k.next() {
                    members.push(self.sys_member(m)?);
                }
                Item::System(System { name, members, span })
            }
            Rule::network => {
                let name = self.name(&mut k, span)?;
                let p = self.need(&mut k, span, "network path")?;
                let path = self.string(p)?;
                let mut options = Vec::new();
                if let Some(opts) = k.next_if(Rule::net_options) {
                    for o in Kids::of(opts).inner.filter(|p| !is_keyword(p.as_rule())) {
                        options.push(self.net_option(o)?);
                    }
                }
                Item::Network(Network { name, path, options, span })
            }
            Rule::planner => {
                let name = self.name(&mut k, span)?;
                let system = self.name(&mut k, span)?;
                let mut members = Vec::new();
                while let Some(m) = k.next() {
                    members.push(self.planner_member(m)?);
                }
                Item::Planner(Planner { name, system, members, span })
            }
            Rule::scenario => {
                let name = self.name(&mut k, span)?;
                let system = self.name(&mut k, span)?;
                let mut members = Vec::new();
                while let Some(m) = k.next() {
                    members.push(self.scenario_member(m)?);
                }
                Item::Scenario(Scenario { name, system, members, span })
            }
            Rule::verify => {
                let name = match k.next_if(Rule::verify_name) {
                    Some(n) => Some(self.name(&mut Kids::of(n), span)?),
                    None => None,
                };
                let planner = self.name(&mut k, span)?;
                let scenario = self.name(&mut k, span)?;
                let mut options = Vec::new();
                while let Some(o) = k.next() {
                    options.push(self.verify_option(o)?);
                }
                Item::Verify(Verify { name, planner, scenario, options, span })
            }
            Rule::train => {
                let target = self.name(&mut k, span)?;
                let expert = self.name(&mut k, span)?;
                let mut scenarios = vec![self.name(&mut k, span)?];
                let mut options = Vec::new();
                while let Some(o) = k.next() {
                    match o.as_rule() {
                        Rule::ident | Rule::reserved_name => scenarios.push(self.name_of(&o)),
                        _ => options.push(self.train_option(o)?),
                    }
                }
                Item::Train(Train { target, expert, scenarios, options, span })
            }
            _ => return self.bug(span, "unexpected item"),
        })
    }

    // ------------------------------------------------------------ names, units, literals

    fn name_of(&mut self, p: &Pair<Rule>) -> Name {
        let span = self.span(p);
        if p.as_rule() == Rule::reserved_name {
            self.diags.push(
                Diagnostic::error(Code::KeywordName, format!("`{}` is a keyword and cannot be a name", p.as_str()))
                    .at(self.file, span, "keyword used as a name")
                    .hint(format!("rename it, e.g. `{}_`", p.as_str())),
            );
        }
        Name { text: p.as_str().to_string(), span }
    }

    fn name(&mut self, k: &mut Kids, at: Span) -> R<Name> {
        let p = self.need(k, at, "name")?;
        Ok(self.name_of(&p))
    }

    fn string(&mut self, p: Pair<Rule>) -> R<StringLit> {
        let span = self.span(&p);
        let value = p.into_inner().next().map(|b| b.as_str().to_string()).unwrap_or_default();
        Ok(StringLit { value, span })
    }

    fn unit_ann(&mut self, p: Pair<Rule>) -> R<UnitExpr> {
        let span = self.span(&p);
        match p.into_inner().next() {
            Some(u) => self.unit(u),
            None => self.bug(span, "unit"),
        }
    }

    fn unit(&mut self, p: Pair<Rule>) -> R<UnitExpr> {
        let span = self.span(&p);
        let mut factors = Vec::new();
        let mut sign = 1;
        for part in p.into_inner() {
            match part.as_rule() {
                Rule::unit_op => sign = if part.as_str() == "/" { -1 } else { 1 },
                Rule::unit_factor => {
                    let fspan = self.span(&part);
                    let mut it = part.into_inner();
                    let atom = match it.next().map(|a| a.as_str().to_string()).as_deref() {
                        Some("m") => UnitAtom::Metre,
                        Some("s") => UnitAtom::Second,
                        Some("kg") => UnitAtom::Kilogram,
                        Some("rad") => UnitAtom::Radian,
                        Some("1") => UnitAtom::One,
                        _ => return self.bug(fspan, "unit atom"),
                    };
                    let pow = match it.next() {
                        Some(e) => match e.as_str().parse::<i32>() {
                            Ok(v) if v.abs() <= 64 => v,
                            _ => {
                                self.diags.push(
                                    Diagnostic::error(Code::BadUnit, "unit exponent out of range")
                                        .at(self.file, fspan, "exponent too large")
                                        .hint("unit exponents are whole numbers between -64 and 64"),
                                );
                                1
                            }
                        },
                        None => 1,
                    };
                    factors.push((atom, sign * pow));
                }
                _ => return self.bug(span, "unit part"),
            }
        }
        Ok(UnitExpr { factors, span })
    }

    fn quantity(&mut self, p: Pair<Rule>) -> R<Quantity> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let Some(num) = it.next() else {
            return self.bug(span, "number");
        };
        let text = num.as_str().to_string();
        let nspan = self.span(&num);
        let value = match text.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => {
                self.diags.push(
                    Diagnostic::error(Code::NumberRange, format!("number `{text}` is out of range"))
                        .at(self.file, nspan, "too large for a 64-bit float")
                        .hint("numbers must be finite and at most about 1.8e308 in magnitude"),
                );
                f64::NAN
            }
        };
        let unit = match it.next() {
            Some(u) => Some(self.unit(u)?),
            None => None,
        };
        Ok(Quantity { value, text, unit, span })
    }

    fn interval(&mut self, p: Pair<Rule>) -> R<Interval> {
        let span = self.span(&p);
        let mut k = Kids::of(p);
        let lo = self.expr_next(&mut k, span)?;
        let hi = self.expr_next(&mut k, span)?;
        Ok(Interval { lo, hi, span })
    }

    // ------------------------------------------------------------ expressions

    fn expr_next(&mut self, k: &mut Kids, at: Span) -> R<Expr> {
        let p = self.need(k, at, "expression")?;
        self.expr(p)
    }

    fn expr(&mut self, p: Pair<Rule>) -> R<Expr> {
        let span = self.span(&p);
        match self.expr_depth(p) {
            Ok((e, _)) => Ok(e),
            Err(Deep::TooDeep) => {
                self.diags.push(
                    Diagnostic::error(Code::TooDeep, format!("expression more than {MAX_EXPR_DEPTH} operations deep"))
                        .at(self.file, span, "this expression")
                        .note("each operator and call is one level; a chain `a + b + c + ...` is as deep as it is long")
                        .hint("split it using `const` items or intermediate terms"),
                );
                Err(Stop)
            }
            Err(Deep::Stop) => Err(Stop),
        }
    }

    /// Builds an expression and its depth; refuses trees deeper than [`MAX_EXPR_DEPTH`]
    /// while building, so no deep tree is ever held (or dropped recursively).
    fn expr_depth(&mut self, p: Pair<Rule>) -> Result<(Expr, usize), Deep> {
        let cell = RefCell::new(self);
        pratt()
            .map_primary(|prim| cell.borrow_mut().primary(prim))
            .map_prefix(|op, rhs| {
                let (rhs, d) = rhs?;
                let start = cell.borrow().span(&op).start;
                let span = Span::new(start, rhs.span.end);
                deeper(Expr { kind: ExprKind::Neg(Box::new(rhs)), span }, d)
            })
            .map_postfix(|lhs, op| {
                let (lhs, d) = lhs?;
                let mut b = cell.borrow_mut();
                let span = Span::new(lhs.span.start, b.span(&op).end);
                let Some(inner) = op.into_inner().next() else {
                    return Err(Deep::Stop);
                };
                let (idx, di) = b.expr_depth(inner)?;
                deeper(Expr { kind: ExprKind::Index(Box::new(lhs), Box::new(idx)), span }, d.max(di))
            })
            .map_infix(|lhs, op, rhs| {
                let (lhs, dl) = lhs?;
                let (rhs, dr) = rhs?;
                let op = match op.as_rule() {
                    Rule::add => BinOp::Add,
                    Rule::sub => BinOp::Sub,
                    Rule::mul => BinOp::Mul,
                    Rule::div => BinOp::Div,
                    _ => BinOp::Pow,
                };
                let span = lhs.span.to(rhs.span);
                deeper(Expr { kind: ExprKind::Bin(op, Box::new(lhs), Box::new(rhs)), span }, dl.max(dr))
            })
            .parse(p.into_inner())
    }

    fn primary(&mut self, p: Pair<Rule>) -> Result<(Expr, usize), Deep> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::quantity => {
                let q = self.quantity(p).map_err(|_| Deep::Stop)?;
                Ok((Expr { kind: ExprKind::Num(q), span }, 1))
            }
            Rule::ident => Ok((Expr { kind: ExprKind::Var(self.name_of(&p)), span }, 1)),
            Rule::paren => {
                let Some(inner) = p.into_inner().next() else {
                    return Err(Deep::Stop);
                };
                let (e, d) = self.expr_depth(inner)?;
                Ok((Expr { kind: e.kind, span }, d))
            }
            Rule::call => {
                let mut it = p.into_inner();
                let Some(f) = it.next() else {
                    return Err(Deep::Stop);
                };
                let name = self.name_of(&f);
                let mut args = Vec::new();
                let mut depth = 1;
                if let Some(a) = it.next() {
                    for e in a.into_inner() {
                        let (e, d) = self.expr_depth(e)?;
                        depth = depth.max(d + 1);
                        args.push(e);
                    }
                }
                if depth > MAX_EXPR_DEPTH {
                    return Err(Deep::TooDeep);
                }
                Ok((Expr { kind: ExprKind::Call(name, args), span }, depth))
            }
            Rule::if_expr => {
                let mut arms = Vec::new();
                let mut cond = None;
                let mut depth = 1;
                for c in p.into_inner().filter(|c| !is_keyword(c.as_rule())) {
                    if c.as_rule() == Rule::condition {
                        cond = Some(self.condition(c).map_err(|_| Deep::Stop)?);
                        continue;
                    }
                    let (e, d) = self.expr_depth(c)?;
                    depth = depth.max(d + 1);
                    match cond.take() {
                        Some(k) => arms.push((k, e)),
                        None => {
                            if depth > MAX_EXPR_DEPTH {
                                return Err(Deep::TooDeep);
                            }
                            return Ok((Expr { kind: ExprKind::If(arms, Box::new(e)), span }, depth));
                        }
                    }
                }
                Err(Deep::Stop)
            }
            _ => Err(Deep::Stop),
        }
    }
}

/// Why an expression could not be built.
enum Deep {
    TooDeep,
    Stop,
}

/// Wraps a node built over children of depth `d`, refusing trees that are too deep.
fn deeper(e: Expr, d: usize) -> Result<(Expr, usize), Deep> {
    if d + 1 > MAX_EXPR_DEPTH { Err(Deep::TooDeep) } else { Ok((e, d + 1)) }
}

impl Builder<'_> {
    fn sys_member(&mut self, p: Pair<Rule>) -> R<SysMember> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut k = Kids::of(p);
        let name = self.name(&mut k, span)?;
        let unit = match k.next_if(Rule::unit_ann) {
            Some(u) => Some(self.unit_ann(u)?),
            None => None,
        };
        Ok(match rule {
            Rule::state_decl => SysMember::State { name, unit, span },
            Rule::input_decl => {
                let bounds = match k.next() {
                    Some(i) => Some(self.interval(i)?),
                    None => None,
                };
                SysMember::Input { name, unit, bounds, span }
            }
            Rule::param_decl => {
                let i = self.need(&mut k, span, "parameter range")?;
                SysMember::Param { name, unit, range: self.interval(i)?, span }
            }
            Rule::disturbance_decl => {
                let i = self.need(&mut k, span, "disturbance range")?;
                SysMember::Disturbance { name, unit, range: self.interval(i)?, span }
            }
            Rule::der_decl => SysMember::Der { name, value: self.expr_next(&mut k, span)?, span },
            _ => return self.bug(span, "system member"),
        })
    }

    fn net_option(&mut self, p: Pair<Rule>) -> R<NetOption> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut k = Kids::of(p);
        let v = self.need(&mut k, span, "option value")?;
        Ok(match rule {
            Rule::net_format => NetOption::Format(self.name_of(&v), span),
            Rule::net_activation if v.as_rule() == Rule::act_list => {
                let names = Kids::of(v).inner.map(|n| self.name_of(&n)).collect();
                NetOption::Activation(names, span)
            }
            Rule::net_activation => NetOption::Activation(vec![self.name_of(&v)], span),
            _ => return self.bug(span, "network option"),
        })
    }

    fn assign(&mut self, p: Pair<Rule>) -> R<Assign> {
        let span = self.span(&p);
        let mut k = Kids::of(p);
        let target = self.name(&mut k, span)?;
        let value = self.expr_next(&mut k, span)?;
        Ok(Assign { target, value, span })
    }

    fn assigns(&mut self, k: &mut Kids) -> R<Vec<Assign>> {
        let mut out = Vec::new();
        while let Some(a) = k.next() {
            out.push(self.assign(a)?);
        }
        Ok(out)
    }

    fn trigger(&mut self, p: Pair<Rule>) -> R<Trigger> {
        let span = self.span(&p);
        let mut k = Kids::of(p);
        let t = self.need(&mut k, span, "trigger kind")?;
        let kind = match t.as_rule() {
            Rule::trigger_once => TriggerKind::Once,
            Rule::trigger_update => TriggerKind::OnUpdate,
            _ => {
                let tspan = self.span(&t);
                TriggerKind::Every(self.expr_next(&mut Kids::of(t), tspan)?)
            }
        };
        Ok(Trigger { kind, span })
    }

    fn planner_member(&mut self, p: Pair<Rule>) -> R<PlannerMember> {
        let span = self.span(&p);
        Ok(match p.as_rule() {
            Rule::every => PlannerMember::Every(self.expr_next(&mut Kids::of(p), span)?, span),
            Rule::assign => PlannerMember::Assign(self.assign(p)?),
            Rule::noise_decl => {
                let mut k = Kids::of(p);
                let name = self.name(&mut k, span)?;
                let unit = match k.next_if(Rule::unit_ann) {
                    Some(u) => Some(self.unit_ann(u)?),
                    None => None,
                };
                let i = self.need(&mut k, span, "noise range")?;
                PlannerMember::Noise { name, unit, range: self.interval(i)?, span }
            }
            Rule::trigger => PlannerMember::Trigger(self.trigger(p)?),
            Rule::mode => {
                let mut k = Kids::of(p);
                let name = self.name(&mut k, span)?;
                let assigns = self.assigns(&mut k)?;
                PlannerMember::Mode(Mode { name, assigns, span })
            }
            Rule::behavior => {
                let mut k = Kids::of(p);
                let source = match k.next_if(Rule::behavior_source) {
                    Some(s) => Some(self.behavior_call(s)?),
                    None => None,
                };
                let sel = self.need(&mut k, span, "mode selection")?;
                let select = match sel.as_rule() {
                    Rule::argmax_modes => ModeSelect::Argmax(
                        Kids::of(sel).inner.filter(|p| !is_keyword(p.as_rule())).map(|n| self.name_of(&n)).collect(),
                    ),
                    _ => {
                        let mut rules = Vec::new();
                        for r in Kids::of(sel).inner {
                            rules.push(self.mode_rule(r)?);
                        }
                        ModeSelect::Rules(rules)
                    }
                };
                PlannerMember::Behavior(Behavior { source, select, span })
            }
            _ => return self.bug(span, "planner member"),
        })
    }

    fn behavior_call(&mut self, s: Pair<Rule>) -> R<BehaviorCall> {
        let span = self.span(&s);
        let mut sk = Kids::of(s);
        let head = match sk.next_if(Rule::net_switch) {
            Some(sw) => {
                let swspan = self.span(&sw);
                let mut nets = Vec::new();
                let mut index = None;
                for c in sw.into_inner() {
                    match c.as_rule() {
                        Rule::expr => index = Some(self.expr(c)?),
                        _ => nets.push(self.name_of(&c)),
                    }
                }
                let Some(index) = index else {
                    return self.bug(swspan, "network index");
                };
                CallHead::Switch { nets, index: Box::new(index), span: swspan }
            }
            None => CallHead::Name(self.name(&mut sk, span)?),
        };
        let mut args = Vec::new();
        if let Some(a) = sk.next() {
            for e in a.into_inner() {
                args.push(self.expr(e)?);
            }
        }
        Ok(BehaviorCall { head, args, span })
    }

    fn mode_rule(&mut self, p: Pair<Rule>) -> R<ModeRule> {
        let span = self.span(&p);
        let mut k = Kids::of(p);
        let mode = self.name(&mut k, span)?;
        let body = self.need(&mut k, span, "rule body")?;
        let condition = match body.as_rule() {
            Rule::rule_if => {
                let bspan = self.span(&body);
                let c = self.need(&mut Kids::of(body), bspan, "condition")?;
                Some(self.condition(c)?)
            }
            _ => None,
        };
        Ok(ModeRule { mode, condition, span })
    }

    fn condition(&mut self, p: Pair<Rule>) -> R<Condition> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::condition | Rule::conj => {
                let or = p.as_rule() == Rule::condition;
                let mut parts = Vec::new();
                for c in Kids::of(p).inner.filter(|c| !is_keyword(c.as_rule())) {
                    parts.push(self.condition(c)?);
                }
                if parts.len() == 1 {
                    return parts.pop().map_or_else(|| self.bug(span, "condition"), Ok);
                }
                Ok(if or { Condition::Or(parts, span) } else { Condition::And(parts, span) })
            }
            Rule::neg_cond => {
                let mut nots = Vec::new();
                let mut cmp = None;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::not_op => nots.push(self.span(&c).start),
                        Rule::comparison => cmp = Some(self.comparison(c)?),
                        _ => {}
                    }
                }
                let Some(cmp) = cmp else {
                    return self.bug(span, "comparison");
                };
                let mut cond = Condition::Cmp(cmp);
                for start in nots.into_iter().rev() {
                    cond = Condition::Not(Box::new(cond), Span::new(start, span.end));
                }
                Ok(cond)
            }
            _ => self.bug(span, "condition"),
        }
    }

    fn comparison(&mut self, p: Pair<Rule>) -> R<Comparison> {
        let span = self.span(&p);
        let mut operands = Vec::new();
        let mut ops = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::cmp_op => {
                    let op = match c.as_str() {
                        "<=" => CmpOp::Le,
                        "<" => CmpOp::Lt,
                        ">=" => CmpOp::Ge,
                        ">" => CmpOp::Gt,
                        _ => CmpOp::Eq,
                    };
                    ops.push((op, self.span(&c)));
                }
                _ => operands.push(self.expr(c)?),
            }
        }
        Ok(Comparison { operands, ops, span })
    }

    fn constraints(&mut self, p: Pair<Rule>) -> R<Vec<Comparison>> {
        let mut out = Vec::new();
        for c in p.into_inner() {
            out.push(self.comparison(c)?);
        }
        Ok(out)
    }

    fn set_decl(&mut self, k: &mut Kids, span: Span) -> R<SetDecl> {
        let name = self.name(k, span)?;
        let c = self.need(k, span, "constraints")?;
        Ok(SetDecl { name, constraints: self.constraints(c)?, span })
    }

    fn during(&mut self, p: Pair<Rule>) -> R<During> {
        let span = self.span(&p);
        let i = self.need(&mut Kids::of(p), span, "time window")?;
        Ok(During { window: self.interval(i)?, span })
    }

    fn scenario_member(&mut self, p: Pair<Rule>) -> R<ScenarioMember> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut k = Kids::of(p);
        Ok(match rule {
            Rule::initial => {
                let mut entries = Vec::new();
                while let Some(e) = k.next() {
                    let espan = self.span(&e);
                    let mut ek = Kids::of(e);
                    let state = self.name(&mut ek, espan)?;
                    let v = self.need(&mut ek, espan, "initial value")?;
                    let vspan = self.span(&v);
                    let value = match v.as_rule() {
                        Rule::init_in => {
                            let i = self.need(&mut Kids::of(v), vspan, "interval")?;
                            InitValue::In(self.interval(i)?)
                        }
                        _ => InitValue::Eq(self.expr_next(&mut Kids::of(v), vspan)?),
                    };
                    entries.push(InitEntry { state, value, span: espan });
                }
                ScenarioMember::Initial(entries, span)
            }
            Rule::at_update => {
                let clock = self.name(&mut k, span)?;
                let time = self.expr_next(&mut k, span)?;
                let assigns = self.assigns(&mut k)?;
                ScenarioMember::At { clock, time, assigns, span }
            }
            Rule::unsafe_set => {
                let set = self.set_decl(&mut k, span)?;
                let during = match k.next() {
                    Some(d) => Some(self.during(d)?),
                    None => None,
                };
                ScenarioMember::Unsafe { set, during }
            }
            Rule::goal_set => ScenarioMember::Goal(self.set_decl(&mut k, span)?),
            Rule::reach_set => {
                let set = self.set_decl(&mut k, span)?;
                let time = match k.next_if(Rule::during) {
                    Some(d) => ReachTime::During(self.during(d)?),
                    None => ReachTime::At(self.expr_next(&mut k, span)?),
                };
                ScenarioMember::Reach { set, time }
            }
            Rule::horizon => ScenarioMember::Horizon(self.expr_next(&mut k, span)?, span),
            Rule::window => {
                let name = self.name(&mut k, span)?;
                let var = self.name(&mut k, span)?;
                let i = self.need(&mut k, span, "window range")?;
                let range = self.interval(i)?;
                let c = self.need(&mut k, span, "constraints")?;
                let avoid = self.constraints(c)?;
                ScenarioMember::Window { name, var, range, avoid, span }
            }
            _ => return self.bug(span, "scenario member"),
        })
    }

    fn optional_expr(&mut self, k: &mut Kids) -> R<Option<Expr>> {
        match k.next() {
            Some(e) => Ok(Some(self.expr(e)?)),
            None => Ok(None),
        }
    }

    fn verify_option(&mut self, p: Pair<Rule>) -> R<VerifyOption> {
        let span = self.span(&p);
        let rule = p.as_rule();
        if rule == Rule::trigger {
            return Ok(VerifyOption::Trigger(self.trigger(p)?));
        }
        let mut k = Kids::of(p);
        Ok(match rule {
            Rule::expect => {
                let e = self.need(&mut k, span, "expectation")?;
                let expect = match e.as_rule() {
                    Rule::expect_safe => Expect::Safe,
                    Rule::expect_unsafe => Expect::Unsafe,
                    Rule::expect_unknown => Expect::Unknown,
                    Rule::expect_no_window => {
                        let mut ek = Kids::of(e);
                        let name = ek.next_if(Rule::ident).map(|n| self.name_of(&n));
                        let range = match ek.next() {
                            Some(i) => Some(Box::new(self.interval(i)?)),
                            None => None,
                        };
                        Expect::NoWindow(name, range)
                    }
                    _ => {
                        let espan = self.span(&e);
                        let mut ek = Kids::of(e);
                        let name = ek.next_if(Rule::ident).map(|n| self.name_of(&n));
                        let i = self.need(&mut ek, espan, "window")?;
                        Expect::Window(name, Box::new(self.interval(i)?))
                    }
                };
                VerifyOption::Expect(expect, span)
            }
            Rule::method => {
                let m = self.need(&mut k, span, "method")?;
                let rule = m.as_rule();
                let mut mk = Kids::of(m);
                let method = match rule {
                    Rule::method_bernstein => MethodSyntax::Bernstein(self.optional_expr(&mut mk)?),
                    Rule::method_taylor => MethodSyntax::Taylor(self.optional_expr(&mut mk)?),
                    _ => MethodSyntax::Interval,
                };
                let mut nets = Vec::new();
                if let Some(f) = k.next() {
                    let mut fk = Kids::of(f);
                    while let Some(n) = fk.next() {
                        nets.push(self.name_of(&n));
                    }
                }
                VerifyOption::Method(method, nets, span)
            }
            Rule::partition => match k.next() {
                Some(e) if e.as_rule() == Rule::expr => VerifyOption::Partition(Some(self.expr(e)?), span),
                _ => VerifyOption::Partition(None, span),
            },
            Rule::samples => VerifyOption::Samples(self.expr_next(&mut k, span)?, span),
            Rule::time_limit => VerifyOption::TimeLimit(self.expr_next(&mut k, span)?, span),
            Rule::every => VerifyOption::Every(self.expr_next(&mut k, span)?, span),
            _ => return self.bug(span, "verify option"),
        })
    }

    fn train_option(&mut self, p: Pair<Rule>) -> R<TrainOption> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut k = Kids::of(p);
        Ok(match rule {
            Rule::train_hidden => {
                let mut sizes = Vec::new();
                let mut act = None;
                while let Some(c) = k.next() {
                    match c.as_rule() {
                        Rule::expr => sizes.push(self.expr(c)?),
                        _ => act = Some(self.name_of(&c)),
                    }
                }
                TrainOption::Hidden(sizes, act, span)
            }
            Rule::train_output => TrainOption::Output(self.name(&mut k, span)?, span),
            Rule::samples => TrainOption::Samples(self.expr_next(&mut k, span)?, span),
            Rule::train_seed => TrainOption::Seed(self.expr_next(&mut k, span)?, span),
            Rule::train_epochs => TrainOption::Epochs(self.expr_next(&mut k, span)?, span),
            _ => return self.bug(span, "train option"),
        })
    }
}
