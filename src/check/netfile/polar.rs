//! POLAR text networks and their ReachNN variant (layout: `peers/README.md`, section 1).
//!
//! One number or word per line; blank lines, surrounding whitespace and CRLF are tolerated:
//!
//! ```text
//! n_in, n_out, H, h_1 .. h_H,
//! H+1 activation words (ReLU | sigmoid | tanh | Affine; POLAR only, absent in ReachNN),
//! per layer, per neuron: n_prev weights then that neuron's bias (interleaved),
//! offset, scale            (u = scale * (N(x) - offset), for every output)
//! ```
//!
//! Sherlock files are the ReachNN layout without the offset and scale lines. Under
//! `NetFormat::Reachnn` a file that is exactly those two numbers short is read as Sherlock
//! (offset 0, scale 1): Sherlock is a real, published layout, and a ReachNN file cut at
//! exactly that line boundary is far less likely than a Sherlock file. Any other count, and
//! any short file under `NetFormat::Polar`, is an error.

use super::{
    Activation, Layer, Looks, MAX_PARAMS, MAX_WIDTH, NetFile, NetFileError, NetFormat, ReachnnActivation,
    mismatch_hint, sniff,
};

/// Which text layout is expected.
#[derive(Clone, Copy)]
pub(super) enum Variant {
    /// Activation lines present.
    Polar,
    /// No activation lines; the activations come from the spec (`None`: not given).
    Reachnn(Option<ReachnnActivation>),
}

const REACHNN_HINT: &str = "this looks like the ReachNN variant (no activation lines); write \
                            `{ format reachnn; activation ... }` in the spec";
const POLAR_HINT: &str = "this file has activation lines, so it is in the POLAR format; \
                          write `{ format polar }` in the spec (or drop `format reachnn`)";

/// The non-blank lines of the text as (1-based line number, trimmed content).
fn tokens(text: &str) -> impl Iterator<Item = (usize, &str)> + Clone {
    text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())).filter(|(_, l)| !l.is_empty())
}

/// A token for an error message, shortened if long.
fn show(tok: &str) -> String {
    let mut s: String = tok.chars().take(40).collect();
    if s.len() < tok.len() {
        s.push_str("...");
    }
    s
}

fn at_line(line: usize) -> String {
    format!("line {line}")
}

/// Parses one line as a finite number.
fn number(line: usize, tok: &str) -> Result<f64, NetFileError> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => {
            let lower = tok.to_ascii_lowercase();
            let msg = if lower.contains("nan") || lower.contains("inf") {
                format!("'{}' is not a finite number", show(tok))
            } else {
                format!("'{}' is out of the range of a double", show(tok))
            };
            Err(NetFileError::new(msg).at(at_line(line)))
        }
        Err(_) if tok.split_whitespace().nth(1).is_some() => {
            Err(NetFileError::new(format!("expected one number per line, found '{}'", show(tok))).at(at_line(line)))
        }
        Err(_) => Err(NetFileError::new(format!("expected a number, found '{}'", show(tok))).at(at_line(line))),
    }
}

fn activation_word(tok: &str) -> Option<Activation> {
    match tok.to_ascii_lowercase().as_str() {
        "relu" => Some(Activation::Relu),
        "sigmoid" => Some(Activation::Sigmoid),
        "tanh" => Some(Activation::Tanh),
        "affine" => Some(Activation::Linear),
        _ => None,
    }
}

/// Reads the header lines one by one, remembering where the file ended.
struct Header<I> {
    it: I,
    last_line: usize,
}

impl<'a, I: Iterator<Item = (usize, &'a str)> + Clone> Header<I> {
    fn next(&mut self, what: &str) -> Result<(usize, &'a str), NetFileError> {
        match self.it.next() {
            Some((line, tok)) => {
                self.last_line = line;
                Ok((line, tok))
            }
            None => Err(NetFileError::new(format!("the file ends before {what} (truncated header)"))
                .at(at_line(self.last_line))),
        }
    }

    /// A whole number in `min..=MAX_WIDTH`.
    fn count(&mut self, what: &str, min: usize) -> Result<usize, NetFileError> {
        let (line, tok) = self.next(what)?;
        let err = |m: String| Err(NetFileError::new(m).at(at_line(line)));
        match tok.parse::<i64>() {
            Ok(v) if v < min as i64 => {
                err(format!("{what} must be {}, found {v}", if min == 0 { "0 or more" } else { "positive" }))
            }
            Ok(v) if v as u64 > MAX_WIDTH as u64 => err(format!("{what} is {v}, more than the limit of {MAX_WIDTH}")),
            Ok(v) => Ok(v as usize),
            Err(_) => {
                let digits = tok.trim_start_matches(['+', '-']);
                if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
                    err(format!("{what} is {}, more than the limit of {MAX_WIDTH}", show(tok)))
                } else if tok.parse::<f64>().is_ok() {
                    err(format!("{what} must be a whole number, found '{}'", show(tok)))
                } else {
                    err(format!("expected {what} (a whole number), found '{}'", show(tok)))
                }
            }
        }
    }
}

/// Where the `found`-th number after the header falls, for "file ends inside ..." messages.
fn position(sizes: &[usize], found: usize) -> String {
    let mut left = found;
    for (k, w) in sizes.windows(2).enumerate() {
        let per = w[0] + 1;
        let n = w[1] * per;
        if left < n {
            let (i, j) = (left / per, left % per);
            let what = if j == w[0] { "bias".to_string() } else { format!("weight {}", j + 1) };
            return format!("layer {} (neuron {}, {what})", k + 1, i + 1);
        }
        left -= n;
    }
    if left == 0 { "the output offset".to_string() } else { "the output scale".to_string() }
}

/// Decodes the bytes as text, with mismatch hints for binary and JSON content.
fn text_of(bytes: &[u8]) -> Result<&str, NetFileError> {
    let looks = sniff(bytes);
    if looks == Looks::Onnx || looks == Looks::Json {
        let what = if looks == Looks::Json {
            "the file is JSON, not POLAR text"
        } else {
            "the file is binary, not POLAR text"
        };
        return Err(NetFileError::new(what).hint(mismatch_hint(&looks)));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count();
        let byte = bytes.get(e.valid_up_to()).copied().unwrap_or(0);
        NetFileError::new(format!("the file is not valid UTF-8 text (byte 0x{byte:02x})"))
            .at(at_line(line))
            .hint("POLAR networks are plain text, one number or word per line")
    })?;
    if let Some(pos) = text.bytes().position(|b| b < 0x20 && !matches!(b, b'\n' | b'\r' | b'\t')) {
        let line = 1 + text.as_bytes()[..pos].iter().filter(|&&b| b == b'\n').count();
        return Err(NetFileError::new("the file contains binary data (control characters)")
            .at(at_line(line))
            .hint("POLAR networks are plain text, one number or word per line"));
    }
    Ok(text)
}

/// Reads a POLAR or ReachNN text network (dimensions re-checked by the caller).
pub(super) fn read(bytes: &[u8], variant: Variant) -> Result<NetFile, NetFileError> {
    let text = text_of(bytes)?;
    let mut h = Header { it: tokens(text), last_line: 1 };
    let n_in = h.count("the number of inputs", 1)?;
    let n_out = h.count("the number of outputs", 1)?;
    let n_hidden = h.count("the number of hidden layers", 0)?;
    let mut sizes = vec![n_in];
    for k in 1..=n_hidden {
        sizes.push(h.count(&format!("the size of hidden layer {k}"), 1)?);
    }
    sizes.push(n_out);

    let acts = match variant {
        Variant::Polar => read_activations(&mut h, n_hidden)?,
        Variant::Reachnn(given) => {
            if let Some((line, tok)) = h.it.clone().next()
                && activation_word(tok).is_some()
            {
                return Err(NetFileError::new(format!(
                    "found the activation '{}' where the ReachNN variant has its first weight",
                    show(tok)
                ))
                .at(at_line(line))
                .hint(POLAR_HINT));
            }
            let Some(a) = given else {
                return Err(NetFileError::new(
                    "a ReachNN network file has no activation lines, and the spec gives none",
                )
                .hint("write `{ format reachnn; activation relu }` in the spec (or tanh, sigmoid, ...)"));
            };
            let mut v = vec![a.hidden; n_hidden];
            v.push(a.output);
            v
        }
    };

    let mut params = 0usize;
    for w in sizes.windows(2) {
        params = w[1].checked_mul(w[0] + 1).and_then(|p| p.checked_add(params)).unwrap_or(usize::MAX);
    }
    if params > MAX_PARAMS {
        return Err(NetFileError::new(format!(
            "the header declares layers of sizes {sizes:?}: more than {MAX_PARAMS} weights and \
             biases, the limit"
        ))
        .at(at_line(h.last_line)));
    }
    let expected = params + 2;

    // Pass 1: every number finite, count them; nothing is stored.
    let body = h.it.clone();
    let (mut found, mut last_line, mut extra) = (0usize, h.last_line, None);
    for (line, tok) in body.clone() {
        if found < expected {
            number(line, tok)?;
            last_line = line;
        } else if extra.is_none() {
            extra = Some((line, tok));
        }
        found += 1;
    }
    let sherlock = matches!(variant, Variant::Reachnn(_)) && found == params;
    if let Some((line, tok)) = extra {
        return Err(NetFileError::new(format!(
            "the network ends at line {last_line} ({expected} numbers after the header: {params} \
             weights and biases, the offset and the scale), but the file goes on with {} more \
             line(s), starting with '{}'",
            found - expected,
            show(tok)
        ))
        .at(at_line(line))
        .hint("check the layer sizes in the header"));
    }
    if found < expected && !sherlock {
        let mut e = NetFileError::new(format!(
            "the file ends inside {}: it has {found} numbers after the header, the header \
             (layer sizes {sizes:?}) needs {expected} ({params} weights and biases, the offset \
             and the scale)",
            position(&sizes, found)
        ))
        .at(at_line(last_line));
        if matches!(variant, Variant::Polar) && found == params {
            e = e.hint("the offset and scale lines are missing; add `0` and `1` at the end");
        }
        return Err(e);
    }

    // Pass 2: the count is verified, so the allocations below are justified by the file.
    let mut nums = body.map(|(line, tok)| number(line, tok));
    let mut next = || nums.next().unwrap_or(Ok(0.0));
    let mut layers = Vec::with_capacity(acts.len());
    for (w, act) in sizes.windows(2).zip(&acts) {
        let (n_prev, n) = (w[0], w[1]);
        let mut weights = Vec::with_capacity(n);
        let mut bias = Vec::with_capacity(n);
        for _ in 0..n {
            let mut row = Vec::with_capacity(n_prev);
            for _ in 0..n_prev {
                row.push(next()?);
            }
            weights.push(row);
            bias.push(next()?);
        }
        layers.push(Layer { weights, bias, activation: *act });
    }
    let (offset, scale) = if sherlock { (0.0, 1.0) } else { (next()?, next()?) };
    Ok(NetFile {
        format: match variant {
            Variant::Polar => NetFormat::Polar,
            Variant::Reachnn(_) => NetFormat::Reachnn,
        },
        inputs: n_in,
        layers,
        input_offset: vec![0.0; n_in],
        input_scale: vec![1.0; n_in],
        output_offset: vec![offset; n_out],
        output_scale: vec![scale; n_out],
    })
}

fn read_activations<'a, I>(h: &mut Header<I>, n_hidden: usize) -> Result<Vec<Activation>, NetFileError>
where
    I: Iterator<Item = (usize, &'a str)> + Clone,
{
    let mut acts = Vec::new();
    for k in 0..=n_hidden {
        let what = if k < n_hidden {
            format!("the activation of hidden layer {}", k + 1)
        } else {
            "the activation of the output layer".to_string()
        };
        let (line, tok) = h.next(&what)?;
        match activation_word(tok) {
            Some(a) => acts.push(a),
            None if tok.parse::<f64>().is_ok() => {
                return Err(NetFileError::new(format!(
                    "expected {what} (ReLU, sigmoid, tanh or Affine), found the number {}",
                    show(tok)
                ))
                .at(at_line(line))
                .hint(REACHNN_HINT));
            }
            None => {
                return Err(NetFileError::new(format!(
                    "unknown activation '{}' for {what}; expected ReLU, sigmoid, tanh or Affine",
                    show(tok)
                ))
                .at(at_line(line)));
            }
        }
    }
    Ok(acts)
}

#[cfg(test)]
mod tests {
    use super::super::{Activation, NetFileError, NetFormat, ReachnnActivation, read_network};

    /// 2 -> 2 -> 1 with ReLU then Affine, offset 1, scale 2.
    const TINY: &str = "2\n1\n1\n2\nReLU\nAffine\n1\n2\n0.5\n-1\n1\n0\n3\n-1\n0.25\n1\n2\n";

    fn polar(s: &str) -> Result<super::NetFile, NetFileError> {
        read_network(s.as_bytes(), NetFormat::Polar, None)
    }

    fn err(s: &str) -> NetFileError {
        match polar(s) {
            Ok(_) => panic!("accepted: {s:?}"),
            Err(e) => e,
        }
    }

    #[test]
    fn tiny_interleaved_layout() {
        let net = polar(TINY).unwrap();
        assert_eq!(net.layers[0].weights, vec![vec![1.0, 2.0], vec![-1.0, 1.0]]);
        assert_eq!(net.layers[0].bias, vec![0.5, 0.0]);
        assert_eq!(net.layers[1].weights, vec![vec![3.0, -1.0]]);
        assert_eq!(net.layers[1].bias, vec![0.25]);
        assert_eq!(net.layers[1].activation, Activation::Linear);
        // x=(1,1): h = relu(3.5, 0) -> 10.5 + 0.25 = 10.75 -> 2 * (10.75 - 1) = 19.5
        assert_eq!(net.eval(&[1.0, 1.0]), vec![19.5]);
    }

    #[test]
    fn tolerates_blank_lines_whitespace_crlf_case() {
        let messy = format!("\n  {}  \r\n\r\n", TINY.replace('\n', " \r\n\n").replace("ReLU", "relu"));
        assert_eq!(polar(&messy).unwrap(), polar(TINY).unwrap());
        let bom = format!("\u{feff}{TINY}");
        assert_eq!(polar(&bom).unwrap(), polar(TINY).unwrap());
    }

    #[test]
    fn truncated_and_extra() {
        let short = &TINY[..TINY.len() - 4]; // drops "1\n2\n"... keeps up to line 15
        let e = err(short);
        assert!(e.message.contains("needs 11") && e.message.contains("has 9"), "{e}");
        assert!(e.message.contains("the output offset"), "{e}");
        assert_eq!(e.location.as_deref(), Some("line 15"));
        let e = err(&TINY[..20]);
        assert!(e.message.contains("layer 1 (neuron"), "{e}");
        let e = err(&format!("{TINY}7\n8\n"));
        assert!(e.message.contains("2 more line") && e.message.contains("'7'"), "{e}");
        assert_eq!(e.location.as_deref(), Some("line 18"));
        let e = err("2\n1\n");
        assert!(e.message.contains("number of hidden layers"), "{e}");
    }

    #[test]
    fn bad_numbers_name_their_line() {
        for (bad, want) in [
            ("nan", "not a finite"),
            ("inf", "not a finite"),
            ("-Infinity", "not a finite"),
            ("1e400", "out of the range"),
            ("0x12", "expected a number"),
            ("1 2", "one number per line"),
        ] {
            let e = err(&TINY.replacen("0.5", bad, 1));
            assert!(e.message.contains(want), "{bad}: {e}");
            assert_eq!(e.location.as_deref(), Some("line 9"), "{bad}");
        }
    }

    #[test]
    fn bad_header() {
        let e = err(&TINY.replacen("1\n1\n2\n", "1\n-1\n2\n", 1));
        assert!(e.message.contains("0 or more") && e.message.contains("-1"), "{e}");
        let e = err(&TINY.replacen("2\n1\n", "-2\n1\n", 1));
        assert!(e.message.contains("positive"), "{e}");
        let e = err(&TINY.replacen("2\n1\n", "2.5\n1\n", 1));
        assert!(e.message.contains("whole number"), "{e}");
        let e = err(&TINY.replacen("2\nReLU", "999999\nReLU", 1));
        assert!(e.message.contains("needs"), "{e}");
        let e = err(&TINY.replacen("2\nReLU", "99999999999\nReLU", 1));
        assert!(e.message.contains("limit"), "{e}");
        // Within the width limit but over the parameter limit: rejected before reading on.
        let e = err("1000000\n1000000\n1\n1000000\nReLU\nReLU\n1\n");
        assert!(e.message.contains("limit"), "{e}");
        let e = err(&TINY.replace("Affine", "softplus"));
        assert!(e.message.contains("unknown activation 'softplus'"), "{e}");
    }

    #[test]
    fn reachnn_variant_and_mismatches() {
        let reachnn = TINY.replace("ReLU\nAffine\n", "");
        // POLAR reader on a ReachNN file: a number where an activation should be.
        let e = err(&reachnn);
        assert!(e.hint.as_deref().unwrap_or("").contains("format reachnn"), "{e}");
        assert_eq!(e.location.as_deref(), Some("line 5"));
        // ReachNN reader without activations in the spec.
        let e = read_network(reachnn.as_bytes(), NetFormat::Reachnn, None).unwrap_err();
        assert!(e.hint.as_deref().unwrap_or("").contains("activation relu"), "{e}");
        let act = ReachnnActivation { hidden: Activation::Relu, output: Activation::Linear };
        let net = read_network(reachnn.as_bytes(), NetFormat::Reachnn, Some(act)).unwrap();
        assert_eq!(net.format, NetFormat::Reachnn);
        assert_eq!(net.eval(&[1.0, 1.0]), polar(TINY).unwrap().eval(&[1.0, 1.0]));
        // ReachNN reader on a POLAR file.
        let e = read_network(TINY.as_bytes(), NetFormat::Reachnn, Some(act)).unwrap_err();
        assert!(e.hint.as_deref().unwrap_or("").contains("format polar"), "{e}");
        // Sherlock: no offset/scale lines, accepted under Reachnn only.
        let sherlock = reachnn.strip_suffix("1\n2\n").unwrap();
        let net = read_network(sherlock.as_bytes(), NetFormat::Reachnn, Some(act)).unwrap();
        assert_eq!((net.output_offset[0], net.output_scale[0]), (0.0, 1.0));
        let e = err(TINY.strip_suffix("1\n2\n").unwrap());
        assert!(e.hint.as_deref().unwrap_or("").contains("offset and scale"), "{e}");
        // One short is never Sherlock.
        let e = read_network(reachnn.strip_suffix("2\n").unwrap().as_bytes(), NetFormat::Reachnn, Some(act));
        assert!(e.is_err());
    }

    #[test]
    fn other_content() {
        let e = err("{\"format\": \"hnnc-network\"}");
        assert!(e.hint.as_deref().unwrap_or("").contains(".json"), "{e}");
        let e = read_network(b"2\n1\n\xff\xfe\n", NetFormat::Polar, None).unwrap_err();
        assert!(e.message.contains("UTF-8") && e.location.as_deref() == Some("line 3"), "{e}");
        let e = read_network(b"2\n1\n\x00\x01\n", NetFormat::Polar, None).unwrap_err();
        assert!(e.message.contains("binary"), "{e}");
        let e = err("");
        assert!(e.message.contains("empty"), "{e}");
        let e = err(" \n\r\n ");
        assert!(e.message.contains("empty"), "{e}");
    }
}
