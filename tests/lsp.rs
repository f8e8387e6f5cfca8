//! `hnnc lsp` as a process, spoken to in JSON-RPC over stdio: diagnostics on open and on
//! change (with UTF-16 ranges after non-ASCII text), hover, definition (also into an
//! imported file), document symbols, shutdown and exit. Also: the TextMate grammar knows
//! every keyword of the pest grammar.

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
        let mut child = Command::new(env!("CARGO_BIN_EXE_hnnc"))
            .arg("lsp")
            .env("HNN_STDLIB", common::root().join("stdlib"))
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
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "hnn", "version": 1, "text": text}}),
    );
    assert!(c.diagnostics(uri).is_empty());
    c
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
