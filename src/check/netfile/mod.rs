//! Reading neural-network files (hnnc JSON, POLAR / ReachNN text, ONNX) into one validated
//! feed-forward form, [`NetFile`].
//!
//! Contract of [`read_network`]: it never panics, rejects files over [`MAX_FILE_BYTES`],
//! never allocates on the word of a header count before checking that the file holds the
//! numbers, and every error is a [`NetFileError`] with a sentence, a location and (when a
//! likely cause is known, e.g. a file in another format) a hint.

use std::fmt;

mod json;
mod onnx;
mod polar;

/// Files larger than this (256 MiB) are rejected before they are parsed.
pub const MAX_FILE_BYTES: usize = 256 << 20;
/// Largest accepted layer width (inputs, hidden or outputs).
pub const MAX_WIDTH: usize = 1_000_000;
/// Largest accepted number of weights plus biases over all layers.
pub const MAX_PARAMS: usize = 100_000_000;

/// Which reader a network file goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NetFormat {
    /// hnnc's own JSON (`"format": "hnnc-network"`).
    Json,
    /// POLAR text: header, activation lines, interleaved weights/biases, offset, scale.
    Polar,
    /// POLAR text without the activation lines (ReachNN / ReachNN* / Sherlock).
    Reachnn,
    /// ONNX `ModelProto` of a plain feed-forward network.
    Onnx,
}

/// Activation function of one layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `max(z, 0)`.
    Relu,
    /// `tanh(z)`.
    Tanh,
    /// `1 / (1 + exp(-z))`.
    Sigmoid,
    /// Identity (POLAR's `Affine`).
    Linear,
}

impl Activation {
    /// The activation applied to one pre-activation value (plain floating point, for
    /// evaluation and tests; never for a verdict).
    #[allow(clippy::disallowed_methods)]
    pub fn apply(self, z: f64) -> f64 {
        match self {
            Activation::Relu => z.max(0.0),
            Activation::Tanh => z.tanh(),
            Activation::Sigmoid => 1.0 / (1.0 + (-z).exp()),
            Activation::Linear => z,
        }
    }
}

/// One dense layer: neuron `i` computes `activation(sum_j weights[i][j] * x[j] + bias[i])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// One row per neuron; each row has one entry per input of the layer.
    pub weights: Vec<Vec<f64>>,
    /// One entry per neuron.
    pub bias: Vec<f64>,
    /// Applied to every neuron of the layer.
    pub activation: Activation,
}

/// A fully read, validated feed-forward network.
///
/// Input transform: the first layer sees `(x[j] - input_offset[j]) * input_scale[j]`.
/// Output transform: `y_out[i] = output_scale[i] * (y[i] - output_offset[i])`, where `y` is
/// the last layer's output. ONNX Sub/Add/Mul/Div normalisation maps onto these transforms.
/// All vectors have the lengths the dimensions imply and every number is finite.
#[derive(Debug, Clone, PartialEq)]
pub struct NetFile {
    /// The reader that produced it.
    pub format: NetFormat,
    /// Number of inputs (at least 1).
    pub inputs: usize,
    /// At least one layer; layer `k`'s rows have the width of layer `k - 1` (or `inputs`).
    pub layers: Vec<Layer>,
    /// One per input (0 when the format has none).
    pub input_offset: Vec<f64>,
    /// One per input (1 when the format has none).
    pub input_scale: Vec<f64>,
    /// One per output (POLAR's `offset`, repeated; 0 when the format has none).
    pub output_offset: Vec<f64>,
    /// One per output (POLAR's `scale`, repeated; 1 when the format has none).
    pub output_scale: Vec<f64>,
}

impl NetFile {
    /// Number of outputs (width of the last layer; 0 only for an unvalidated empty network).
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.bias.len())
    }

    /// Plain `f64` forward pass including the input and output transforms (for tests and
    /// simulation, not for verification).
    ///
    /// # Panics
    /// If `x.len() != self.inputs`.
    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        assert_eq!(x.len(), self.inputs, "NetFile::eval: wrong input length");
        let mut v: Vec<f64> =
            x.iter().zip(self.input_offset.iter().zip(&self.input_scale)).map(|(xi, (o, s))| (xi - o) * s).collect();
        for layer in &self.layers {
            v = layer
                .weights
                .iter()
                .zip(&layer.bias)
                .map(|(row, b)| {
                    let z = row.iter().zip(&v).map(|(w, xi)| w * xi).sum::<f64>() + b;
                    layer.activation.apply(z)
                })
                .collect();
        }
        v.iter().zip(self.output_offset.iter().zip(&self.output_scale)).map(|(y, (o, s))| s * (y - o)).collect()
    }
}

/// What is wrong with a file: a sentence a user understands, where it is (`"line 12"`,
/// `"node 'Gemm_0'"`, `"layers[1].weights[3]"`), and optionally what to do about it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetFileError {
    /// What is wrong, as a sentence.
    pub message: String,
    /// Where: `"line 12"`, `"line 3, column 7"`, `"node 'Gemm_0'"`, `"layers[1].bias"`.
    pub location: Option<String>,
    /// A likely fix, e.g. the spec clause for the format the content looks like.
    pub hint: Option<String>,
}

impl NetFileError {
    pub(crate) fn new(message: impl Into<String>) -> Self {
        NetFileError { message: message.into(), location: None, hint: None }
    }

    pub(crate) fn at(mut self, location: impl Into<String>) -> Self {
        self.location = Some(location.into());
        self
    }

    pub(crate) fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }
}

impl fmt::Display for NetFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(loc) = &self.location {
            write!(f, "{loc}: ")?;
        }
        f.write_str(&self.message)?;
        if let Some(h) = &self.hint {
            write!(f, " (hint: {h})")?;
        }
        Ok(())
    }
}

impl std::error::Error for NetFileError {}

/// The format implied by the file name: `.json` -> Json, `.onnx` -> Onnx, anything else
/// (`.polar`, `.nn`, `.txt`, no extension, unknown extensions) -> Polar. Case-insensitive.
/// A wrong guess is harmless: the reader reports a content mismatch with a hint.
pub fn format_from_path(path: &str) -> NetFormat {
    let ext = std::path::Path::new(path).extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("json") => NetFormat::Json,
        Some("onnx") => NetFormat::Onnx,
        _ => NetFormat::Polar,
    }
}

/// Activation given in the spec for the ReachNN variant (it has no activation lines):
/// `hidden` applies to every hidden layer, `output` to the output layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReachnnActivation {
    /// Activation of every hidden layer.
    pub hidden: Activation,
    /// Activation of the output layer.
    pub output: Activation,
}

impl Activation {
    /// `relu`, `tanh`, `sigmoid` or `linear`.
    pub fn from_word(w: &str) -> Option<Activation> {
        Some(match w {
            "relu" => Activation::Relu,
            "tanh" => Activation::Tanh,
            "sigmoid" => Activation::Sigmoid,
            "linear" => Activation::Linear,
            _ => return None,
        })
    }
}

impl ReachnnActivation {
    /// One activation for every layer (`relu`), or `hidden_output` (`relu_tanh`).
    pub fn from_word(w: &str) -> Option<ReachnnActivation> {
        match w.split_once('_') {
            Some((h, o)) => {
                Some(ReachnnActivation { hidden: Activation::from_word(h)?, output: Activation::from_word(o)? })
            }
            None => Activation::from_word(w).map(|a| ReachnnActivation { hidden: a, output: a }),
        }
    }
}

/// Reads and validates a whole network file in the given format.
///
/// `reachnn` is used only by [`NetFormat::Reachnn`] (where it is required); the other
/// formats carry their own activations and ignore it. Never panics, never allocates more
/// than the file justifies; files over [`MAX_FILE_BYTES`], layers wider than [`MAX_WIDTH`]
/// and networks with more than [`MAX_PARAMS`] parameters are rejected.
pub fn read_network(
    bytes: &[u8],
    format: NetFormat,
    reachnn: Option<ReachnnActivation>,
) -> Result<NetFile, NetFileError> {
    if bytes.len() > MAX_FILE_BYTES {
        return Err(NetFileError::new(format!(
            "the file is {} bytes; network files larger than {} bytes (256 MiB) are not read",
            bytes.len(),
            MAX_FILE_BYTES
        )));
    }
    // A UTF-8 byte-order mark is not part of a text format's content.
    let bytes = match format {
        NetFormat::Onnx => bytes,
        _ => bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes),
    };
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(NetFileError::new("the file is empty"));
    }
    let net = match format {
        NetFormat::Json => json::read(bytes)?,
        NetFormat::Polar => polar::read(bytes, polar::Variant::Polar)?,
        NetFormat::Reachnn => polar::read(bytes, polar::Variant::Reachnn(reachnn))?,
        NetFormat::Onnx => onnx::read(bytes)?,
    };
    validate(&net)?;
    Ok(net)
}

/// What the content of a file looks like, for mismatch hints.
#[derive(Debug, PartialEq, Eq)]
enum Looks {
    Json,
    Text,
    Onnx,
    Binary,
}

/// What text content looks like (`Json` or `Text`), or `None` for binary data: invalid
/// UTF-8 or control characters other than tab, CR and LF.
fn sniff_text(bytes: &[u8]) -> Option<Looks> {
    let is_text =
        std::str::from_utf8(bytes).is_ok() && !bytes.iter().any(|&b| b < 0x20 && !matches!(b, b'\n' | b'\r' | b'\t'));
    if !is_text {
        return None;
    }
    let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
    if matches!(first, Some(b'{') | Some(b'[')) { Some(Looks::Json) } else { Some(Looks::Text) }
}

/// Guesses the kind of content (binary data is test-decoded as ONNX).
fn sniff(bytes: &[u8]) -> Looks {
    match sniff_text(bytes) {
        Some(looks) => looks,
        None if onnx::looks_like_onnx(bytes) => Looks::Onnx,
        None => Looks::Binary,
    }
}

/// The hint for a file whose content suggests another format than the one it was read as.
fn mismatch_hint(looks: &Looks) -> &'static str {
    match looks {
        Looks::Json => "this looks like JSON; name the file .json or write `{ format json }` in the spec",
        Looks::Text => {
            "this looks like a POLAR/ReachNN text network; name the file .polar or write \
             `{ format polar }` (or `{ format reachnn; activation ... }`) in the spec"
        }
        Looks::Onnx => {
            "this looks like an ONNX model; name the file .onnx or write `{ format onnx }` in \
             the spec"
        }
        Looks::Binary => "the file is binary data, not a network in any format hnnc reads",
    }
}

/// Checks every dimension, limit and number of a network built by any reader.
fn validate(net: &NetFile) -> Result<(), NetFileError> {
    if net.inputs == 0 {
        return Err(NetFileError::new("the network has no inputs").at("inputs"));
    }
    if net.inputs > MAX_WIDTH {
        return Err(
            NetFileError::new(format!("{} inputs is more than the limit of {MAX_WIDTH}", net.inputs)).at("inputs")
        );
    }
    if net.layers.is_empty() {
        return Err(NetFileError::new("the network has no layers").at("layers"));
    }
    let mut width = net.inputs;
    let mut params = 0usize;
    for (k, layer) in net.layers.iter().enumerate() {
        let n = layer.weights.len();
        if n == 0 {
            return Err(NetFileError::new("the layer has no neurons").at(format!("layers[{k}]")));
        }
        if n > MAX_WIDTH {
            return Err(NetFileError::new(format!("the layer has {n} neurons, more than the limit of {MAX_WIDTH}"))
                .at(format!("layers[{k}]")));
        }
        if layer.bias.len() != n {
            return Err(NetFileError::new(format!(
                "the bias has {} but the layer has {n} neurons (weight rows)",
                entries(layer.bias.len())
            ))
            .at(format!("layers[{k}].bias")));
        }
        for (i, row) in layer.weights.iter().enumerate() {
            if row.len() != width {
                let what =
                    if k == 0 { "the number of inputs".to_string() } else { format!("the width of layers[{}]", k - 1) };
                return Err(NetFileError::new(format!(
                    "the weight row has {}, expected {width} ({what})",
                    entries(row.len())
                ))
                .at(format!("layers[{k}].weights[{i}]")));
            }
            if let Some(j) = row.iter().position(|w| !w.is_finite()) {
                return Err(NetFileError::new(format!("weight {} is not finite", row[j]))
                    .at(format!("layers[{k}].weights[{i}][{j}]")));
            }
        }
        check_finite(&layer.bias, &format!("layers[{k}].bias"))?;
        params = params.saturating_add(n.saturating_mul(width + 1));
        if params > MAX_PARAMS {
            return Err(NetFileError::new(format!(
                "the network has more than {MAX_PARAMS} parameters (weights and biases)"
            ))
            .at(format!("layers[{k}]")));
        }
        width = n;
    }
    let checks = [
        (&net.input_offset, net.inputs, "input_offset", "input"),
        (&net.input_scale, net.inputs, "input_scale", "input"),
        (&net.output_offset, width, "output_offset", "output"),
        (&net.output_scale, width, "output_scale", "output"),
    ];
    for (v, len, name, per) in checks {
        if v.len() != len {
            return Err(
                NetFileError::new(format!("{name} has {}, expected {len} (one per {per})", entries(v.len()))).at(name)
            );
        }
        check_finite(v, name)?;
    }
    Ok(())
}

/// "1 entry", "3 entries".
fn entries(n: usize) -> String {
    if n == 1 { "1 entry".to_string() } else { format!("{n} entries") }
}

fn check_finite(v: &[f64], name: &str) -> Result<(), NetFileError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(j) => Err(NetFileError::new(format!("value {} is not finite", v[j])).at(format!("{name}[{j}]"))),
        None => Ok(()),
    }
}
