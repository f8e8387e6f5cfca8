//! `hnnc lsp`: a language server over stdio. Full-document sync; on every open and change
//! the checker runs on the unsaved text (imports read from open buffers first, then the
//! disk) and its diagnostics are published, also for the open files that import it;
//! hover, go to definition, the outline, completion, semantic tokens, quick fixes and
//! rename come from an index of the same files.
//!
//! Invariant: never crashes on a document, whatever it holds; answers `shutdown`/`exit`.

mod complete;
mod convert;
mod fix;
mod index;
mod lex;
mod position;
mod rename;
mod tokens;

use crate::check::{self, Checked, DiskFiles, MemFiles, Options};
use index::{DefKind, Index, Target};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types::notification::{
    DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, Notification as _, PublishDiagnostics,
};
use lsp_types::request::{
    CodeActionRequest, Completion, DocumentSymbolRequest, GotoDefinition, HoverRequest, PrepareRenameRequest, Rename,
    Request as _, SemanticTokensFullRequest,
};
use lsp_types::{
    CodeActionProviderCapability, CompletionOptions, CompletionResponse, DocumentSymbol, DocumentSymbolResponse,
    GotoDefinitionResponse, Hover, HoverContents, HoverProviderCapability, InitializeResult, Location, MarkupContent,
    MarkupKind, OneOf, PrepareRenameResponse, PublishDiagnosticsParams, RenameOptions, SemanticTokens,
    SemanticTokensFullOptions, SemanticTokensOptions, SemanticTokensResult, SemanticTokensServerCapabilities,
    ServerCapabilities, ServerInfo, SymbolKind, TextDocumentSyncCapability, TextDocumentSyncKind, TextEdit, Uri,
    WorkspaceEdit,
};
use position::LineIndex;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Runs the server on stdin/stdout until the client says `exit`.
pub fn run_stdio(options: Options) -> Result<(), String> {
    let (conn, threads) = Connection::stdio();
    serve(&conn, with_std_files(options))?;
    drop(conn);
    threads.join().map_err(|e| e.to_string())
}

/// One open document and the last analysis of it.
struct Doc {
    text: String,
    analysis: Option<(Checked, Index)>,
}

struct Server<'c> {
    conn: &'c Connection,
    docs: HashMap<String, Doc>,
    options: Options,
}

/// Editors open files, not text compiled into hnnc: unless `HNN_STDLIB` names a folder,
/// the standard modules are written to a cache folder (`$XDG_CACHE_HOME/hnnc/std-VERSION`,
/// else `~/.cache/...`) that the server reads them from, so go to definition into `std`
/// lands in a real file. When that fails they keep their virtual `<std>/` paths:
/// checking, hover and completion still work, only opening them does not.
fn with_std_files(mut options: Options) -> Options {
    if options.stdlib.is_none()
        && let Some(dir) = std_cache_dir()
        && let Ok(dir) = check::stdlib::materialise(&dir)
    {
        options.stdlib = Some(dir);
    }
    options
}

fn std_cache_dir() -> Option<PathBuf> {
    let absolute = |v: std::ffi::OsString| Some(PathBuf::from(v)).filter(|p| p.is_absolute());
    let base = std::env::var_os("XDG_CACHE_HOME")
        .and_then(absolute)
        .or_else(|| std::env::var_os("HOME").and_then(absolute).map(|h| h.join(".cache")))?;
    Some(base.join("hnnc").join(format!("std-{}", env!("CARGO_PKG_VERSION"))))
}

/// Serves one connection: the initialize handshake, then requests until shutdown.
pub fn serve(conn: &Connection, options: Options) -> Result<(), String> {
    let caps = ServerCapabilities {
        text_document_sync: Some(TextDocumentSyncCapability::Kind(TextDocumentSyncKind::FULL)),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        document_symbol_provider: Some(OneOf::Left(true)),
        completion_provider: Some(CompletionOptions {
            trigger_characters: Some(vec![".".into()]),
            ..CompletionOptions::default()
        }),
        semantic_tokens_provider: Some(SemanticTokensServerCapabilities::SemanticTokensOptions(
            SemanticTokensOptions {
                legend: tokens::legend(),
                full: Some(SemanticTokensFullOptions::Bool(true)),
                ..SemanticTokensOptions::default()
            },
        )),
        code_action_provider: Some(CodeActionProviderCapability::Simple(true)),
        rename_provider: Some(OneOf::Right(RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: Default::default(),
        })),
        ..ServerCapabilities::default()
    };
    let init = InitializeResult {
        capabilities: caps,
        server_info: Some(ServerInfo { name: "hnnc".into(), version: Some(env!("CARGO_PKG_VERSION").into()) }),
    };
    let (id, _params) = conn.initialize_start().map_err(|e| e.to_string())?;
    let init = serde_json::to_value(init).map_err(|e| e.to_string())?;
    conn.initialize_finish(id, init).map_err(|e| e.to_string())?;
    let mut server = Server { conn, docs: HashMap::new(), options };
    for msg in &conn.receiver {
        match msg {
            Message::Request(req) => {
                if conn.handle_shutdown(&req).map_err(|e| e.to_string())? {
                    return Ok(());
                }
                let resp = server.request(req);
                conn.sender.send(Message::Response(resp)).map_err(|e| e.to_string())?;
            }
            Message::Notification(n) => server.notification(n),
            Message::Response(_) => {}
        }
    }
    Ok(())
}

impl Server<'_> {
    fn notification(&mut self, n: Notification) {
        match n.method.as_str() {
            DidOpenTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp_types::DidOpenTextDocumentParams>(n.params) {
                    let uri = p.text_document.uri.as_str().to_string();
                    self.docs.insert(uri.clone(), Doc { text: p.text_document.text, analysis: None });
                    self.analyse(&uri);
                }
            }
            DidChangeTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp_types::DidChangeTextDocumentParams>(n.params) {
                    let uri = p.text_document.uri.as_str().to_string();
                    if let (Some(doc), Some(change)) = (self.docs.get_mut(&uri), p.content_changes.into_iter().last()) {
                        doc.text = change.text;
                    }
                    self.analyse(&uri);
                }
            }
            DidCloseTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp_types::DidCloseTextDocumentParams>(n.params) {
                    let uri = p.text_document.uri.as_str().to_string();
                    self.docs.remove(&uri);
                    self.publish(p.text_document.uri, Vec::new());
                    // Its importers now read it from the disk.
                    self.analyse_importers(&uri);
                }
            }
            _ => {}
        }
    }

    /// Checks the document, then the open documents that import it (their diagnostics
    /// and indexes depend on its text).
    fn analyse(&mut self, uri: &str) {
        self.analyse_one(uri);
        self.analyse_importers(uri);
    }

    fn analyse_importers(&mut self, uri: &str) {
        let Some(path) = convert::uri_to_path(uri).map(|p| crate::check::files::normalise(&p)) else { return };
        let reads = |c: &Checked| c.sources.ids().any(|f| Path::new(c.sources.name(f)) == path);
        let importers: Vec<String> = self
            .docs
            .iter()
            .filter(|(u, d)| u.as_str() != uri && d.analysis.as_ref().is_some_and(|(c, _)| reads(c)))
            .map(|(u, _)| u.clone())
            .collect();
        for u in importers {
            self.analyse_one(&u);
        }
    }

    /// Checks the document with every open buffer overlaid on the disk, and publishes.
    fn analyse_one(&mut self, uri: &str) {
        let Some(path) = convert::uri_to_path(uri) else { return };
        let disk = DiskFiles;
        let mut files = MemFiles::over(&disk);
        for (u, d) in &self.docs {
            if let Some(p) = convert::uri_to_path(u) {
                files.insert(p, d.text.clone());
            }
        }
        let checked = check::check_file(&path, &files, &self.options);
        let index = Index::build(&checked, &self.options);
        let diagnostics = convert::diagnostics(&checked, checked.root);
        if let Ok(u) = uri.parse::<Uri>() {
            self.publish(u, diagnostics);
        }
        if let Some(doc) = self.docs.get_mut(uri) {
            doc.analysis = Some((checked, index));
        }
    }

    fn publish(&self, uri: Uri, diagnostics: Vec<lsp_types::Diagnostic>) {
        let params = PublishDiagnosticsParams { uri, diagnostics, version: None };
        let _ =
            self.conn.sender.send(Message::Notification(Notification::new(PublishDiagnostics::METHOD.into(), params)));
    }

    fn request(&mut self, req: Request) -> Response {
        let id = req.id.clone();
        let params = req.params;
        let result = match req.method.as_str() {
            HoverRequest::METHOD => {
                answer(params, |p: lsp_types::HoverParams| Ok(self.hover(&p.text_document_position_params)))
            }
            GotoDefinition::METHOD => answer(params, |p: lsp_types::GotoDefinitionParams| {
                Ok(self.definition(&p.text_document_position_params))
            }),
            DocumentSymbolRequest::METHOD => {
                answer(params, |p: lsp_types::DocumentSymbolParams| Ok(self.symbols(p.text_document.uri.as_str())))
            }
            Completion::METHOD => answer(params, |p: lsp_types::CompletionParams| {
                Ok(self.completion(&p.text_document_position).map(CompletionResponse::Array))
            }),
            SemanticTokensFullRequest::METHOD => answer(params, |p: lsp_types::SemanticTokensParams| {
                Ok(self.semantic_tokens(p.text_document.uri.as_str()))
            }),
            CodeActionRequest::METHOD => {
                answer(params, |p: lsp_types::CodeActionParams| Ok(self.code_actions(&p.text_document.uri, p.range)))
            }
            PrepareRenameRequest::METHOD => {
                answer(params, |p: lsp_types::TextDocumentPositionParams| self.prepare_rename(&p))
            }
            Rename::METHOD => answer(params, |p: lsp_types::RenameParams| self.rename(&p)),
            _ => {
                return Response::new_err(
                    id,
                    ErrorCode::MethodNotFound as i32,
                    format!("unknown method {}", req.method),
                );
            }
        };
        match result {
            Ok(v) => Response::new_ok(id, v),
            Err((code, e)) => Response::new_err(id, code as i32, e),
        }
    }

    /// The analysis of a document and the target under a position in it.
    fn target_at(
        &self,
        p: &lsp_types::TextDocumentPositionParams,
    ) -> Option<(&Checked, &Index, lsp_types::Range, Target)> {
        let doc = self.docs.get(p.text_document.uri.as_str())?;
        let (checked, index) = doc.analysis.as_ref()?;
        let root = checked.root?;
        let lines = LineIndex::new(checked.sources.text(root));
        let offset = lines.offset(p.position);
        let (span, target) = index.at(root, offset)?;
        Some((checked, index, lines.range(span.start, span.end), target))
    }

    fn hover(&self, p: &lsp_types::TextDocumentPositionParams) -> Option<Hover> {
        let (checked, index, range, target) = self.target_at(p)?;
        let text = match target {
            Target::File(path) => format!("file `{}`", path.display()),
            Target::Def(d) => {
                let def = &index.defs[d];
                let mut text = format!("```hnn\n{}\n```", def.detail);
                if let Some(c) = def.container.map(|c| &index.defs[c]) {
                    text.push_str(&format!("\n\n{} of {} `{}`", def.kind.word(), c.kind.word(), c.name));
                }
                if def.kind == DefKind::Network
                    && let Some(n) = checked.model.networks.iter().find(|n| n.name == def.name && n.ok)
                {
                    let acts: Vec<String> = n.activations.iter().map(|a| format!("{a:?}").to_lowercase()).collect();
                    text.push_str(&format!(
                        "\n\nfile `{}` ({}), {} input(s) -> {} output(s), activations {}",
                        n.path,
                        format!("{:?}", n.format).to_lowercase(),
                        n.inputs,
                        n.outputs,
                        acts.join(", ")
                    ));
                }
                if let Some(doc) = &def.doc {
                    text.push_str(&format!("\n\n{doc}"));
                }
                text
            }
        };
        Some(Hover {
            contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value: text }),
            range: Some(range),
        })
    }

    fn definition(&self, p: &lsp_types::TextDocumentPositionParams) -> Option<GotoDefinitionResponse> {
        let (checked, index, _, target) = self.target_at(p)?;
        let location = match target {
            Target::File(path) => Location { uri: convert::path_to_uri(&path)?, range: lsp_types::Range::default() },
            Target::Def(d) => {
                let def = &index.defs[d];
                let lines = LineIndex::new(checked.sources.text(def.file));
                let path = PathBuf::from(checked.sources.name(def.file));
                Location { uri: convert::path_to_uri(&path)?, range: lines.range(def.span.start, def.span.end) }
            }
        };
        Some(GotoDefinitionResponse::Scalar(location))
    }

    fn completion(&self, p: &lsp_types::TextDocumentPositionParams) -> Option<Vec<lsp_types::CompletionItem>> {
        let doc = self.docs.get(p.text_document.uri.as_str())?;
        let (checked, index) = doc.analysis.as_ref()?;
        let root = checked.root?;
        // The buffer, not the checked text: they are the same unless the file was too big.
        let offset = LineIndex::new(&doc.text).offset(p.position);
        Some(complete::complete(&doc.text, offset, root, index, self.options.stdlib.as_deref()))
    }

    fn semantic_tokens(&self, uri: &str) -> Option<SemanticTokensResult> {
        let (checked, index) = self.docs.get(uri)?.analysis.as_ref()?;
        let root = checked.root?;
        let data = tokens::tokens(checked.sources.text(root), root, index);
        Some(SemanticTokensResult::Tokens(SemanticTokens { result_id: None, data }))
    }

    fn code_actions(&self, uri: &Uri, range: lsp_types::Range) -> Option<lsp_types::CodeActionResponse> {
        let (checked, _) = self.docs.get(uri.as_str())?.analysis.as_ref()?;
        Some(fix::actions(checked, checked.root?, uri, range))
    }

    /// The declaration under a position, if it may be renamed.
    fn rename_target(
        &self,
        p: &lsp_types::TextDocumentPositionParams,
    ) -> Result<Option<(lsp_types::Range, rename::Key)>, (ErrorCode, String)> {
        let Some((checked, index, range, Target::Def(d))) = self.target_at(p) else { return Ok(None) };
        let Some(key) = rename::key(checked, index, d) else { return Ok(None) };
        let stdlib =
            self.options.stdlib.as_deref().map_or_else(|| PathBuf::from(check::stdlib::ROOT), check::files::normalise);
        if check::files::normalise(Path::new(&key.file)).starts_with(&stdlib) {
            let msg = format!("`{}` is declared in the standard library, which cannot be renamed", key.name);
            return Err((ErrorCode::InvalidRequest, msg));
        }
        Ok(Some((range, key)))
    }

    fn prepare_rename(
        &self,
        p: &lsp_types::TextDocumentPositionParams,
    ) -> Result<Option<PrepareRenameResponse>, (ErrorCode, String)> {
        Ok(self
            .rename_target(p)?
            .map(|(range, key)| PrepareRenameResponse::RangeWithPlaceholder { range, placeholder: key.name }))
    }

    /// Renames in every file some open document's analysis read; each file's places come
    /// from the analysis rooted at it when it is open (its freshest text).
    fn rename(&self, p: &lsp_types::RenameParams) -> Result<Option<WorkspaceEdit>, (ErrorCode, String)> {
        let new = p.new_name.as_str();
        if !lex::is_name(new) {
            let msg = format!("`{new}` is not a name: a letter or `_`, then letters, digits or `_`, and no keyword");
            return Err((ErrorCode::InvalidParams, msg));
        }
        let Some((_, key)) = self.rename_target(&p.text_document_position)? else { return Ok(None) };
        let analyses: Vec<&(Checked, Index)> = self.docs.values().filter_map(|d| d.analysis.as_ref()).collect();
        let mut done: HashSet<String> = HashSet::new();
        // A list, not a map: `Uri` has interior mutability (clippy: mutable_key_type).
        let mut changes: Vec<(Uri, Vec<TextEdit>)> = Vec::new();
        for roots in [true, false] {
            for (checked, index) in &analyses {
                for file in checked.sources.ids() {
                    let name = checked.sources.name(file);
                    if (checked.root == Some(file)) != roots || done.contains(name) {
                        continue;
                    }
                    done.insert(name.to_string());
                    let ranges = rename::places(checked, index, &key, file);
                    if let (false, Some(uri)) = (ranges.is_empty(), self.uri_of(name)) {
                        let edits = ranges.into_iter().map(|range| TextEdit { range, new_text: new.to_string() });
                        match changes.iter_mut().find(|(u, _)| *u == uri) {
                            Some((_, all)) => all.extend(edits),
                            None => changes.push((uri, edits.collect())),
                        }
                    }
                }
            }
        }
        Ok(Some(WorkspaceEdit { changes: Some(changes.into_iter().collect()), ..WorkspaceEdit::default() }))
    }

    /// The URI of a file: the client's own when the file is open.
    fn uri_of(&self, name: &str) -> Option<Uri> {
        let path = crate::check::files::normalise(Path::new(name));
        let open = self
            .docs
            .keys()
            .find(|u| convert::uri_to_path(u).is_some_and(|p| crate::check::files::normalise(&p) == path));
        match open {
            Some(u) => u.parse().ok(),
            None => convert::path_to_uri(&path),
        }
    }

    #[allow(deprecated)] // `DocumentSymbol::deprecated` must still be set
    fn symbols(&self, uri: &str) -> Option<DocumentSymbolResponse> {
        let (checked, index) = self.docs.get(uri)?.analysis.as_ref()?;
        let root = checked.root?;
        let lines = LineIndex::new(checked.sources.text(root));
        let symbol = |d: usize, children: Option<Vec<DocumentSymbol>>| {
            let def = &index.defs[d];
            DocumentSymbol {
                name: def.name.clone(),
                detail: Some(def.detail.clone()),
                kind: match def.kind {
                    DefKind::System | DefKind::Planner | DefKind::Scenario => SymbolKind::CLASS,
                    DefKind::State | DefKind::Input => SymbolKind::FIELD,
                    DefKind::Param | DefKind::Const => SymbolKind::CONSTANT,
                    DefKind::Network => SymbolKind::FUNCTION,
                    DefKind::Mode => SymbolKind::ENUM_MEMBER,
                    DefKind::Set | DefKind::Window => SymbolKind::OBJECT,
                },
                tags: None,
                deprecated: None,
                range: lines.range(def.full.start, def.full.end),
                selection_range: lines.range(def.span.start, def.span.end),
                children,
            }
        };
        let tops: Vec<DocumentSymbol> = (0..index.defs.len())
            .filter(|d| index.defs[*d].file == root && index.defs[*d].container.is_none())
            .map(|d| {
                let kids: Vec<DocumentSymbol> = (0..index.defs.len())
                    .filter(|c| index.defs[*c].container == Some(d))
                    .map(|c| symbol(c, None))
                    .collect();
                symbol(d, (!kids.is_empty()).then_some(kids))
            })
            .collect();
        Some(DocumentSymbolResponse::Nested(tops))
    }
}

/// Decodes a request's parameters, runs the handler, and encodes its answer; bad
/// parameters are an error answer, never a crash.
fn answer<P: DeserializeOwned, R: Serialize>(
    params: serde_json::Value,
    f: impl FnOnce(P) -> Result<R, (ErrorCode, String)>,
) -> Result<serde_json::Value, (ErrorCode, String)> {
    let p = serde_json::from_value::<P>(params).map_err(|e| (ErrorCode::InvalidParams, e.to_string()))?;
    let r = f(p)?;
    serde_json::to_value(r).map_err(|e| (ErrorCode::InternalError, e.to_string()))
}
