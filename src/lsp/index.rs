//! What every name in the loaded files refers to: definitions (with kind, detail and
//! doc) and references, found by walking the syntax trees the checker read.

use crate::check::Checked;
use crate::diag::{FileId, Span};
use crate::syntax::{self as ast, ExprKind, ImportTarget, Item, PlannerMember, ReachTime, ScenarioMember, SysMember};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DefKind {
    System,
    State,
    Input,
    Param,
    Network,
    Planner,
    Mode,
    Scenario,
    Set,
    Window,
    Const,
}

impl DefKind {
    pub fn word(self) -> &'static str {
        match self {
            DefKind::System => "system",
            DefKind::State => "state",
            DefKind::Input => "input",
            DefKind::Param => "param",
            DefKind::Network => "network",
            DefKind::Planner => "planner",
            DefKind::Mode => "mode",
            DefKind::Scenario => "scenario",
            DefKind::Set => "set",
            DefKind::Window => "window",
            DefKind::Const => "const",
        }
    }
}

#[derive(Debug, Clone)]
pub struct Def {
    pub name: String,
    pub kind: DefKind,
    pub file: FileId,
    /// The name where it is declared.
    pub span: Span,
    /// The whole declaration (for the outline).
    pub full: Span,
    /// The declaration's source line, e.g. `state p1: m`.
    pub detail: String,
    pub doc: Option<String>,
    /// The item that holds it (a system for states, a planner for modes).
    pub container: Option<usize>,
}

/// A use of a name, or a file path that can be followed.
#[derive(Debug, Clone)]
pub enum Target {
    Def(usize),
    File(std::path::PathBuf),
}

#[derive(Debug, Clone)]
pub struct Ref {
    pub file: FileId,
    pub span: Span,
    pub target: Target,
}

#[derive(Default)]
pub struct Index {
    pub defs: Vec<Def>,
    pub refs: Vec<Ref>,
}

impl Index {
    /// Builds the index of every file the check read.
    pub fn build(checked: &Checked, options: &crate::check::Options) -> Index {
        let modules: Vec<_> = checked
            .sources
            .ids()
            .map(|file| {
                let text = checked.sources.text(file);
                let path = std::path::PathBuf::from(checked.sources.name(file));
                (file, path, text, crate::syntax::parse_text(file, text))
            })
            .collect();
        let read: std::collections::HashSet<std::path::PathBuf> = modules.iter().map(|m| m.1.clone()).collect();
        let mut index = Index::default();
        for (file, _, text, module) in &modules {
            index.declare(*file, text, module);
        }
        for (file, path, _, module) in &modules {
            let dir = path.parent().map(std::path::Path::to_path_buf).unwrap_or_default();
            for item in &module.items {
                index.refs_of(*file, &dir, options, &read, item);
            }
        }
        index
    }

    /// The definition or reference under byte `offset` of `file`, as a target.
    pub fn at(&self, file: FileId, offset: usize) -> Option<(Span, Target)> {
        let hit = |s: &Span| s.start <= offset && offset <= s.end;
        if let Some(r) = self.refs.iter().find(|r| r.file == file && hit(&r.span)) {
            return Some((r.span, r.target.clone()));
        }
        let d = self.defs.iter().position(|d| d.file == file && hit(&d.span))?;
        Some((self.defs[d].span, Target::Def(d)))
    }

    fn push(&mut self, d: Def) -> usize {
        self.defs.push(d);
        self.defs.len() - 1
    }

    fn declare(&mut self, file: FileId, text: &str, module: &crate::syntax::Module) {
        let line = |s: Span| -> String {
            let start = text[..s.start.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
            let rest = &text[start..];
            let end = rest.find('\n').unwrap_or(rest.len());
            let l = rest[..end].trim();
            l.split("//").next().unwrap_or(l).trim().trim_end_matches('{').trim().to_string()
        };
        let doc = |s: Span| module.doc_for(text, s);
        for item in &module.items {
            let (name, kind) = match item {
                Item::System(s) => (&s.name, DefKind::System),
                Item::Network(n) => (&n.name, DefKind::Network),
                Item::Planner(p) => (&p.name, DefKind::Planner),
                Item::Scenario(s) => (&s.name, DefKind::Scenario),
                Item::Const(c) => (&c.name, DefKind::Const),
                _ => continue,
            };
            let full = item.span();
            let parent = self.push(Def {
                name: name.text.clone(),
                kind,
                file,
                span: name.span,
                full,
                detail: line(full),
                doc: doc(full),
                container: None,
            });
            let child = |this: &mut Index, n: &ast::Name, kind: DefKind, full: Span| {
                this.push(Def {
                    name: n.text.clone(),
                    kind,
                    file,
                    span: n.span,
                    full,
                    detail: line(full),
                    doc: doc(full),
                    container: Some(parent),
                });
            };
            match item {
                Item::System(s) => {
                    for m in &s.members {
                        match m {
                            SysMember::State { name, span, .. } => child(self, name, DefKind::State, *span),
                            SysMember::Input { name, span, .. } => child(self, name, DefKind::Input, *span),
                            SysMember::Param { name, span, .. } | SysMember::Disturbance { name, span, .. } => {
                                child(self, name, DefKind::Param, *span)
                            }
                            SysMember::Der { .. } => {}
                        }
                    }
                }
                Item::Planner(p) => {
                    for m in &p.members {
                        if let PlannerMember::Mode(mode) = m {
                            child(self, &mode.name, DefKind::Mode, mode.span);
                        }
                    }
                }
                Item::Scenario(s) => {
                    for m in &s.members {
                        match m {
                            ScenarioMember::Unsafe { set, .. } | ScenarioMember::Goal(set) => {
                                child(self, &set.name, DefKind::Set, set.span)
                            }
                            ScenarioMember::Reach { set, .. } => child(self, &set.name, DefKind::Set, set.span),
                            ScenarioMember::Window { name, span, .. } => child(self, name, DefKind::Window, *span),
                            _ => {}
                        }
                    }
                }
                _ => {}
            }
        }
    }

    fn global(&self, name: &str) -> Option<usize> {
        self.defs.iter().position(|d| d.container.is_none() && d.name == name)
    }

    fn member(&self, container: Option<usize>, name: &str) -> Option<usize> {
        let c = container?;
        self.defs.iter().position(|d| d.container == Some(c) && d.name == name)
    }

    fn link(&mut self, file: FileId, name: &ast::Name, def: Option<usize>) {
        if let Some(d) = def {
            self.refs.push(Ref { file, span: name.span, target: Target::Def(d) });
        }
    }

    /// A name inside an item of system `sys`: a member of the system, else a global.
    fn link_var(&mut self, file: FileId, sys: Option<usize>, name: &ast::Name) {
        let d = self.member(sys, &name.text).or_else(|| self.global(&name.text));
        self.link(file, name, d);
    }

    fn expr(&mut self, file: FileId, sys: Option<usize>, e: &ast::Expr) {
        match &e.kind {
            ExprKind::Num(_) => {}
            ExprKind::Var(n) => self.link_var(file, sys, n),
            ExprKind::Neg(a) => self.expr(file, sys, a),
            ExprKind::Bin(_, a, b) | ExprKind::Index(a, b) => {
                self.expr(file, sys, a);
                self.expr(file, sys, b);
            }
            ExprKind::Call(f, args) => {
                let d = self.global(&f.text);
                self.link(file, f, d);
                args.iter().for_each(|a| self.expr(file, sys, a));
            }
            ExprKind::If(arms, otherwise) => {
                for (c, v) in arms {
                    self.condition(file, sys, c);
                    self.expr(file, sys, v);
                }
                self.expr(file, sys, otherwise);
            }
        }
    }

    fn comparison(&mut self, file: FileId, sys: Option<usize>, c: &ast::Comparison) {
        c.operands.iter().for_each(|e| self.expr(file, sys, e));
    }

    fn condition(&mut self, file: FileId, sys: Option<usize>, c: &ast::Condition) {
        match c {
            ast::Condition::Cmp(cmp) => self.comparison(file, sys, cmp),
            ast::Condition::Not(inner, _) => self.condition(file, sys, inner),
            ast::Condition::And(parts, _) | ast::Condition::Or(parts, _) => {
                parts.iter().for_each(|p| self.condition(file, sys, p))
            }
        }
    }

    /// `read`: the paths of the files the check read, to tell which candidate of an
    /// import (`Options::import_candidates`) it found.
    fn refs_of(
        &mut self,
        file: FileId,
        dir: &std::path::Path,
        options: &crate::check::Options,
        read: &std::collections::HashSet<std::path::PathBuf>,
        item: &Item,
    ) {
        match item {
            Item::Import(i) => {
                let span = match &i.target {
                    ImportTarget::Path(s) => s.span,
                    ImportTarget::Std(parts) => {
                        parts.first().map_or(i.span, |f| f.span.to(parts[parts.len() - 1].span))
                    }
                };
                let candidates = options.import_candidates(dir, &i.target);
                let Some(path) = candidates.iter().find(|p| read.contains(*p)).or(candidates.first()) else { return };
                self.refs.push(Ref { file, span, target: Target::File(path.clone()) });
            }
            Item::Const(c) => self.expr(file, None, &c.value),
            Item::Network(n) => {
                let path = crate::check::files::normalise(&dir.join(&n.path.value));
                self.refs.push(Ref { file, span: n.path.span, target: Target::File(path) });
            }
            Item::System(s) => {
                let sys = self.global(&s.name.text);
                for m in &s.members {
                    match m {
                        SysMember::Der { name, value, .. } => {
                            self.link_var(file, sys, name);
                            self.expr(file, sys, value);
                        }
                        SysMember::Input { bounds: Some(b), .. } => {
                            self.expr(file, sys, &b.lo);
                            self.expr(file, sys, &b.hi);
                        }
                        SysMember::Param { range, .. } | SysMember::Disturbance { range, .. } => {
                            self.expr(file, sys, &range.lo);
                            self.expr(file, sys, &range.hi);
                        }
                        _ => {}
                    }
                }
            }
            Item::Planner(p) => {
                let sys = self.global(&p.system.text);
                self.link(file, &p.system, sys);
                let me = self.global(&p.name.text);
                for m in &p.members {
                    match m {
                        PlannerMember::Every(e, _) => self.expr(file, sys, e),
                        PlannerMember::Noise { range, .. } => {
                            self.expr(file, sys, &range.lo);
                            self.expr(file, sys, &range.hi);
                        }
                        PlannerMember::Assign(a) => {
                            self.link_var(file, sys, &a.target);
                            self.expr(file, sys, &a.value);
                        }
                        PlannerMember::Trigger(t) => {
                            if let ast::TriggerKind::Every(e) = &t.kind {
                                self.expr(file, sys, e);
                            }
                        }
                        PlannerMember::Mode(mode) => {
                            for a in &mode.assigns {
                                self.link_var(file, sys, &a.target);
                                self.expr(file, sys, &a.value);
                            }
                        }
                        PlannerMember::Behavior(b) => {
                            if let Some(call) = &b.source {
                                match &call.head {
                                    ast::CallHead::Name(n) => {
                                        let d = self.global(&n.text);
                                        self.link(file, n, d);
                                    }
                                    ast::CallHead::Switch { nets, index, .. } => {
                                        for n in nets {
                                            let d = self.global(&n.text);
                                            self.link(file, n, d);
                                        }
                                        self.expr(file, sys, index);
                                    }
                                }
                                call.args.iter().for_each(|a| self.expr(file, sys, a));
                            }
                            let modes: Vec<&ast::Name> = match &b.select {
                                ast::ModeSelect::Rules(rules) => {
                                    for r in rules {
                                        if let Some(c) = &r.condition {
                                            self.condition(file, sys, c);
                                        }
                                    }
                                    rules.iter().map(|r| &r.mode).collect()
                                }
                                ast::ModeSelect::Argmax(names) => names.iter().collect(),
                            };
                            for n in modes {
                                let d = self.member(me, &n.text);
                                self.link(file, n, d);
                            }
                        }
                    }
                }
            }
            Item::Scenario(s) => {
                let sys = self.global(&s.system.text);
                self.link(file, &s.system, sys);
                for m in &s.members {
                    match m {
                        ScenarioMember::Initial(entries, _) => {
                            for e in entries {
                                self.link_var(file, sys, &e.state);
                                match &e.value {
                                    ast::InitValue::In(i) => {
                                        self.expr(file, sys, &i.lo);
                                        self.expr(file, sys, &i.hi);
                                    }
                                    ast::InitValue::Eq(v) => self.expr(file, sys, v),
                                }
                            }
                        }
                        ScenarioMember::At { clock, time, assigns, .. } => {
                            self.link_var(file, sys, clock);
                            self.expr(file, sys, time);
                            for a in assigns {
                                self.link_var(file, sys, &a.target);
                                self.expr(file, sys, &a.value);
                            }
                        }
                        ScenarioMember::Unsafe { set, during } => {
                            set.constraints.iter().for_each(|c| self.comparison(file, sys, c));
                            if let Some(d) = during {
                                self.expr(file, sys, &d.window.lo);
                                self.expr(file, sys, &d.window.hi);
                            }
                        }
                        ScenarioMember::Goal(set) => set.constraints.iter().for_each(|c| self.comparison(file, sys, c)),
                        ScenarioMember::Reach { set, time } => {
                            set.constraints.iter().for_each(|c| self.comparison(file, sys, c));
                            match time {
                                ReachTime::At(t) => self.expr(file, sys, t),
                                ReachTime::During(d) => {
                                    self.expr(file, sys, &d.window.lo);
                                    self.expr(file, sys, &d.window.hi);
                                }
                            }
                        }
                        ScenarioMember::Horizon(e, _) => self.expr(file, sys, e),
                        ScenarioMember::Window { var, range, avoid, .. } => {
                            self.link_var(file, sys, var);
                            self.expr(file, sys, &range.lo);
                            self.expr(file, sys, &range.hi);
                            avoid.iter().for_each(|c| self.comparison(file, sys, c));
                        }
                    }
                }
            }
            Item::Verify(v) => {
                let p = self.global(&v.planner.text);
                self.link(file, &v.planner, p);
                let s = self.global(&v.scenario.text);
                self.link(file, &v.scenario, s);
                for o in &v.options {
                    if let ast::VerifyOption::Method(_, nets, _) = o {
                        for n in nets {
                            let d = self.global(&n.text);
                            self.link(file, n, d);
                        }
                    }
                }
            }
            Item::Train(t) => {
                for n in [&t.target, &t.expert].into_iter().chain(&t.scenarios) {
                    let d = self.global(&n.text);
                    self.link(file, n, d);
                }
            }
        }
    }
}
