//! `hnnc lsp`: a language server over stdio. Full-document sync; on every open and change
//! the checker runs on the unsaved text (imports read from open buffers first, then the
//! disk) and its diagnostics are published; hover, go to definition and the outline come
//! from an index of the same files.
//!
//! Invariant: never crashes on a document, whatever it holds; answers `shutdown`/`exit`.

mod convert;
mod index;
mod position;

use crate::check::{self, Checked, DiskFiles, MemFiles, Options};
use index::{DefKind, Index, Target};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types::notification::{
    DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, Notification as _, PublishDiagnostics,
};
use lsp_types::request::{DocumentSymbolRequest, GotoDefinition, HoverRequest, Request as _};
use lsp_types::{
    DocumentSymbol, DocumentSymbolResponse, GotoDefinitionResponse, Hover, HoverContents, HoverProviderCapability,
    InitializeResult, Location, MarkupContent, MarkupKind, OneOf, PublishDiagnosticsParams, ServerCapabilities,
    ServerInfo, SymbolKind, TextDocumentSyncCapability, TextDocumentSyncKind, Uri,
};
use position::LineIndex;
use std::collections::HashMap;
use std::path::PathBuf;

/// Runs the server on stdin/stdout until the client says `exit`.
pub fn run_stdio() -> Result<(), String> {
    let (conn, threads) = Connection::stdio();
    serve(&conn)?;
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

/// Serves one connection: the initialize handshake, then requests until shutdown.
pub fn serve(conn: &Connection) -> Result<(), String> {
    let caps = ServerCapabilities {
        text_document_sync: Some(TextDocumentSyncCapability::Kind(TextDocumentSyncKind::FULL)),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        document_symbol_provider: Some(OneOf::Left(true)),
        ..ServerCapabilities::default()
    };
    let init = InitializeResult {
        capabilities: caps,
        server_info: Some(ServerInfo { name: "hnnc".into(), version: Some(env!("CARGO_PKG_VERSION").into()) }),
    };
    let (id, _params) = conn.initialize_start().map_err(|e| e.to_string())?;
    let init = serde_json::to_value(init).map_err(|e| e.to_string())?;
    conn.initialize_finish(id, init).map_err(|e| e.to_string())?;
    let mut server = Server { conn, docs: HashMap::new(), options: Options::from_env() };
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
                    self.docs.remove(p.text_document.uri.as_str());
                    self.publish(p.text_document.uri, Vec::new());
                }
            }
            _ => {}
        }
    }

    /// Checks the document with every open buffer overlaid on the disk, and publishes.
    fn analyse(&mut self, uri: &str) {
        let Some(path) = convert::uri_to_path(uri) else { return };
        let disk = DiskFiles;
        let mut files = MemFiles::over(&disk);
        for (u, d) in &self.docs {
            if let Some(p) = convert::uri_to_path(u) {
                files.insert(p, d.text.clone());
            }
        }
        let checked = check::check_file(&path, &files, &self.options);
        let index = Index::build(&checked, &self.options.stdlib);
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
        let result = match req.method.as_str() {
            HoverRequest::METHOD => serde_json::from_value::<lsp_types::HoverParams>(req.params)
                .map(|p| serde_json::to_value(self.hover(&p.text_document_position_params)).unwrap_or_default()),
            GotoDefinition::METHOD => serde_json::from_value::<lsp_types::GotoDefinitionParams>(req.params)
                .map(|p| serde_json::to_value(self.definition(&p.text_document_position_params)).unwrap_or_default()),
            DocumentSymbolRequest::METHOD => serde_json::from_value::<lsp_types::DocumentSymbolParams>(req.params)
                .map(|p| serde_json::to_value(self.symbols(p.text_document.uri.as_str())).unwrap_or_default()),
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
            Err(e) => Response::new_err(id, ErrorCode::InvalidParams as i32, e.to_string()),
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
                if def.kind == DefKind::Network {
                    if let Some(n) = checked.model.networks.iter().find(|n| n.name == def.name && n.ok) {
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
