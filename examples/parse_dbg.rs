fn main() {
    let path = std::env::args().nth(1).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut map = hnnc::diag::SourceMap::new();
    let (text, _) = (String::new(), ());
    let id = map.add(path.clone(), String::from_utf8_lossy(&bytes).to_string());
    let (_t, m) = hnnc::syntax::parse_source(id, &bytes);
    let _ = text;
    println!("{} items", m.items.len());
    print!(
        "{}",
        hnnc::diag::render_terminal(&map, &m.diagnostics, false)
    );
}
