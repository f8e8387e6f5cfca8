//! `hnnc lsp` as a process, spoken to in JSON-RPC over stdio: diagnostics on open and on
//! change (with UTF-16 ranges after non-ASCII text), hover, definition (also into an
//! imported file), document symbols, completion, semantic tokens, quick fixes, rename,
//! shutdown and exit. Also: the TextMate grammar knows every keyword of the pest grammar.

mod common;

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

struct Client {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    next_id: i64,
}

impl Client {
    fn start() -> Client {
        Client::start_with(|cmd| {
            cmd.env("HNN_STDLIB", common::root().join("stdlib"));
        })
    }

    /// A server whose command `configure` adjusts (its environment).
    fn start_with(configure: impl FnOnce(&mut Command)) -> Client {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_hnnc"));
        configure(&mut cmd);
        let mut child = cmd
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start hnnc lsp: {e}"));
        let stdin = child.stdin.take().unwrap_or_else(|| panic!("no stdin"));
        let stdout = BufReader::new(child.stdout.take().unwrap_or_else(|| panic!("no stdout")));
        Client { child, stdin, stdout, next_id: 1 }
    }

    fn send(&mut self, msg: Value) {
        let body = msg.to_string();
        let _ = write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len());
        let _ = self.stdin.flush();
    }

    fn read(&mut self) -> Value {
        let mut len = 0usize;
        loop {
            let mut line = String::new();
            if self.stdout.read_line(&mut line).unwrap_or(0) == 0 {
                panic!("server closed its output");
            }
            let line = line.trim_end();
            if line.is_empty() {
                break;
            }
            if let Some(v) = line.strip_prefix("Content-Length: ") {
                len = v.parse().unwrap_or(0);
            }
        }
        let mut body = vec![0; len];
        let _ = self.stdout.read_exact(&mut body);
        serde_json::from_slice(&body).unwrap_or(Value::Null)
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        self.send(json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        loop {
            let msg = self.read();
            if msg["id"] == id {
                return msg;
            }
        }
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        loop {
            let msg = self.read();
            if msg["method"] == "textDocument/publishDiagnostics" && msg["params"]["uri"] == uri {
                return msg["params"]["diagnostics"].as_array().cloned().unwrap_or_default();
            }
        }
    }
}

fn uri_of(path: &std::path::Path) -> String {
    format!("file://{}", path.display())
}

/// A started server with `text` open at `uri`, which must check without diagnostics.
fn opened(uri: &str, text: &str) -> Client {
    let mut c = Client::start();
    c.request("initialize", json!({"processId": null, "rootUri": null, "capabilities": {}}));
    c.notify("initialized", json!({}));
    c.open(uri, text);
    assert!(c.diagnostics(uri).is_empty());
    c
}

impl Client {
    fn open(&mut self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({"textDocument": {"uri": uri, "languageId": "hnn", "version": 1, "text": text}}),
        );
    }

    /// The completion items at a position, as (label, kind).
    fn complete(&mut self, uri: &str, line: usize, character: usize) -> Vec<(String, i64)> {
        let r = self.request(
            "textDocument/completion",
            json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": character}}),
        );
        let items = r["result"].as_array().cloned().unwrap_or_default();
        items.iter().map(|i| (i["label"].as_str().unwrap_or("").to_string(), i["kind"].as_i64().unwrap_or(0))).collect()
    }
}

/// A fresh folder with a network file `nets/k.json` (2 inputs, 1 output).
fn scratch(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-lsp-{tag}-{}", std::process::id()));
    let _ = std::fs::create_dir_all(dir.join("nets"));
    std::fs::write(dir.join("nets/k.json"), common::json_net(2, 1)).unwrap_or_default();
    dir
}

/// The byte offset of an LSP position in ASCII text.
fn offset(text: &str, pos: &Value) -> usize {
    let line = pos["line"].as_u64().unwrap_or(0) as usize;
    let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
    start + pos["character"].as_u64().unwrap_or(0) as usize
}

/// `text` with LSP text edits applied (ASCII text; edits in any order, not overlapping).
fn apply(text: &str, edits: &[Value]) -> String {
    let mut spans: Vec<(usize, usize, String)> = edits
        .iter()
        .map(|e| {
            let new = e["newText"].as_str().unwrap_or("").to_string();
            (offset(text, &e["range"]["start"]), offset(text, &e["range"]["end"]), new)
        })
        .collect();
    spans.sort_by_key(|s| std::cmp::Reverse(s.0));
    let mut out = text.to_string();
    for (a, b, new) in spans {
        out.replace_range(a..b, &new);
    }
    out
}

/// Shuts the server down and waits for it.
fn shut(mut c: Client) {
    let shutdown = c.request("shutdown", Value::Null);
    assert!(shutdown.get("error").is_none(), "{shutdown}");
    c.notify("exit", Value::Null);
    let _ = c.child.wait();
}

#[test]
fn diagnostics_hover_definition_symbols_shutdown() {
    let dir = std::env::temp_dir().join(format!("hnnc-lsp-{}", std::process::id()));
    let _ = std::fs::create_dir_all(dir.join("nets"));
    std::fs::write(dir.join("nets/k.json"), common::json_net(2, 1)).unwrap_or_default();
    let spec = dir.join("cart.hnn");
    let uri = uri_of(&spec);
    // The planner line has non-ASCII text before the error: columns are UTF-16 code units.
    let head = "planner P for DoubleIntegrator { every 0.1 s; /* é😀 */ a = ";
    let bad = format!("import std.vehicles\nnetwork k = \"nets/k.json\"\n{head}k(x, vv) }}\n");
    let good = format!("import std.vehicles\n/// The feedback.\nnetwork k = \"nets/k.json\"\n{head}k(x, v) }}\n");
    let units = |s: &str| s.encode_utf16().count();

    let mut c = Client::start();
    let init = c.request("initialize", json!({"processId": null, "rootUri": null, "capabilities": {}}));
    assert!(init["result"]["capabilities"]["hoverProvider"].as_bool().unwrap_or(false), "{init}");
    c.notify("initialized", json!({}));

    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "hnn", "version": 1, "text": bad}}),
    );
    let diags = c.diagnostics(&uri);
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert_eq!(diags[0]["code"], "E0101");
    let col = units(head) + "k(x, ".len();
    assert_eq!(diags[0]["range"]["start"], json!({"line": 2, "character": col}));
    assert!(units(head) < head.len(), "the test needs non-ASCII text");
    assert!(diags[0]["message"].as_str().unwrap_or("").contains("did you mean `v`?"));

    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": good}]}),
    );
    assert!(c.diagnostics(&uri).is_empty());

    // Hover on the network's use in line 3: its file, format and arity, and its doc.
    let use_col = units(head);
    let at = json!({"textDocument": {"uri": uri}, "position": {"line": 3, "character": use_col}});
    let hover = c.request("textDocument/hover", at.clone());
    let text = hover["result"]["contents"]["value"].as_str().unwrap_or("").to_string();
    assert!(text.contains("2 input(s) -> 1 output(s)") && text.contains("The feedback."), "{hover}");
    let def = c.request("textDocument/definition", at);
    assert_eq!(def["result"]["range"]["start"], json!({"line": 2, "character": 8}), "{def}");
    // Definition of the system name goes into the standard library file.
    let sys_col = "planner P for ".len();
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": {"uri": uri}, "position": {"line": 3, "character": sys_col + 2}}),
    );
    assert!(def["result"]["uri"].as_str().unwrap_or("").ends_with("stdlib/vehicles.hnn"), "{def}");
    // Hover on a state: its unit and doc from the stdlib.
    let x_col = units(head) + "k(".len();
    let hover = c.request(
        "textDocument/hover",
        json!({"textDocument": {"uri": uri}, "position": {"line": 3, "character": x_col}}),
    );
    let text = hover["result"]["contents"]["value"].as_str().unwrap_or("").to_string();
    assert!(text.contains("state x: m") && text.contains("position"), "{text}");

    let symbols = c.request("textDocument/documentSymbol", json!({"textDocument": {"uri": uri}}));
    let names: Vec<&str> =
        symbols["result"].as_array().map_or(vec![], |a| a.iter().filter_map(|s| s["name"].as_str()).collect());
    assert_eq!(names, ["k", "P"]);

    // A document full of garbage never kills the server.
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 3}, "contentChanges": [{"text": "system {{{{ ((( \u{0}"}]}),
    );
    assert!(!c.diagnostics(&uri).is_empty());
    // ... nor does any request on it, anywhere (answers may be empty, never missing).
    for (line, character) in [(0, 0), (0, 9), (0, 40), (99, 99)] {
        let at = json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": character}});
        for method in ["textDocument/completion", "textDocument/prepareRename", "textDocument/hover"] {
            let r = c.request(method, at.clone());
            assert!(r.get("result").is_some() || r.get("error").is_some(), "{method}: {r}");
        }
        let mut rename = at.clone();
        rename["newName"] = json!("y");
        assert!(c.request("textDocument/rename", rename).get("id").is_some());
        let range = json!({"start": at["position"], "end": at["position"]});
        let r = c.request(
            "textDocument/codeAction",
            json!({"textDocument": {"uri": uri}, "range": range, "context": {"diagnostics": []}}),
        );
        assert!(r.get("result").is_some(), "{r}");
    }
    let r = c.request("textDocument/semanticTokens/full", json!({"textDocument": {"uri": uri}}));
    assert!(r["result"]["data"].is_array(), "{r}");
    // A request for a document that is not open, and one with bad parameters.
    let r = c.request("textDocument/semanticTokens/full", json!({"textDocument": {"uri": "file:///nowhere.hnn"}}));
    assert_eq!(r["result"], Value::Null, "{r}");
    assert!(c.request("textDocument/completion", json!({"nonsense": 1}))["error"].is_object());

    let shutdown = c.request("shutdown", Value::Null);
    assert!(shutdown.get("error").is_none(), "{shutdown}");
    c.notify("exit", Value::Null);
    let status = c.child.wait().ok().and_then(|s| s.code());
    assert_eq!(status, Some(0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn method_for_names_lead_to_their_networks() {
    let dir = std::env::temp_dir().join(format!("hnnc-lsp-method-{}", std::process::id()));
    let _ = std::fs::create_dir_all(dir.join("nets"));
    std::fs::write(dir.join("nets/k.json"), common::json_net(2, 1)).unwrap_or_default();
    let spec = dir.join("cart.hnn");
    let uri = uri_of(&spec);
    let verify_line = "verify P on S { method interval for k }";
    let text = format!(
        "import std.vehicles\nnetwork k = \"nets/k.json\"\nplanner P for DoubleIntegrator {{ every 0.1 s; a = k(x, v) }}\n\
         scenario S for DoubleIntegrator {{ initial {{ x in [0, 1]; v = 0 }}; unsafe far {{ x >= 10 }}; horizon 1 s }}\n\
         {verify_line}\n"
    );
    let mut c = opened(&uri, &text);
    let col = verify_line.find("for k").map_or(0, |i| i + "for ".len());
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": {"uri": uri}, "position": {"line": 4, "character": col}}),
    );
    assert_eq!(def["result"]["range"]["start"], json!({"line": 1, "character": 8}), "{def}");
    shut(c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn time_windows_are_members_and_their_constants_lead_home() {
    let dir = std::env::temp_dir().join(format!("hnnc-lsp-during-{}", std::process::id()));
    let _ = std::fs::create_dir_all(dir.join("nets"));
    std::fs::write(dir.join("nets/k.json"), common::json_net(2, 1)).unwrap_or_default();
    let spec = dir.join("cart.hnn");
    let uri = uri_of(&spec);
    let unsafe_line = "    unsafe far { x >= 10 } during [0.5 s, late]";
    let text = format!(
        "import std.vehicles\nnetwork k = \"nets/k.json\"\nconst late = 1 s\n\
         planner P for DoubleIntegrator {{ every 0.1 s; a = k(x, v) }}\n\
         scenario S for DoubleIntegrator {{\n    initial {{ x in [0, 1]; v = 0 }}\n{unsafe_line}\n\
         \x20   reach held {{ x <= 9 }} during [0 s, late]\n    horizon 1 s\n}}\nverify P on S\n"
    );
    let mut c = opened(&uri, &text);
    // `late` inside the window leads to its `const`.
    let col = unsafe_line.find("late").unwrap_or(0) + 1;
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": {"uri": uri}, "position": {"line": 6, "character": col}}),
    );
    assert_eq!(def["result"]["range"]["start"], json!({"line": 2, "character": 6}), "{def}");
    // The scenario's outline lists the windowed set and the obligation.
    let symbols = c.request("textDocument/documentSymbol", json!({"textDocument": {"uri": uri}}));
    let scenario = symbols["result"].as_array().and_then(|a| a.iter().find(|s| s["name"] == "S")).cloned();
    let children: Vec<String> = scenario
        .and_then(|s| s["children"].as_array().cloned())
        .map_or(vec![], |a| a.iter().filter_map(|s| s["name"].as_str().map(String::from)).collect());
    assert_eq!(children, ["far", "held"], "{symbols}");
    shut(c);
    let _ = std::fs::remove_dir_all(&dir);
}

// CompletionItemKind values of the protocol.
const FUNCTION: i64 = 3;
const FIELD: i64 = 5;
const VARIABLE: i64 = 6;
const MODULE: i64 = 9;
const KEYWORD: i64 = 14;
const STRUCT: i64 = 22;

#[test]
fn completion_offers_what_the_context_allows() {
    let dir = scratch("complete");
    let uri = uri_of(&dir.join("cart.hnn"));
    let planner = "planner P for DoubleIntegrator { every 0.1 s; a = k(x, v) }";
    let text = format!("import std.vehicles\nnetwork k = \"nets/k.json\"\n{planner}\n");
    let mut c = opened(&uri, &text);
    let has = |items: &[(String, i64)], label: &str, kind: i64| items.iter().any(|(l, k)| l == label && *k == kind);
    let named = |items: &[(String, i64)], label: &str| items.iter().any(|(l, _)| l == label);

    // Top level, on the empty last line: the item keywords, no member keywords or names.
    let top = c.complete(&uri, 3, 0);
    assert!(has(&top, "system", KEYWORD) && has(&top, "verify", KEYWORD), "{top:?}");
    assert!(!named(&top, "state") && !named(&top, "x"), "{top:?}");

    // Inside an expression (`k(x, |v)`): the system's states and inputs, networks, functions.
    let expr = c.complete(&uri, 2, planner.find("v)").unwrap_or(0));
    assert!(has(&expr, "v", FIELD) && has(&expr, "x", FIELD) && has(&expr, "a", VARIABLE), "{expr:?}");
    assert!(has(&expr, "k", FUNCTION) && has(&expr, "sin", FUNCTION), "{expr:?}");
    assert!(!named(&expr, "system") && !named(&expr, "every") && !named(&expr, "px"), "{expr:?}");

    // At a planner statement: the planner's keywords and the names it may set.
    let stmt = c.complete(&uri, 2, planner.find("every").unwrap_or(0));
    assert!(has(&stmt, "behavior", KEYWORD) && has(&stmt, "mode", KEYWORD) && has(&stmt, "a", VARIABLE), "{stmt:?}");
    assert!(!named(&stmt, "system") && !named(&stmt, "horizon"), "{stmt:?}");

    // After `planner P for`: the systems.
    let systems = c.complete(&uri, 2, "planner P for ".len());
    assert!(has(&systems, "DoubleIntegrator", STRUCT) && has(&systems, "Unicycle", STRUCT), "{systems:?}");
    assert!(!named(&systems, "k"), "{systems:?}");

    // After `import std.`: the standard library's modules.
    let std_mods = c.complete(&uri, 0, "import std.".len());
    assert_eq!(std_mods, [("vehicles".to_string(), MODULE)]);
    shut(c);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without HNN_STDLIB the server writes the compiled-in modules to its cache folder, so
/// go to definition into `std` opens a real file; completion lists the embedded modules.
#[test]
fn the_embedded_standard_library_serves_definition_and_completion() {
    let dir = scratch("embedded");
    let cache = dir.join("cache");
    let mut c = Client::start_with(|cmd| {
        cmd.env_remove("HNN_STDLIB").env("XDG_CACHE_HOME", &cache);
    });
    c.request("initialize", json!({"processId": null, "rootUri": null, "capabilities": {}}));
    c.notify("initialized", json!({}));
    let uri = uri_of(&dir.join("a.hnn"));
    c.open(&uri, "import std.vehicles\nplanner P for DoubleIntegrator { every 0.1 s; a = -1 }\n");
    assert!(c.diagnostics(&uri).is_empty());
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": {"uri": uri}, "position": {"line": 1, "character": "planner P for Do".len()}}),
    );
    let target = def["result"]["uri"].as_str().unwrap_or("").to_string();
    assert!(target.starts_with(&uri_of(&cache)) && target.ends_with("/vehicles.hnn"), "{def}");
    let opened = std::fs::read_to_string(target.trim_start_matches("file://")).unwrap_or_default();
    assert_eq!(opened, include_str!("../stdlib/vehicles.hnn"));
    assert_eq!(c.complete(&uri, 0, "import std.".len()), [("vehicles".to_string(), 9)]);
    shut(c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn semantic_tokens_classify_keywords_names_numbers_units_comments_strings() {
    let dir = scratch("tokens");
    let uri = uri_of(&dir.join("cart.hnn"));
    let text = "import std.vehicles\n// the step\nconst dt = 0.1 s\nnetwork k = \"nets/k.json\"\n\
                planner P for DoubleIntegrator { every dt; a = k(x, v) }\n";
    let mut c = Client::start();
    let init = c.request("initialize", json!({"processId": null, "rootUri": null, "capabilities": {}}));
    let legend = &init["result"]["capabilities"]["semanticTokensProvider"]["legend"];
    let types: Vec<String> = legend["tokenTypes"]
        .as_array()
        .map_or(vec![], |a| a.iter().filter_map(|t| t.as_str().map(String::from)).collect());
    let mods: Vec<String> = legend["tokenModifiers"]
        .as_array()
        .map_or(vec![], |a| a.iter().filter_map(|t| t.as_str().map(String::from)).collect());
    c.notify("initialized", json!({}));
    c.open(&uri, text);
    assert!(c.diagnostics(&uri).is_empty());
    let r = c.request("textDocument/semanticTokens/full", json!({"textDocument": {"uri": uri}}));
    let data: Vec<u64> =
        r["result"]["data"].as_array().map_or(vec![], |a| a.iter().filter_map(Value::as_u64).collect());
    assert_eq!(data.len() % 5, 0, "{r}");
    let lines: Vec<&str> = text.lines().collect();
    let (mut line, mut col) = (0usize, 0usize);
    let mut got: Vec<(String, String)> = Vec::new();
    let mut declared: Vec<String> = Vec::new();
    for t in data.chunks(5) {
        if t[0] > 0 {
            line += t[0] as usize;
            col = 0;
        }
        col += t[1] as usize;
        let word = lines.get(line).and_then(|l| l.get(col..col + t[2] as usize)).unwrap_or("?").to_string();
        let kind = types.get(t[3] as usize).cloned().unwrap_or_default();
        let is_decl = mods.iter().position(|m| m == "declaration").is_some_and(|i| t[4] & (1 << i) != 0);
        if is_decl {
            declared.push(word.clone());
        }
        got.push((word, kind));
    }
    let want = [
        ("import", "keyword"),
        ("std", "keyword"),
        ("vehicles", "namespace"),
        ("// the step", "comment"),
        ("const", "keyword"),
        ("dt", "variable"),
        ("0.1", "number"),
        ("s", "type"),
        ("network", "keyword"),
        ("k", "function"),
        ("\"nets/k.json\"", "string"),
        ("planner", "keyword"),
        ("P", "class"),
        ("for", "keyword"),
        ("DoubleIntegrator", "struct"),
        ("every", "keyword"),
        ("dt", "variable"),
        ("a", "variable"),
        ("k", "function"),
        ("x", "property"),
        ("v", "property"),
    ];
    let want: Vec<(String, String)> = want.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
    assert_eq!(got, want);
    assert_eq!(declared, ["dt", "k", "P"]);
    shut(c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quick_fix_replaces_a_misspelt_name_with_the_suggestion() {
    let dir = scratch("fix");
    let uri = uri_of(&dir.join("cart.hnn"));
    let text = "import std.vehicles\nnetwork k = \"nets/k.json\"\n\
                planner P for DoubleIntegrator { every 0.1 s; a = k(x, vv) }\n";
    let mut c = Client::start();
    c.request("initialize", json!({"processId": null, "rootUri": null, "capabilities": {}}));
    c.notify("initialized", json!({}));
    c.open(&uri, text);
    let diags = c.diagnostics(&uri);
    assert_eq!(diags.len(), 1, "{diags:?}");
    let r = c.request(
        "textDocument/codeAction",
        json!({"textDocument": {"uri": uri}, "range": diags[0]["range"], "context": {"diagnostics": diags}}),
    );
    let actions = r["result"].as_array().cloned().unwrap_or_default();
    assert_eq!(actions.len(), 1, "{r}");
    assert_eq!(actions[0]["kind"], "quickfix");
    let edits = actions[0]["edit"]["changes"][uri.as_str()].as_array().cloned().unwrap_or_default();
    assert_eq!(edits.len(), 1, "{r}");
    assert_eq!(edits[0]["range"], diags[0]["range"]);
    let fixed = apply(text, &edits);
    assert!(fixed.contains("a = k(x, v) }"), "{fixed}");
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": fixed}]}),
    );
    assert!(c.diagnostics(&uri).is_empty());
    // Elsewhere in the file there is nothing to fix.
    let r = c.request(
        "textDocument/codeAction",
        json!({"textDocument": {"uri": uri}, "range": {"start": {"line": 0, "character": 0}, "end": {"line": 0, "character": 3}},
               "context": {"diagnostics": []}}),
    );
    assert_eq!(r["result"], json!([]), "{r}");
    shut(c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rename_changes_the_declaration_and_its_uses_in_every_open_file() {
    let dir = scratch("rename");
    let (a_path, b_path) = (dir.join("gains.hnn"), dir.join("cart.hnn"));
    let (a_uri, b_uri) = (uri_of(&a_path), uri_of(&b_path));
    let a = "const gain = 2\nconst twice = 2 * gain\n";
    let b = "import std.vehicles\nimport \"gains.hnn\"\nnetwork k = \"nets/k.json\"\n\
             planner P for DoubleIntegrator { every 0.1 s; a = gain * twice * k(x, v) }\n";
    let mut c = opened(&a_uri, a);
    c.open(&b_uri, b);
    assert!(c.diagnostics(&b_uri).is_empty());

    let at_decl = json!({"textDocument": {"uri": a_uri}, "position": {"line": 0, "character": 7}});
    let prep = c.request("textDocument/prepareRename", at_decl.clone());
    assert_eq!(prep["result"]["placeholder"], "gain", "{prep}");

    // From the declaration, and from a use in the importing file: the same edits.
    let at_use = json!({"textDocument": {"uri": b_uri}, "position": {"line": 3, "character": 52}});
    for at in [at_decl, at_use] {
        let mut params = at.clone();
        params["newName"] = json!("k_p");
        let r = c.request("textDocument/rename", params);
        let changes = &r["result"]["changes"];
        let edits = |u: &str| changes[u].as_array().cloned().unwrap_or_default();
        assert_eq!(changes.as_object().map_or(0, |o| o.len()), 2, "{r}");
        assert_eq!(apply(a, &edits(&a_uri)), "const k_p = 2\nconst twice = 2 * k_p\n", "{r}");
        assert_eq!(apply(b, &edits(&b_uri)), b.replace("gain *", "k_p *"), "{r}");
    }

    // Not a name, and not a declaration of this workspace: refused.
    let mut bad = json!({"textDocument": {"uri": a_uri}, "position": {"line": 0, "character": 7}});
    bad["newName"] = json!("then");
    assert!(c.request("textDocument/rename", bad)["error"].is_object());
    let std_decl = json!({"textDocument": {"uri": b_uri}, "position": {"line": 3, "character": 16}});
    assert!(c.request("textDocument/prepareRename", std_decl)["error"].is_object());
    shut(c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn textmate_grammar_has_every_keyword_of_the_pest_grammar() {
    let root = common::root();
    let pest = std::fs::read_to_string(root.join("grammar/hnn.pest")).unwrap_or_default();
    let keywords: Vec<&str> = pest
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("k_")?.split_once("= @{ \"")?.1.split('"').next())
        .collect();
    assert!(keywords.len() > 50 && keywords.contains(&"elseif"), "{keywords:?}");
    let tm = std::fs::read_to_string(root.join("docs/editors/hnn.tmLanguage.json")).unwrap_or_default();
    let tm: Value = serde_json::from_str(&tm).unwrap_or(Value::Null);
    let mut words: Vec<String> = Vec::new();
    for p in tm["patterns"].as_array().cloned().unwrap_or_default() {
        if !p["name"].as_str().unwrap_or("").starts_with("keyword.") {
            continue;
        }
        let re = p["match"].as_str().unwrap_or("");
        if let Some(alts) = re.strip_prefix("\\b(").and_then(|r| r.strip_suffix(")\\b")) {
            words.extend(alts.split('|').map(String::from));
        }
    }
    let missing: Vec<&&str> = keywords.iter().filter(|k| !words.iter().any(|w| w == **k)).collect();
    assert!(missing.is_empty(), "keywords missing from the TextMate grammar: {missing:?}");
    let extra: Vec<&String> = words.iter().filter(|w| !keywords.contains(&w.as_str())).collect();
    assert!(extra.is_empty(), "TextMate keywords the grammar does not have: {extra:?}");
}
