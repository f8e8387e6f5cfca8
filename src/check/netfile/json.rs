//! hnnc's own JSON network format (`"format": "hnnc-network"`, `"version": 1`).
//!
//! Unknown keys are errors (at the top level and inside layers), except inside the
//! free-form `"meta"`. Offsets and scales are per input / per output arrays, or one number
//! meaning "the same for all". Dimensions and finiteness are checked by `super::validate`.

use super::{Activation, Looks, NetFile, NetFileError, NetFormat, mismatch_hint, sniff};
use serde::Deserialize;
use serde::de::{self, Deserializer, IgnoredAny, SeqAccess, Visitor};

const FORMAT_TAG: &str = "hnnc-network";

/// Only the identifying keys; everything else is skipped without being stored.
#[derive(Deserialize)]
struct Probe {
    format: Option<serde_json::Value>,
    version: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNet {
    #[allow(dead_code)]
    format: String,
    #[allow(dead_code)]
    version: u64,
    inputs: usize,
    layers: Vec<RawLayer>,
    input_offset: Option<OneOrMany>,
    input_scale: Option<OneOrMany>,
    output_offset: Option<OneOrMany>,
    output_scale: Option<OneOrMany>,
    #[allow(dead_code)]
    meta: Option<IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayer {
    weights: Vec<Vec<f64>>,
    bias: Vec<f64>,
    activation: Activation,
}

/// A number meaning "all entries", or one number per entry.
enum OneOrMany {
    One(f64),
    Many(Vec<f64>),
}

impl<'de> Deserialize<'de> for OneOrMany {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = OneOrMany;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an array of numbers")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<OneOrMany, E> {
                Ok(OneOrMany::One(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<OneOrMany, E> {
                Ok(OneOrMany::One(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<OneOrMany, E> {
                Ok(OneOrMany::One(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<OneOrMany, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(OneOrMany::Many(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// Turns a serde_json error into a message plus "line L, column C".
fn json_error(e: &serde_json::Error) -> NetFileError {
    let full = e.to_string();
    let msg = match full.rfind(" at line ") {
        Some(i) => &full[..i],
        None => &full,
    };
    let err = NetFileError::new(format!("invalid hnnc network JSON: {msg}"));
    if e.line() > 0 { err.at(format!("line {}, column {}", e.line(), e.column())) } else { err }
}

/// Reads an hnnc JSON network (dimensions are validated by the caller).
pub(super) fn read(bytes: &[u8]) -> Result<NetFile, NetFileError> {
    let looks = sniff(bytes);
    if looks != Looks::Json {
        let what = match looks {
            Looks::Text => "the file is text but not JSON",
            Looks::Onnx => "the file is binary, not JSON",
            _ => "the file is not JSON text",
        };
        return Err(NetFileError::new(what).hint(mismatch_hint(&looks)));
    }
    if bytes.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
        return Err(
            NetFileError::new("the top level of an hnnc network JSON file must be an object `{ ... }`").at("line 1")
        );
    }
    let probe: Probe = serde_json::from_slice(bytes).map_err(|e| json_error(&e))?;
    match probe.format {
        Some(serde_json::Value::String(s)) if s == FORMAT_TAG => {}
        Some(other) => {
            return Err(NetFileError::new(format!(
                "this JSON file is not an hnnc network: its \"format\" is {other}, expected \
                 \"{FORMAT_TAG}\""
            ))
            .at("format"));
        }
        None => {
            return Err(NetFileError::new(format!(
                "this JSON file has no \"format\": \"{FORMAT_TAG}\" key, so it is not an hnnc \
                 network"
            ))
            .at("format"));
        }
    }
    match probe.version {
        Some(v) if v.as_u64() == Some(1) => {}
        Some(v) => {
            return Err(NetFileError::new(format!("unsupported network file version {v}; this hnnc reads version 1"))
                .at("version"));
        }
        None => return Err(NetFileError::new("missing \"version\": 1").at("version")),
    }
    let raw: RawNet = serde_json::from_slice(bytes).map_err(|e| json_error(&e))?;
    let outputs = raw.layers.last().map_or(0, |l| l.bias.len());
    let expand = |v: Option<OneOrMany>, len: usize, default: f64| match v {
        None => vec![default; len],
        Some(OneOrMany::One(x)) => vec![x; len],
        Some(OneOrMany::Many(v)) => v,
    };
    // `inputs` may be absurd (e.g. 10^18); validate() rejects it before anything uses it,
    // so expand the input transforms only for a sane count.
    let n_in = if raw.inputs <= super::MAX_WIDTH { raw.inputs } else { 0 };
    Ok(NetFile {
        format: NetFormat::Json,
        inputs: raw.inputs,
        input_offset: expand(raw.input_offset, n_in, 0.0),
        input_scale: expand(raw.input_scale, n_in, 1.0),
        output_offset: expand(raw.output_offset, outputs, 0.0),
        output_scale: expand(raw.output_scale, outputs, 1.0),
        layers: raw
            .layers
            .into_iter()
            .map(|l| super::Layer { weights: l.weights, bias: l.bias, activation: l.activation })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::super::{NetFormat, read_network};

    fn read(s: &str) -> Result<super::NetFile, super::NetFileError> {
        read_network(s.as_bytes(), NetFormat::Json, None)
    }

    const GOOD: &str = r#"{"format": "hnnc-network", "version": 1, "inputs": 2,
        "layers": [
          {"weights": [[1, -2], [0.5, 0.25], [0, 1]], "bias": [0, 1, -1], "activation": "relu"},
          {"weights": [[1, 1, 1]], "bias": [0.5], "activation": "linear"}],
        "input_offset": [1, 2], "input_scale": 2, "output_scale": [3],
        "meta": {"seed": 7, "data": ["a", {"b": null}]}}"#;

    #[test]
    fn reads_good_file_and_evaluates() {
        let net = read(GOOD).unwrap();
        assert_eq!(net.inputs, 2);
        assert_eq!(net.outputs(), 1);
        assert_eq!(net.input_scale, vec![2.0, 2.0]);
        assert_eq!(net.output_offset, vec![0.0]);
        // x = (2, 3) -> (2,2) -> relu(2-4, 1+0.5+1, 2-1) = (0, 2.5, 1) -> 4.0 -> 3*4 = 12
        assert_eq!(net.eval(&[2.0, 3.0]), vec![12.0]);
    }

    fn err(s: &str) -> String {
        match read(s) {
            Ok(_) => panic!("accepted: {s}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn rejects_wrong_dims() {
        let e = err(&GOOD.replace("[0, 1]]", "[0, 1, 2]]"));
        assert!(e.contains("layers[0].weights[2]") && e.contains("expected 2"), "{e}");
        let e = err(&GOOD.replace("\"bias\": [0.5]", "\"bias\": [0.5, 1]"));
        assert!(e.contains("layers[1].bias"), "{e}");
        let e = err(&GOOD.replace("\"inputs\": 2", "\"inputs\": 3"));
        assert!(e.contains("layers[0].weights[0]"), "{e}");
        let e = err(&GOOD.replace("\"input_offset\": [1, 2]", "\"input_offset\": [1, 2, 3]"));
        assert!(e.contains("input_offset") && e.contains("one per input"), "{e}");
        let e = err(&GOOD.replace("\"output_scale\": [3]", "\"output_scale\": [3, 4]"));
        assert!(e.contains("output_scale"), "{e}");
        let e = err(&GOOD.replace("\"inputs\": 2", "\"inputs\": 0"));
        assert!(e.contains("no inputs"), "{e}");
        let e = err(&GOOD.replace("\"inputs\": 2", "\"inputs\": 1000000000000"));
        assert!(e.contains("limit"), "{e}");
    }

    #[test]
    fn rejects_unknown_and_missing_keys() {
        let e = err(&GOOD.replace("\"meta\"", "\"extra\": 1, \"meta\""));
        assert!(e.contains("unknown field `extra`") && e.contains("line"), "{e}");
        let e = err(&GOOD.replace("\"activation\": \"linear\"", "\"act\": \"linear\""));
        assert!(e.contains("unknown field `act`"), "{e}");
        let e = err(&GOOD.replace("\"bias\": [0.5], ", ""));
        assert!(e.contains("missing field `bias`"), "{e}");
        let e = err(&GOOD.replace("\"inputs\": 2,", ""));
        assert!(e.contains("missing field `inputs`"), "{e}");
        let e = err(&GOOD.replace("\"linear\"", "\"ReLU\""));
        assert!(e.contains("unknown variant `ReLU`"), "{e}");
    }

    #[test]
    fn rejects_wrong_header_and_bad_numbers() {
        let e = err(&GOOD.replace("hnnc-network", "hnnc-report"));
        assert!(e.contains("not an hnnc network") && e.contains("hnnc-report"), "{e}");
        let e = err(&GOOD.replace("\"format\": \"hnnc-network\",", ""));
        assert!(e.contains("no \"format\""), "{e}");
        let e = err(&GOOD.replace("\"version\": 1", "\"version\": 2"));
        assert!(e.contains("version 2"), "{e}");
        let e = err(&GOOD.replace("0.25", "1e400"));
        assert!(e.contains("line 3"), "{e}");
        let e = err(&GOOD.replace("0.25", "NaN"));
        assert!(e.contains("line 3"), "{e}");
        let e = err(&GOOD[..GOOD.len() - 20]);
        assert!(e.contains("EOF"), "{e}");
        let e = err("[\"hnnc-network\", 1, 2, []]");
        assert!(e.contains("must be an object"), "{e}");
    }

    #[test]
    fn detects_other_formats() {
        let e = read("2\n1\n0\nAffine\n1\n2\n3\n0\n1\n").unwrap_err();
        assert!(e.hint.unwrap_or_default().contains("POLAR"));
        let e = read_network(&[0x08, 0x07, 0x12, 0x00, 0xff], NetFormat::Json, None).unwrap_err();
        assert!(e.message.contains("not JSON"), "{e}");
    }
}
