//! Hostile input never crashes: every case below must give diagnostics with stable codes,
//! never a panic, a stack overflow or a hang. Runs the checker in-process (on the test
//! thread's ordinary stack) and the binary for exit codes.

mod common;

use hnnc::check::{Checked, MemFiles, check_file};
use hnnc::diag::Code;
use proptest::prelude::*;
use std::path::Path;

fn check_bytes(spec: &[u8], nets: &[(&str, Vec<u8>)]) -> Checked {
    let mut files = MemFiles::new();
    files.insert("mem/spec.hnn", spec.to_vec());
    for (p, c) in nets {
        files.insert(Path::new("mem").join(p), c.clone());
    }
    check_file(Path::new("mem/spec.hnn"), &files, &common::options())
}

fn codes(c: &Checked) -> Vec<Code> {
    c.diagnostics.iter().map(|d| d.code).collect()
}

fn assert_code(c: &Checked, code: Code) {
    assert!(codes(c).contains(&code), "expected {code:?}, got {:?}", codes(c));
}

#[test]
fn invalid_utf8() {
    assert_code(&check_bytes(b"system A { state x\xff\xfe }", &[]), Code::InvalidUtf8);
}

#[test]
fn binary_file() {
    let bytes: Vec<u8> = (0..4096u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).chain([0u8]).collect();
    assert_code(&check_bytes(&bytes, &[]), Code::BinaryFile);
}

#[test]
fn twenty_thousand_nested_parentheses() {
    let spec = format!("const c = {}1{}", "(".repeat(20_000), ")".repeat(20_000));
    assert_code(&check_bytes(spec.as_bytes(), &[]), Code::TooDeep);
    let braces = format!("system A {}", "{".repeat(20_000));
    assert_code(&check_bytes(braces.as_bytes(), &[]), Code::TooDeep);
}

#[test]
fn long_operator_chains() {
    let flat = format!("const c = 1{}", " + 1".repeat(100_000));
    assert_code(&check_bytes(flat.as_bytes(), &[]), Code::TooDeep);
    let negs = format!("const c = {}1", "-".repeat(100_000));
    assert_code(&check_bytes(negs.as_bytes(), &[]), Code::TooDeep);
    let powers = format!("const c = 2{}", "^2".repeat(100_000));
    assert_code(&check_bytes(powers.as_bytes(), &[]), Code::TooDeep);
    let calls = format!("const c = {}1{}", "abs(".repeat(60), ")".repeat(60));
    assert!(!check_bytes(calls.as_bytes(), &[]).has_errors(), "60 nested calls are fine");
}

#[test]
fn huge_numbers() {
    let c = check_bytes(b"const big = 1e400\nconst ok = 1e300 * 1e300", &[]);
    assert_code(&c, Code::NumberRange);
    assert_code(&c, Code::ConstUndefined);
}

#[test]
fn nan_and_inf_in_network_files() {
    let spec =
        b"system S { state x; input u; der x = u }\nnetwork n = \"n.json\"\nplanner P for S { every 1 s; u = n(x) }";
    for bad in ["NaN", "Infinity", "1e400"] {
        let json = format!(
            r#"{{"format":"hnnc-network","version":1,"inputs":1,"layers":[{{"weights":[[{bad}]],"bias":[0],"activation":"linear"}}]}}"#
        );
        let c = check_bytes(spec, &[("n.json", json.into_bytes())]);
        assert_code(&c, Code::NetworkMalformed);
    }
    let polar = "1\n1\n0\nAffine\nnan\n0\n0\n1\n";
    let spec2 =
        b"system S { state x; input u; der x = u }\nnetwork n = \"n.polar\"\nplanner P for S { every 1 s; u = n(x) }";
    assert_code(&check_bytes(spec2, &[("n.polar", polar.into())]), Code::NetworkMalformed);
}

#[test]
fn huge_file() {
    let mut spec = b"// ".to_vec();
    spec.resize(hnnc::syntax::MAX_SOURCE_BYTES + 1, b'x');
    assert_code(&check_bytes(&spec, &[]), Code::FileTooLarge);
}

#[test]
fn many_items_are_all_checked() {
    let mut spec = String::new();
    for i in 0..2_000 {
        spec.push_str(&format!("const c{i} = {i} * unknown{i}\n"));
    }
    let c = check_bytes(spec.as_bytes(), &[]);
    assert_eq!(codes(&c).iter().filter(|k| **k == Code::UnknownName).count(), 2_000);
}

#[test]
fn unterminated_things() {
    assert_code(&check_bytes(b"system A { state x } /* never closed", &[]), Code::UnterminatedComment);
    assert!(check_bytes(b"network n = \"no closing quote\nsystem A { state x; der x = 0 }", &[]).has_errors());
    assert_code(&check_bytes(b"system A { state x", &[]), Code::Unclosed);
    assert_code(&check_bytes(b"system A { state x }}", &[]), Code::Unmatched);
}

#[test]
fn the_binary_exits_2_without_a_backtrace() {
    let dir = std::env::temp_dir().join(format!("hnnc-hostile-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let cases: [(&str, Vec<u8>); 3] = [
        ("utf8.hnn", b"system \xff".to_vec()),
        ("deep.hnn", format!("const c = {}", "(".repeat(50_000)).into_bytes()),
        ("garbage.hnn", (0..10_000u32).map(|i| (i * 7919 % 251) as u8).collect()),
    ];
    for (name, bytes) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap_or_default();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hnnc")).arg("check").arg(&path).output();
        let Ok(out) = out else { panic!("could not run hnnc") };
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(!stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"), "{name}: {stderr}");
    }
    let missing = std::process::Command::new(env!("CARGO_BIN_EXE_hnnc")).args(["check", "no/such/file.hnn"]).output();
    assert_eq!(missing.ok().and_then(|o| o.status.code()), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Symbols, names and literals of the language, beside its keywords, for random token streams.
const EXTRA_TOKENS: &[&str] = &[
    "std.vehicles",
    "x",
    "y",
    "u",
    "mu",
    "kappa",
    "t",
    "S",
    "P",
    "Q",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ",",
    ";",
    ":",
    "=",
    "==",
    "<=",
    ">=",
    "<",
    ">",
    "+",
    "-",
    "*",
    "/",
    "^",
    "0",
    "1",
    "0.5",
    "-3",
    "1e-3",
    "1e400",
    "m",
    "s",
    "m/s^2",
    "rad",
    "\"n.json\"",
    "\"missing.hnn\"",
    "abs",
    "min",
    "clamp",
    "sqrt",
    "sin",
    "\n",
    "///",
    "//",
    "/*",
    "*/",
    "é",
];

/// Every keyword of the grammar and the extra tokens.
fn tokens() -> Vec<&'static str> {
    hnnc::syntax::KEYWORD_WORDS.iter().chain(EXTRA_TOKENS).copied().collect()
}

fn net_file() -> Vec<u8> {
    common::json_net(2, 1).into_bytes()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let _ = check_bytes(&bytes, &[]);
    }

    #[test]
    fn random_token_streams_never_panic(idx in proptest::collection::vec(0..tokens().len(), 0..300)) {
        let tokens = tokens();
        let text: Vec<&str> = idx.iter().map(|i| tokens[*i]).collect();
        let _ = check_bytes(text.join(" ").as_bytes(), &[("n.json", net_file())]);
    }

    #[test]
    fn mutated_reference_specs_never_panic(cut in 0usize..4000, insert in 0..tokens().len(), which in 0usize..3) {
        let name = ["left_turn", "highway_merging", "reach_benchmark"][which];
        let text = std::fs::read_to_string(common::root().join(format!("tests/reference/{name}.hnn"))).unwrap_or_default();
        let mut cut = cut.min(text.len());
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        let mutated = format!("{} {} {}", &text[..cut], tokens()[insert], &text[cut..]);
        let nets: Vec<(&str, Vec<u8>)> = common::reference_nets().into_iter().map(|(p, c)| (p, c.into_bytes())).collect();
        let _ = check_bytes(mutated.as_bytes(), &nets);
    }
}
