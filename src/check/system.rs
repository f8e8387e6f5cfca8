//! `system` items: states, inputs with bounds, parameters, and one `der` per state.

use super::exact::Value;
use super::expr::Scope;
use super::model::{Bounds, InputVar, ParamVar, Range, System, Var};
use super::units::{Dim, Unit};
use super::{At, Checker};
use crate::diag::{Code, Diagnostic, FileId};
use crate::syntax::{self as ast, SysMember};
use std::collections::HashMap;

impl Checker<'_> {
    pub(super) fn check_system(&mut self, at: At<ast::System>) {
        let s = at.item;
        let file = at.file;
        let mut sys = System {
            name: s.name.text.clone(),
            doc: self.doc(at.loaded, s.span),
            states: Vec::new(),
            inputs: Vec::new(),
            params: Vec::new(),
            disturbances: Vec::new(),
            flow: Vec::new(),
            origin: at.origin(s.name.span),
        };
        let mut seen: HashMap<&str, crate::diag::Span> = HashMap::new();
        // Declarations first, so a `der` may use a name declared after it.
        for m in &s.members {
            let (name, unit) = match m {
                SysMember::State { name, unit, .. }
                | SysMember::Input { name, unit, .. }
                | SysMember::Param { name, unit, .. }
                | SysMember::Disturbance { name, unit, .. } => (name, unit),
                SysMember::Der { .. } => continue,
            };
            if let Some(prev) = seen.get(name.text.as_str()) {
                self.push(
                    Diagnostic::error(
                        Code::DuplicateName,
                        format!("`{}` is declared twice in `{}`", name.text, s.name.text),
                    )
                    .at(file, name.span, "declared again here")
                    .also(file, *prev, "first declared here"),
                );
                continue;
            }
            if self.globals.contains_key(&name.text) {
                self.push(
                    Diagnostic::error(
                        Code::DuplicateName,
                        format!("`{}` is already the name of a global item", name.text),
                    )
                    .at(file, name.span, "clashes with a global name")
                    .hint("states, inputs, parameters and disturbances need names of their own"),
                );
            }
            seen.insert(&name.text, name.span);
            let var = Var {
                name: name.text.clone(),
                unit: unit.as_ref().map(Unit::from_expr),
                doc: self.doc(at.loaded, m_span(m)),
                origin: at.origin(name.span),
            };
            match m {
                SysMember::State { .. } => sys.states.push(var),
                SysMember::Input { bounds, .. } => {
                    let bounds = bounds.as_ref().and_then(|b| self.interval(file, b, var.unit, "input bounds"));
                    sys.inputs.push(InputVar { var, bounds });
                }
                SysMember::Param { range, .. } => {
                    let r = self.interval(file, range, var.unit, "a parameter range");
                    sys.params.push(ParamVar { var, range: r.unwrap_or(Range::point(Bounds::point(0.0))) });
                }
                SysMember::Disturbance { range, .. } => {
                    let r = self.interval(file, range, var.unit, "a disturbance range");
                    sys.disturbances.push(ParamVar { var, range: r.unwrap_or(Range::point(Bounds::point(0.0))) });
                }
                SysMember::Der { .. } => {}
            }
        }
        sys.flow = vec![None; sys.states.len()];
        let index = self.model.systems.len();
        self.model.systems.push(sys);

        let scope =
            Scope { inputs: true, disturbances: true, ..Scope::system(file, index, "a derivative", Code::WrongKind) };
        let mut der_at: HashMap<usize, crate::diag::Span> = HashMap::new();
        for m in &s.members {
            let SysMember::Der { name, value, span } = m else {
                continue;
            };
            let lowered = self.lower(value, &scope);
            let Some(i) = self.model.systems[index].states.iter().position(|v| v.name == name.text) else {
                let candidates: Vec<String> = self.model.systems[index].states.iter().map(|v| v.name.clone()).collect();
                let is_other = seen.contains_key(name.text.as_str());
                let mut d = Diagnostic::error(
                    Code::DerOfNonState,
                    format!("`der {}`: `{}` is not a state", name.text, name.text),
                )
                .at(
                    file,
                    name.span,
                    if is_other { "an input, parameter or disturbance, not a state" } else { "no state of this name" },
                );
                if let Some(c) = crate::diag::did_you_mean(&name.text, candidates.iter().map(String::as_str)) {
                    d = d.hint(format!("did you mean `{c}`?"));
                }
                self.push(d);
                continue;
            };
            if let Some(prev) = der_at.get(&i) {
                self.push(
                    Diagnostic::error(Code::DuplicateDer, format!("state `{}` has two derivatives", name.text))
                        .at(file, *span, "second `der` here")
                        .also(file, *prev, "first `der` here")
                        .hint("each state has exactly one `der`"),
                );
                continue;
            }
            der_at.insert(i, *span);
            let Some((ir, dim)) = lowered else { continue };
            let state_unit = self.model.systems[index].states[i].unit;
            if let Some(u) = state_unit {
                let want = Dim::Known(u / Unit::SECOND);
                if !dim.fits(want) {
                    self.unit_mismatch(
                        file,
                        value.span,
                        dim,
                        want,
                        &format!("`der {}` (the unit of `{}` per second)", name.text, name.text),
                    );
                }
            }
            self.model.systems[index].flow[i] = Some(ir);
        }
        let missing: Vec<(String, crate::diag::Span)> = self.model.systems[index]
            .states
            .iter()
            .enumerate()
            .filter(|(i, _)| !der_at.contains_key(i))
            .map(|(_, v)| (v.name.clone(), v.origin.span))
            .collect();
        for (name, span) in missing {
            self.push(
                Diagnostic::error(Code::MissingDer, format!("state `{name}` has no derivative"))
                    .at(file, span, "declared here")
                    .hint(format!(
                        "add `der {name} = ...` to `{}` (write `der {name} = 0` for a constant)",
                        s.name.text
                    )),
            );
        }
    }

    /// An interval of constants, ordered and finite, in `unit` when one is given.
    pub(super) fn interval(
        &mut self,
        file: FileId,
        i: &ast::Interval,
        unit: Option<Unit>,
        what: &'static str,
    ) -> Option<Range> {
        self.interval_ends(file, i, unit, what).map(|[lo, hi]| Range { lo: lo.bounds, hi: hi.bounds })
    }

    /// [`Checker::interval`] with the exact values of its ends. The ends are ordered
    /// exactly when both are exact; otherwise the interval must be provably non-empty
    /// (`lo.hi <= hi.lo`), since the engine would analyse a set that may be empty.
    pub(super) fn interval_ends(
        &mut self,
        file: FileId,
        i: &ast::Interval,
        unit: Option<Unit>,
        what: &'static str,
    ) -> Option<[Value; 2]> {
        let lo = self.constant(file, &i.lo, what);
        let hi = self.constant(file, &i.hi, what);
        let ((lo, dlo), (hi, dhi)) = (lo?, hi?);
        let want = unit.map_or(Dim::Free, Dim::Known);
        for (d, e) in [(dlo, &i.lo), (dhi, &i.hi)] {
            if !d.fits(want) {
                self.unit_mismatch(file, e.span, d, want, what);
                return None;
            }
        }
        match lo.above(&hi) {
            Some(false) => Some([lo, hi]),
            Some(true) => {
                self.push(
                    Diagnostic::error(Code::BadInterval, "interval is empty: its lower end is above its upper end")
                        .at(file, i.span, "empty interval")
                        .hint("write `[lo, hi]` with lo <= hi"),
                );
                None
            }
            None => {
                self.push(
                    Diagnostic::error(
                        Code::BadInterval,
                        "interval may be empty: its ends are equal up to rounding and cannot be ordered exactly",
                    )
                    .at(file, i.span, "ends not ordered exactly")
                    .note(NOT_EXACT)
                    .hint("write the ends with decimals, so that their order is decided exactly"),
                );
                None
            }
        }
    }
}

/// Why a constant has no exact value, for notes.
pub(super) const NOT_EXACT: &str = "decimals (of up to 800 digits, within 10^±400) and their `+ - * /`, whole powers, \
     `abs`, `min`, `max` and `clamp` are exact; `sin`, `cos`, `exp`, `tanh` and `sqrt` are not";

fn m_span(m: &SysMember) -> crate::diag::Span {
    match m {
        SysMember::State { span, .. }
        | SysMember::Input { span, .. }
        | SysMember::Param { span, .. }
        | SysMember::Disturbance { span, .. }
        | SysMember::Der { span, .. } => *span,
    }
}
