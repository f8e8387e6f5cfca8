//! `network` items: the file is read (all four formats), its shape recorded for the
//! arity checks, and its content hashed so a plan names exactly these weights.

use super::files::{io_words, normalise};
use super::model::Network;
use super::netfile::{self, Activation, NetFormat, ReachnnActivation};
use super::{At, Checker};
use crate::diag::{Code, Diagnostic};
use crate::syntax::{self as ast, NetOption};
use sha2::{Digest, Sha256};

/// What reading one network file gave: the network and its SHA-256, or why not.
pub(super) type NetRead = Result<(netfile::NetFile, String), NetFailure>;

/// Why a network file could not be used.
#[derive(Debug, Clone)]
pub(super) struct NetFailure {
    /// The file could not be read at all (else: it was read and is malformed).
    unreadable: bool,
    message: String,
    hint: Option<String>,
}

impl Checker<'_> {
    pub(super) fn check_network(&mut self, at: At<ast::Network>) {
        let n = at.item;
        let file = at.file;
        let mut format = None;
        let mut format_span = n.span;
        let mut activation: Option<(ReachnnActivation, crate::diag::Span)> = None;
        let mut ok = true;
        for o in &n.options {
            match o {
                NetOption::Format(f, span) => {
                    if format.is_some() {
                        self.duplicate_option(file, *span, "format");
                    }
                    format_span = *span;
                    format = match f.text.as_str() {
                        "json" => Some(NetFormat::Json),
                        "polar" => Some(NetFormat::Polar),
                        "reachnn" => Some(NetFormat::Reachnn),
                        "onnx" => Some(NetFormat::Onnx),
                        other => {
                            self.push(
                                Diagnostic::error(Code::UnknownOption, format!("unknown network format `{other}`"))
                                    .at(file, f.span, "not a format")
                                    .hint("formats: json, polar, reachnn, onnx"),
                            );
                            ok = false;
                            None
                        }
                    };
                }
                NetOption::Activation(words, span) => {
                    if activation.is_some() {
                        self.duplicate_option(file, *span, "activation");
                    }
                    match self.reachnn_activation(file, words) {
                        Some(a) => activation = Some((a, *span)),
                        None => ok = false,
                    }
                }
            }
        }
        let format = format.unwrap_or_else(|| netfile::format_from_path(&n.path.value));
        match (format, activation) {
            (NetFormat::Reachnn, None) if ok => {
                self.push(
                    Diagnostic::error(Code::NetworkOptions, "a ReachNN network file has no activation lines")
                        .at(file, format_span, "no `activation` given")
                        .hint("say which: `{ format reachnn; activation relu }` (or relu_tanh, [relu, tanh], ...)"),
                );
                ok = false;
            }
            (f, Some((_, span))) if f != NetFormat::Reachnn => {
                self.push(
                    Diagnostic::error(Code::NetworkOptions, "`activation` is only for the ReachNN format")
                        .at(file, span, "this file carries its own activations")
                        .hint("remove it, or add `format reachnn` if the file has no activation lines"),
                );
                ok = false;
            }
            _ => {}
        }
        let path = normalise(&at.loaded.dir().join(&n.path.value));
        let read = if ok { Some(self.read_net(&path, format, activation.map(|a| a.0))) } else { None };
        let (inputs, outputs, activations, sha256) = match read {
            Some(Ok((net, sha))) => (net.inputs, net.outputs(), net.layers.iter().map(|l| l.activation).collect(), sha),
            Some(Err(failure)) => {
                let code = if failure.unreadable { Code::NetworkFile } else { Code::NetworkMalformed };
                let mut d = Diagnostic::error(code, format!("network `{}`: {}", n.name.text, failure.message)).at(
                    file,
                    n.path.span,
                    format!("`{}`", path.display()),
                );
                if let Some(h) = failure.hint {
                    d = d.hint(h);
                }
                if code == Code::NetworkFile {
                    d = d.hint("network paths are relative to the spec file");
                }
                self.push(d);
                (0, 0, Vec::new(), String::new())
            }
            None => (0, 0, Vec::new(), String::new()),
        };
        let ok = !sha256.is_empty();
        self.model.networks.push(Network {
            name: n.name.text.clone(),
            doc: self.doc(at.loaded, n.span),
            path: path.display().to_string(),
            sha256,
            format,
            inputs,
            outputs,
            activations,
            origin: at.origin(n.name.span),
            ok,
        });
    }

    fn read_net(&mut self, path: &std::path::Path, format: NetFormat, act: Option<ReachnnActivation>) -> NetRead {
        if let Some(r) = self.net_files.get(path) {
            return r.clone();
        }
        let result = match self.files.read(path) {
            Err(e) => Err(NetFailure {
                unreadable: true,
                message: format!("cannot read the file: {}", io_words(&e)),
                hint: None,
            }),
            Ok(bytes) => {
                let sha = Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect::<String>();
                netfile::read_network(&bytes, format, act).map(|n| (n, sha)).map_err(|e| NetFailure {
                    unreadable: false,
                    message: match &e.location {
                        Some(loc) => format!("{loc}: {}", e.message),
                        None => e.message.clone(),
                    },
                    hint: e.hint,
                })
            }
        };
        self.net_files.insert(path.to_path_buf(), result.clone());
        result
    }

    fn reachnn_activation(&mut self, file: crate::diag::FileId, words: &[ast::Name]) -> Option<ReachnnActivation> {
        let parsed = match words {
            [w] => ReachnnActivation::from_word(&w.text),
            [h, o] => Activation::from_word(&h.text)
                .zip(Activation::from_word(&o.text))
                .map(|(hidden, output)| ReachnnActivation { hidden, output }),
            _ => None,
        };
        if parsed.is_none() {
            let span = words.first().map(|w| w.span.to(words[words.len() - 1].span)).unwrap_or_default();
            self.push(
                Diagnostic::error(
                    Code::UnknownOption,
                    format!(
                        "unknown activation `{}`",
                        words.iter().map(|w| w.text.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                )
                    .at(file, span, "not an activation")
                    .hint("write relu, tanh, sigmoid or linear for every layer, `relu_tanh` (hidden relu, output tanh), or `[relu, tanh]`"),
            );
        }
        parsed
    }

    pub(super) fn duplicate_option(&mut self, file: crate::diag::FileId, span: crate::diag::Span, what: &str) {
        self.push(
            Diagnostic::error(Code::DuplicateOption, format!("`{what}` is given twice"))
                .at(file, span, "given again here")
                .hint("keep one"),
        );
    }
}
