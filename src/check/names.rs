//! The global namespace: every named item of every loaded file, and constants.

use super::exact::{Exact, Value};
use super::model::Bounds;
use super::units::{Dim, Unit};
use super::{Checker, Origin};
use crate::diag::{Code, Diagnostic, did_you_mean};
use crate::syntax::Item;

/// What a global name refers to (index into the model's list of that kind, in
/// declaration order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Global {
    System(usize),
    Network(usize),
    Planner(usize),
    Scenario(usize),
    Const { module: usize, item: usize },
}

impl Global {
    pub fn kind(&self) -> &'static str {
        match self {
            Global::System(_) => "a system",
            Global::Network(_) => "a network",
            Global::Planner(_) => "a planner",
            Global::Scenario(_) => "a scenario",
            Global::Const { .. } => "a constant",
        }
    }
}

#[derive(Debug, Clone)]
pub enum ConstState {
    InProgress,
    Done(Option<(Value, Dim)>),
}

/// The named items to check, in declaration order (first declaration of each name).
#[derive(Default)]
pub struct Decls {
    pub systems: Vec<(usize, usize)>,
    pub networks: Vec<(usize, usize)>,
    pub planners: Vec<(usize, usize)>,
    pub scenarios: Vec<(usize, usize)>,
    pub consts: Vec<String>,
}

impl Checker<'_> {
    /// Enters every named item into the namespace; reports names defined twice.
    pub(super) fn declare_globals(&mut self) -> Decls {
        let mut decls = Decls::default();
        let mut origins: std::collections::HashMap<String, Origin> = Default::default();
        let loaded = self.loaded;
        for (m, l) in loaded.iter().enumerate() {
            for (i, item) in l.module.items.iter().enumerate() {
                let (name, global) = match item {
                    Item::System(s) => (&s.name, Global::System(decls.systems.len())),
                    Item::Network(n) => (&n.name, Global::Network(decls.networks.len())),
                    Item::Planner(p) => (&p.name, Global::Planner(decls.planners.len())),
                    Item::Scenario(s) => (&s.name, Global::Scenario(decls.scenarios.len())),
                    Item::Const(c) => (&c.name, Global::Const { module: m, item: i }),
                    _ => continue,
                };
                if let Some(prev) = origins.get(&name.text) {
                    let kind = self.globals.get(&name.text).map_or("an item", Global::kind);
                    self.push(
                        Diagnostic::error(Code::DuplicateName, format!("`{}` is defined twice", name.text))
                            .at(l.file, name.span, "defined again here")
                            .also(prev.file, prev.span, format!("first defined here, as {kind}"))
                            .hint("every system, network, planner, scenario and constant needs its own name"),
                    );
                    continue;
                }
                if crate::check::model::Func::from_name(&name.text).is_some() || name.text == "rule" {
                    self.push(
                        Diagnostic::error(Code::DuplicateName, format!("`{}` is a built-in name", name.text))
                            .at(l.file, name.span, "shadows a built-in")
                            .hint("choose another name"),
                    );
                    continue;
                }
                origins.insert(name.text.clone(), Origin { file: l.file, span: name.span });
                self.globals.insert(name.text.clone(), global);
                match global {
                    Global::System(_) => decls.systems.push((m, i)),
                    Global::Network(_) => decls.networks.push((m, i)),
                    Global::Planner(_) => decls.planners.push((m, i)),
                    Global::Scenario(_) => decls.scenarios.push((m, i)),
                    Global::Const { .. } => decls.consts.push(name.text.clone()),
                }
            }
        }
        decls
    }

    /// The folded value and unit of constant `name`, evaluating it on first use.
    pub(super) fn const_value(&mut self, name: &str) -> Option<(Bounds, Dim)> {
        match self.consts.get(name) {
            Some(ConstState::Done(v)) => return v.as_ref().map(|(v, d)| (v.bounds, *d)),
            Some(ConstState::InProgress) => return None,
            None => {}
        }
        let Some(Global::Const { module, item }) = self.globals.get(name).copied() else {
            return None;
        };
        let Some(Item::Const(c)) = self.item(module, item) else {
            return None;
        };
        let file = self.loaded[module].file;
        self.consts.insert(name.to_string(), ConstState::InProgress);
        let value = self.constant(file, &c.value, "a constant");
        let result = value.and_then(|(b, dim)| match &c.unit {
            Some(u) => {
                let want = Dim::Known(Unit::from_expr(u));
                if dim.fits(want) {
                    Some((b, want))
                } else {
                    self.unit_mismatch(file, c.value.span, dim, want, "the constant's declared unit");
                    None
                }
            }
            None => Some((b, dim)),
        });
        let folded = result.as_ref().map(|(v, d)| (v.bounds, *d));
        self.consts.insert(name.to_string(), ConstState::Done(result));
        folded
    }

    /// The exact value of constant `name`, once it has been folded (see
    /// [`Checker::const_value`]); `None` when it has none.
    pub(super) fn const_exact(&self, name: &str) -> Option<Exact> {
        match self.consts.get(name) {
            Some(ConstState::Done(Some((v, _)))) => v.exact.clone(),
            _ => None,
        }
    }

    /// Reports that a constant refers back to itself.
    pub(super) fn const_cycle(&mut self, file: crate::diag::FileId, span: crate::diag::Span, name: &str) {
        self.push(
            Diagnostic::error(Code::ConstCycle, format!("constant `{name}` is defined in terms of itself"))
                .at(file, span, "used here while it is being defined")
                .hint("give one of the constants in the cycle a plain value"),
        );
    }

    /// Reports an unknown name, suggesting the closest known one.
    pub(super) fn unknown(
        &mut self,
        file: crate::diag::FileId,
        span: crate::diag::Span,
        name: &str,
        what: &str,
        candidates: &[&str],
    ) {
        if self.broken.contains(name) {
            return;
        }
        let label = if what == "name" { "not declared here".to_string() } else { format!("no {what} of this name") };
        let mut d = Diagnostic::error(Code::UnknownName, format!("unknown {what} `{name}`")).at(file, span, label);
        if let Some(s) = did_you_mean(name, candidates.iter().copied()) {
            d = d.hint(format!("did you mean `{s}`?"));
        }
        self.push(d);
    }

    /// Names of every global of one kind, for suggestions.
    pub(super) fn global_names(&self, keep: fn(&Global) -> bool) -> Vec<String> {
        let mut v: Vec<String> = self.globals.iter().filter(|(_, g)| keep(g)).map(|(n, _)| n.clone()).collect();
        v.sort_unstable();
        v
    }

    /// Resolves an item reference of an expected kind (`planner P for SYSTEM`, ...).
    pub(super) fn resolve(
        &mut self,
        file: crate::diag::FileId,
        name: &crate::syntax::Name,
        what: &str,
        pick: fn(&Global) -> Option<usize>,
    ) -> Option<usize> {
        match self.globals.get(&name.text).copied() {
            Some(g) => {
                match pick(&g) {
                    Some(i) => Some(i),
                    None => {
                        self.push(
                            Diagnostic::error(Code::WrongKind, format!("`{}` is {}, not {what}", name.text, g.kind()))
                                .at(file, name.span, format!("expected {what}")),
                        );
                        None
                    }
                }
            }
            None => {
                let candidates: Vec<String> =
                    self.globals.iter().filter(|(_, g)| pick(g).is_some()).map(|(n, _)| n.clone()).collect();
                let refs: Vec<&str> = candidates.iter().map(String::as_str).collect();
                let what = what.trim_start_matches("a ").trim_start_matches("an ");
                self.unknown(file, name.span, &name.text, what, &refs);
                None
            }
        }
    }
}
