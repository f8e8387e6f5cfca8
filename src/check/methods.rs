//! `method` options of a verify block: the block's method and the per-network ones
//! (`method bernstein(degree 3) for mu`).

use super::Checker;
use super::model::Method;
use super::names::Global;
use super::verify::{DEFAULT_BERNSTEIN_DEGREE, DEFAULT_TAYLOR_ORDER};
use crate::diag::{Code, Diagnostic, FileId, Span, did_you_mean};
use crate::syntax::{MethodSyntax, Name};

/// The networks named by `method ... for` lines so far: model network index, where the
/// name was written, and the method (`None` when its parameter was invalid, already
/// reported).
#[derive(Default)]
pub(super) struct OwnMethods {
    entries: Vec<(usize, Span, Option<Method>)>,
}

impl OwnMethods {
    /// Records `net`'s method; a network named a second time is `E0706`.
    pub(super) fn note(&mut self, c: &mut Checker<'_>, file: FileId, net: usize, span: Span, m: Option<Method>) {
        if let Some((_, first, _)) = self.entries.iter().find(|(n, _, _)| *n == net) {
            let name = c.model.networks.get(net).map_or("?", |n| n.name.as_str()).to_string();
            c.push(
                Diagnostic::error(Code::NetworkMethodTwice, format!("network `{name}` is given a method twice"))
                    .at(file, span, "named again here")
                    .also(file, *first, "first named here")
                    .hint("name each network in one `method ... for` line"),
            );
            return;
        }
        self.entries.push((net, span, m));
    }

    /// The methods of the networks planner `planner` calls; a named network that it does
    /// not call is warned about (`W0003`) and dropped.
    pub(super) fn of_called(self, c: &mut Checker<'_>, file: FileId, planner: usize) -> Vec<(usize, Method)> {
        let mut called: Vec<usize> = Vec::new();
        c.model.planners[planner].control.clone().visit_nets(&mut |n| {
            if !called.contains(n) {
                called.push(*n);
            }
        });
        let mut out = Vec::new();
        for (net, span, m) in self.entries {
            if called.contains(&net) {
                out.extend(m.map(|m| (net, m)));
                continue;
            }
            let p = &c.model.planners[planner];
            let names: Vec<String> =
                called.iter().filter_map(|n| c.model.networks.get(*n)).map(|n| format!("`{}`", n.name)).collect();
            let hint = if names.is_empty() {
                format!("planner `{}` calls no network; remove the line", p.name)
            } else {
                format!("planner `{}` calls {}", p.name, names.join(", "))
            };
            let name = c.model.networks.get(net).map_or("?", |n| n.name.as_str());
            let d = Diagnostic::warning(
                Code::MethodForUncalled,
                format!("network `{name}` is given a method, but planner `{}` does not call it", p.name),
            )
            .at(file, span, "not called by this block's planner")
            .hint(hint);
            c.push(d);
        }
        out
    }
}

impl Checker<'_> {
    /// The method `m` names, with the default degree or order when none is written.
    pub(super) fn method_value(&mut self, file: FileId, m: &MethodSyntax) -> Option<Method> {
        match m {
            MethodSyntax::Interval => Some(Method::Interval),
            MethodSyntax::Bernstein(d) => {
                let degree = match d {
                    Some(e) => self.whole_number(file, e, "a Bernstein degree", 1, 12).map(|x| x as u32),
                    None => Some(DEFAULT_BERNSTEIN_DEGREE),
                };
                degree.map(|degree| Method::Bernstein { degree })
            }
            MethodSyntax::Taylor(o) => {
                let order = match o {
                    Some(e) => self.whole_number(file, e, "a Taylor order", 1, 12).map(|x| x as u32),
                    None => Some(DEFAULT_TAYLOR_ORDER),
                };
                order.map(|order| Method::Taylor { order })
            }
        }
    }

    /// The network a `method ... for` line names: `E0101` for an unknown name, `E0103`
    /// for another kind of item, both with the declared networks in a hint.
    pub(super) fn network_for_method(&mut self, file: FileId, name: &Name) -> Option<usize> {
        let nets = self.global_names(|g| matches!(g, Global::Network(_)));
        let listed = if nets.is_empty() {
            "`method ... for` names networks, and none is declared".to_string()
        } else {
            let shown: Vec<String> = nets.iter().take(12).map(|n| format!("`{n}`")).collect();
            let more = if nets.len() > shown.len() { ", ..." } else { "" };
            format!("declared networks: {}{more}", shown.join(", "))
        };
        let d = match self.globals.get(&name.text).copied() {
            Some(Global::Network(i)) => return Some(i),
            Some(g) => Diagnostic::error(Code::WrongKind, format!("`{}` is {}, not a network", name.text, g.kind()))
                .at(file, name.span, "expected a network"),
            None if self.broken.contains(&name.text) => return None,
            None => {
                let d = Diagnostic::error(Code::UnknownName, format!("unknown network `{}`", name.text)).at(
                    file,
                    name.span,
                    "no network of this name",
                );
                match did_you_mean(&name.text, nets.iter().map(String::as_str)) {
                    Some(s) => d.hint(format!("did you mean `{s}`?")),
                    None => d,
                }
            }
        };
        self.push(d.hint(listed));
        None
    }
}
