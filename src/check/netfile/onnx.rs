//! ONNX feed-forward networks, decoded with the `protobuf` / `onnx-protobuf` crates.
//!
//! The graph is walked from its single data input to its single output along the data
//! path; every node on it must be one of: `Gemm` (transA = 0, transB 0/1, alpha, beta),
//! `MatMul` (weights stored (in, out)), `Add`/`Sub`/`Mul`/`Div` by a constant, `Relu`,
//! `Tanh`, `Sigmoid`, `Flatten`/`Reshape` of a single vector and `Identity`. Constants are
//! initializers (float_data, double_data, int64/int32 data or little-endian raw_data) or
//! `Constant` nodes (and `Identity` of a constant).
//!
//! Mapping: a linear node opens a layer; elementwise constants after it fold into its
//! weights and bias (this is how MatMul + Add becomes one layer); an activation closes it
//! (a linear node or the end closes it as `Linear`). Elementwise constants before the first
//! linear node become `input_offset`/`input_scale`, after the last layer's activation
//! `output_offset`/`output_scale`, and between an activation and the next linear node they
//! fold into that node's columns. The input count comes from the first weight matrix and is
//! cross-checked with the graph input's shape when its last dimension is concrete.
//!
//! Known limit: protobuf 3.4 may reserve up to about 80 MB for a packed field whose declared
//! length exceeds the file before it notices the truncation (memory is released at once).

use super::{Activation, Layer, NetFile, NetFileError, NetFormat, mismatch_hint, sniff_text};
use onnx_protobuf::attribute_proto::AttributeType;
use onnx_protobuf::tensor_shape_proto::dimension::Value as Dim;
use onnx_protobuf::type_proto::Value as TypeValue;
use onnx_protobuf::{AttributeProto, Message, ModelProto, NodeProto, TensorProto, ValueInfoProto};
use std::collections::HashMap;

const SUPPORTED: &str = "Gemm, MatMul, Add, Sub, Mul, Div, Relu, Tanh, Sigmoid, Flatten, \
                         Reshape, Identity and Constant";

/// True if the bytes decode as an ONNX model with at least one node (for mismatch hints).
pub(super) fn looks_like_onnx(bytes: &[u8]) -> bool {
    ModelProto::parse_from_bytes(bytes).is_ok_and(|m| m.graph.as_ref().is_some_and(|g| !g.node.is_empty()))
}

/// A constant tensor: its dims and its values as f64 (row-major).
struct Const {
    dims: Vec<i64>,
    values: Vec<f64>,
}

fn node_loc(idx: usize, n: &NodeProto) -> String {
    if n.name.is_empty() { format!("node #{idx} ({})", n.op_type) } else { format!("node '{}'", n.name) }
}

/// Decodes a tensor's values (float, double, int64, int32) from its typed or raw field.
fn tensor(t: &TensorProto, loc: &str) -> Result<Const, NetFileError> {
    let err = |m: String| NetFileError::new(m).at(loc.to_string());
    if !t.external_data.is_empty() || t.data_location.value() == 1 {
        return Err(err(format!("tensor '{}' keeps its data in an external file, which hnnc does not read", t.name)));
    }
    let mut count = 1usize;
    for &d in &t.dims {
        count = usize::try_from(d)
            .ok()
            .and_then(|d| count.checked_mul(d))
            .ok_or_else(|| err(format!("tensor '{}' has an invalid shape {:?}", t.name, t.dims)))?;
    }
    let raw = &t.raw_data;
    let (size, typed_len) = match t.data_type {
        1 => (4, t.float_data.len()),
        11 => (8, t.double_data.len()),
        7 => (8, t.int64_data.len()),
        6 => (4, t.int32_data.len()),
        dt => {
            return Err(err(format!(
                "tensor '{}' has ONNX data type {dt}; hnnc reads float (1), double (11), and \
                 int64 (7) / int32 (6) for shapes",
                t.name
            )));
        }
    };
    let stored = if raw.is_empty() { typed_len } else { raw.len() / size };
    if stored != count || (!raw.is_empty() && !raw.len().is_multiple_of(size)) {
        return Err(err(format!("tensor '{}' has shape {:?} ({count} values) but stores {stored}", t.name, t.dims)));
    }
    let values: Vec<f64> = if raw.is_empty() {
        match t.data_type {
            1 => t.float_data.iter().map(|&x| f64::from(x)).collect(),
            11 => t.double_data.clone(),
            7 => t.int64_data.iter().map(|&x| x as f64).collect(),
            _ => t.int32_data.iter().map(|&x| f64::from(x)).collect(),
        }
    } else {
        raw.chunks_exact(size)
            .map(|c| {
                let mut b = [0u8; 8];
                b[..size].copy_from_slice(c);
                let [b0, b1, b2, b3, ..] = b;
                match t.data_type {
                    1 => f64::from(f32::from_le_bytes([b0, b1, b2, b3])),
                    11 => f64::from_le_bytes(b),
                    7 => i64::from_le_bytes(b) as f64,
                    _ => f64::from(i32::from_le_bytes([b0, b1, b2, b3])),
                }
            })
            .collect()
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(err(format!("tensor '{}' holds a non-finite value ({}) at index {i}", t.name, values[i])));
    }
    Ok(Const { dims: t.dims.clone(), values })
}

fn attr<'a>(n: &'a NodeProto, name: &str) -> Option<&'a AttributeProto> {
    n.attribute.iter().find(|a| a.name == name)
}

fn attr_int(n: &NodeProto, name: &str, default: i64, loc: &str) -> Result<i64, NetFileError> {
    match attr(n, name) {
        None => Ok(default),
        Some(a) if a.type_.enum_value() == Ok(AttributeType::INT) => Ok(a.i),
        Some(_) => Err(NetFileError::new(format!("attribute '{name}' must be an integer")).at(loc.to_string())),
    }
}

fn attr_float(n: &NodeProto, name: &str, default: f64, loc: &str) -> Result<f64, NetFileError> {
    match attr(n, name) {
        None => Ok(default),
        Some(a) if a.type_.enum_value() == Ok(AttributeType::FLOAT) && a.f.is_finite() => Ok(f64::from(a.f)),
        Some(_) => Err(NetFileError::new(format!("attribute '{name}' must be a finite float")).at(loc.to_string())),
    }
}

/// The value of a `Constant` node.
fn constant_node(n: &NodeProto, loc: &str) -> Result<Const, NetFileError> {
    let a = n.attribute.first().filter(|_| n.attribute.len() == 1);
    let vector = |values: Vec<f64>| Const { dims: vec![values.len() as i64], values };
    match a.map(|a| (a.name.as_str(), a)) {
        Some(("value", a)) => match a.t.as_ref() {
            Some(t) => tensor(t, loc),
            None => Err(NetFileError::new("Constant without a tensor").at(loc.to_string())),
        },
        Some(("value_float", a)) => Ok(Const { dims: vec![], values: vec![f64::from(a.f)] }),
        Some(("value_floats", a)) => Ok(vector(a.floats.iter().map(|&x| f64::from(x)).collect())),
        Some(("value_int", a)) => Ok(Const { dims: vec![], values: vec![a.i as f64] }),
        Some(("value_ints", a)) => Ok(vector(a.ints.iter().map(|&x| x as f64).collect())),
        _ => Err(NetFileError::new("unsupported Constant: hnnc reads value, value_float(s) and value_int(s)")
            .at(loc.to_string())),
    }
}

/// Elementwise operation with a constant `c` on the data vector `x`.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Op {
    Add,
    /// x - c
    Sub,
    /// c - x
    RSub,
    Mul,
    Div,
}

/// `y = (x - offset) * scale`, entries of length 1 broadcast.
#[derive(Clone)]
struct Transform {
    offset: Vec<f64>,
    scale: Vec<f64>,
}

impl Transform {
    fn identity() -> Self {
        Transform { offset: vec![0.0], scale: vec![1.0] }
    }

    fn len(&self) -> usize {
        self.offset.len()
    }

    /// Broadcast to `n` entries (the caller has checked that the length is 1 or `n`).
    fn expand(mut self, n: usize) -> Self {
        if self.len() == 1 && n != 1 {
            self.offset = vec![self.offset[0]; n];
            self.scale = vec![self.scale[0]; n];
        }
        self
    }
}

/// Entry `i` of a broadcast vector (length 1 or longer).
fn at(v: &[f64], i: usize) -> f64 {
    if v.len() == 1 { v[0] } else { v[i] }
}

/// Builds layers from the nodes on the data path, in order.
struct Builder {
    layers: Vec<Layer>,
    /// A linear layer whose activation is not known yet.
    open: Option<(Vec<Vec<f64>>, Vec<f64>)>,
    /// Elementwise transform since the last closed layer (or the input).
    pre: Transform,
    input: Option<Transform>,
    inputs: usize,
}

impl Builder {
    /// Width of the data vector, if known (unknown before the first linear node).
    fn width(&self) -> Option<usize> {
        match (&self.open, self.layers.last()) {
            (Some((_, b)), _) => Some(b.len()),
            (None, Some(l)) => Some(l.bias.len()),
            (None, None) => None,
        }
    }

    fn elementwise(&mut self, op: Op, c: &[f64], loc: &str) -> Result<(), NetFileError> {
        let err = |m: String| Err(NetFileError::new(m).at(loc.to_string()));
        let want = self.width().or((self.pre.len() > 1).then_some(self.pre.len()));
        if let Some(w) = want
            && c.len() != 1
            && c.len() != w
        {
            return err(format!("the constant has {} values but the data vector has {w}", c.len()));
        }
        if matches!(op, Op::Mul | Op::Div) && c.contains(&0.0) {
            let what = if op == Op::Mul { "multiplies" } else { "divides" };
            return err(format!("the node {what} by zero, which hnnc does not support"));
        }
        if let Some((w, b)) = &mut self.open {
            for (i, (row, bi)) in w.iter_mut().zip(b.iter_mut()).enumerate() {
                let ci = at(c, i);
                match op {
                    Op::Add => *bi += ci,
                    Op::Sub => *bi -= ci,
                    Op::RSub => {
                        row.iter_mut().for_each(|x| *x = -*x);
                        *bi = ci - *bi;
                    }
                    Op::Mul => {
                        row.iter_mut().for_each(|x| *x *= ci);
                        *bi *= ci;
                    }
                    Op::Div => {
                        row.iter_mut().for_each(|x| *x /= ci);
                        *bi /= ci;
                    }
                }
            }
            return Ok(());
        }
        let n = self.pre.len().max(c.len());
        let mut t = std::mem::replace(&mut self.pre, Transform::identity()).expand(n);
        for i in 0..n {
            let (o, s, ci) = (&mut t.offset[i], &mut t.scale[i], at(c, i));
            match op {
                Op::Add => *o -= ci / *s,
                Op::Sub => *o += ci / *s,
                Op::RSub => {
                    *o += ci / *s;
                    *s = -*s;
                }
                Op::Mul => *s *= ci,
                Op::Div => *s /= ci,
            }
        }
        self.pre = t;
        Ok(())
    }

    /// A linear node with weights `w` (one row per neuron) and bias `b`.
    fn linear(&mut self, mut w: Vec<Vec<f64>>, mut b: Vec<f64>, n_in: usize, loc: &str) -> Result<(), NetFileError> {
        let known = self.width().or((self.pre.len() > 1).then_some(self.pre.len()));
        if let Some(width) = known
            && width != n_in
        {
            return Err(NetFileError::new(format!(
                "the weight matrix takes {n_in} inputs but the data vector has {width} entries"
            ))
            .at(loc.to_string()));
        }
        if let Some((w0, b0)) = self.open.take() {
            self.layers.push(Layer { weights: w0, bias: b0, activation: Activation::Linear });
        }
        let pre = std::mem::replace(&mut self.pre, Transform::identity()).expand(n_in);
        if self.layers.is_empty() {
            self.input = Some(pre);
            self.inputs = n_in;
        } else {
            // W ((x - o) * s) + b = (W diag(s)) x + (b - W diag(s) o)
            for (row, bi) in w.iter_mut().zip(b.iter_mut()) {
                for (j, wij) in row.iter_mut().enumerate() {
                    *wij *= pre.scale[j];
                    *bi -= *wij * pre.offset[j];
                }
            }
        }
        self.open = Some((w, b));
        Ok(())
    }

    fn activation(&mut self, a: Activation, loc: &str) -> Result<(), NetFileError> {
        match self.open.take() {
            Some((weights, bias)) => {
                self.layers.push(Layer { weights, bias, activation: a });
                Ok(())
            }
            None => Err(NetFileError::new(
                "this activation does not directly follow a linear node (Gemm or MatMul, with \
                 an optional Add); hnnc needs each activation right after a linear layer",
            )
            .at(loc.to_string())),
        }
    }

    fn finish(mut self) -> Result<NetFile, NetFileError> {
        if let Some((weights, bias)) = self.open.take() {
            self.layers.push(Layer { weights, bias, activation: Activation::Linear });
        }
        let outputs = self.layers.last().map_or(0, |l| l.bias.len());
        if outputs == 0 {
            return Err(NetFileError::new("the graph has no linear node (Gemm or MatMul) on its data path"));
        }
        let input = self.input.unwrap_or_else(Transform::identity).expand(self.inputs);
        let output = self.pre.expand(outputs);
        Ok(NetFile {
            format: NetFormat::Onnx,
            inputs: self.inputs,
            layers: self.layers,
            input_offset: input.offset,
            input_scale: input.scale,
            output_offset: output.offset,
            output_scale: output.scale,
        })
    }
}

/// A constant used as a vector along the data axis: all dims but the last are 1.
fn as_vector<'a>(c: &'a Const, what: &str, loc: &str) -> Result<&'a [f64], NetFileError> {
    let lead = c.dims.len().saturating_sub(1);
    if c.dims[..lead].iter().any(|&d| d != 1) || c.values.is_empty() {
        return Err(NetFileError::new(format!(
            "{what} has shape {:?}; hnnc needs a scalar or a vector along the last axis",
            c.dims
        ))
        .at(loc.to_string()));
    }
    Ok(&c.values)
}

/// Rows (one per neuron) of a 2-D matrix stored row-major as (rows, cols); `transpose`
/// when it is stored (in, out).
fn matrix(c: &Const, transpose: bool, what: &str, loc: &str) -> Result<(Vec<Vec<f64>>, usize), NetFileError> {
    let [r, k] = c.dims[..] else {
        return Err(NetFileError::new(format!("{what} has shape {:?}; hnnc needs a 2-D weight matrix", c.dims))
            .at(loc.to_string()));
    };
    let (r, k) = (r as usize, k as usize);
    if r == 0 || k == 0 {
        return Err(NetFileError::new(format!("{what} is empty ({:?})", c.dims)).at(loc.to_string()));
    }
    Ok(if transpose {
        // Stored (in = r, out = k): neuron i's weights are column i.
        let rows = (0..k).map(|i| (0..r).map(|j| c.values[j * k + i]).collect()).collect();
        (rows, r)
    } else {
        (c.values.chunks_exact(k).map(<[f64]>::to_vec).collect(), k)
    })
}

fn unsupported(n: &NodeProto, loc: &str, why: &str) -> NetFileError {
    NetFileError::new(format!("unsupported {} node: {why}", n.op_type)).at(loc.to_string())
}

/// Applies one data-path node whose data input is `cur`.
fn apply(
    n: &NodeProto,
    loc: &str,
    cur: &str,
    consts: &HashMap<&str, Const>,
    b: &mut Builder,
) -> Result<(), NetFileError> {
    if !(n.domain.is_empty() || n.domain == "ai.onnx") {
        return Err(NetFileError::new(format!(
            "operator '{}' of domain '{}' is not supported; hnnc reads the standard operators \
             {SUPPORTED}",
            n.op_type, n.domain
        ))
        .at(loc.to_string()));
    }
    let konst = |i: usize| -> Result<&Const, NetFileError> {
        let name = n.input.get(i).map_or("", String::as_str);
        consts.get(name).ok_or_else(|| {
            let why = if name == cur {
                "it uses the data path twice".to_string()
            } else {
                format!("its input '{name}' is neither the data path nor a constant")
            };
            unsupported(n, loc, &why)
        })
    };
    let data_first = n.input.first().is_some_and(|s| s == cur);
    match n.op_type.as_str() {
        "Gemm" => {
            if !data_first || n.input.len() < 2 || n.input.len() > 3 {
                return Err(unsupported(n, loc, "the data must be input A and B a constant"));
            }
            if attr_int(n, "transA", 0, loc)? != 0 {
                return Err(unsupported(n, loc, "transA = 1"));
            }
            let trans_b = attr_int(n, "transB", 0, loc)?;
            let alpha = attr_float(n, "alpha", 1.0, loc)?;
            let beta = attr_float(n, "beta", 1.0, loc)?;
            let (mut w, n_in) = matrix(konst(1)?, trans_b == 0, "the weight matrix B", loc)?;
            w.iter_mut().flatten().for_each(|x| *x *= alpha);
            let out = w.len();
            let bias = match n.input.get(2).filter(|s| !s.is_empty()) {
                None => vec![0.0; out],
                Some(_) => {
                    let c = as_vector(konst(2)?, "the bias C", loc)?;
                    if c.len() != 1 && c.len() != out {
                        return Err(unsupported(n, loc, &format!("C has {} values for {out} outputs", c.len())));
                    }
                    (0..out).map(|i| beta * at(c, i)).collect()
                }
            };
            b.linear(w, bias, n_in, loc)
        }
        "MatMul" => {
            if !data_first || n.input.len() != 2 {
                return Err(unsupported(n, loc, "the data must be the first input and the weights a constant"));
            }
            let (w, n_in) = matrix(konst(1)?, true, "the weight matrix", loc)?;
            let out = w.len();
            b.linear(w, vec![0.0; out], n_in, loc)
        }
        "Add" | "Sub" | "Mul" | "Div" => {
            if n.input.len() != 2 {
                return Err(unsupported(n, loc, "it needs exactly two inputs"));
            }
            if attr(n, "axis").is_some() {
                return Err(unsupported(n, loc, "legacy broadcast with an axis attribute"));
            }
            let ci = if data_first { 1 } else { 0 };
            let c = as_vector(konst(ci)?, "the constant", loc)?;
            let op = match (n.op_type.as_str(), data_first) {
                ("Add", _) => Op::Add,
                ("Mul", _) => Op::Mul,
                ("Sub", true) => Op::Sub,
                ("Sub", false) => Op::RSub,
                ("Div", true) => Op::Div,
                _ => return Err(unsupported(n, loc, "a constant divided by the data is not linear")),
            };
            b.elementwise(op, c, loc)
        }
        "Relu" => b.activation(Activation::Relu, loc),
        "Tanh" => b.activation(Activation::Tanh, loc),
        "Sigmoid" => b.activation(Activation::Sigmoid, loc),
        "Identity" => Ok(()),
        "Flatten" => match attr_int(n, "axis", 1, loc)? {
            -1..=1 => Ok(()),
            a => Err(unsupported(n, loc, &format!("axis {a} may not keep a single vector"))),
        },
        "Reshape" => {
            let shape: Vec<f64> = match (n.input.len(), attr(n, "shape")) {
                (1, Some(a)) => a.ints.iter().map(|&x| x as f64).collect(),
                (2, _) => konst(1)?.values.clone(),
                _ => return Err(unsupported(n, loc, "it needs a constant shape")),
            };
            let last_ok = |v: f64| v == -1.0 || b.width().is_none_or(|w| v == w as f64);
            let ok = match shape.split_last() {
                Some((&last, lead)) => lead.iter().all(|&d| d == 0.0 || d == 1.0) && last_ok(last),
                None => false,
            };
            if ok {
                Ok(())
            } else {
                Err(unsupported(n, loc, &format!("shape {shape:?} does not keep a single vector")))
            }
        }
        _ => Err(NetFileError::new(format!("unsupported operator '{}'; hnnc reads {SUPPORTED}", n.op_type))
            .at(loc.to_string())),
    }
}

/// The concrete dims of a graph input/output (`None` for symbolic ones).
fn shape(v: &ValueInfoProto) -> Vec<Option<i64>> {
    match v.type_.as_ref().and_then(|t| t.value.as_ref()) {
        Some(TypeValue::TensorType(t)) => t
            .shape
            .dim
            .iter()
            .map(|d| match d.value {
                Some(Dim::DimValue(x)) if x > 0 => Some(x),
                _ => None,
            })
            .collect(),
        _ => vec![],
    }
}

/// Checks a graph input/output shape against the width found from the weights.
fn check_shape(v: &ValueInfoProto, width: usize, what: &str) -> Result<(), NetFileError> {
    let dims = shape(v);
    let shown: Vec<String> = dims.iter().map(|d| d.map_or("?".to_string(), |x| x.to_string())).collect();
    let loc = format!("graph {what} '{}'", v.name);
    if dims.len() > 2 && dims[1..dims.len() - 1].iter().any(|d| d.is_some_and(|x| x != 1)) {
        return Err(NetFileError::new(format!("the shape [{}] is not a single vector", shown.join(", "))).at(loc));
    }
    match dims.last() {
        Some(Some(x)) if *x != width as i64 => Err(NetFileError::new(format!(
            "the shape [{}] has {x} entries but the network's weights give {width}",
            shown.join(", ")
        ))
        .at(loc)),
        _ => Ok(()),
    }
}

/// Reads an ONNX model (dimensions re-checked by the caller).
pub(super) fn read(bytes: &[u8]) -> Result<NetFile, NetFileError> {
    if let Some(looks) = sniff_text(bytes) {
        return Err(NetFileError::new("the file is text, not an ONNX model").hint(mismatch_hint(&looks)));
    }
    let model = ModelProto::parse_from_bytes(bytes).map_err(|e| {
        NetFileError::new(format!("the file is not a valid ONNX model ({e})"))
            .hint("the file may be truncated, or not an ONNX model at all")
    })?;
    let g = model.graph.as_ref().ok_or_else(|| NetFileError::new("the ONNX model has no graph"))?;

    let mut consts: HashMap<&str, Const> = HashMap::new();
    for t in &g.initializer {
        consts.insert(t.name.as_str(), tensor(t, &format!("initializer '{}'", t.name))?);
    }
    // Constant nodes, and Identity of a constant, are not on the data path.
    let mut is_const = vec![false; g.node.len()];
    for (i, n) in g.node.iter().enumerate() {
        let out = n.output.first().map_or("", String::as_str);
        if n.op_type == "Constant" {
            consts.insert(out, constant_node(n, &node_loc(i, n))?);
            is_const[i] = true;
        } else if n.op_type == "Identity"
            && n.input.len() == 1
            && let Some(c) = consts.get(n.input[0].as_str())
        {
            let copy = Const { dims: c.dims.clone(), values: c.values.clone() };
            consts.insert(out, copy);
            is_const[i] = true;
        }
    }

    let data_inputs: Vec<&ValueInfoProto> = g.input.iter().filter(|v| !consts.contains_key(v.name.as_str())).collect();
    let [input] = data_inputs[..] else {
        let names: Vec<&str> = data_inputs.iter().map(|v| v.name.as_str()).collect();
        return Err(NetFileError::new(format!(
            "the graph has {} data inputs {names:?}; hnnc needs exactly one",
            names.len()
        )));
    };
    let [output] = &g.output[..] else {
        return Err(NetFileError::new(format!("the graph has {} outputs; hnnc needs exactly one", g.output.len())));
    };

    let mut consumers: HashMap<&str, Vec<usize>> = HashMap::new();
    for (i, n) in g.node.iter().enumerate().filter(|(i, _)| !is_const[*i]) {
        for name in &n.input {
            let list = consumers.entry(name.as_str()).or_default();
            if list.last() != Some(&i) {
                list.push(i);
            }
        }
    }

    let mut b = Builder { layers: Vec::new(), open: None, pre: Transform::identity(), input: None, inputs: 0 };
    let mut visited = vec![false; g.node.len()];
    let mut cur = input.name.as_str();
    while cur != output.name {
        let next = consumers.get(cur).map_or(&[][..], Vec::as_slice);
        let &[i] = next else {
            let msg = if next.is_empty() {
                format!(
                    "no node uses the tensor '{cur}', so the data path never reaches the output \
                     '{}'",
                    output.name
                )
            } else {
                let names: Vec<String> = next.iter().map(|&i| node_loc(i, &g.node[i])).collect();
                format!(
                    "the tensor '{cur}' feeds {} nodes ({}); hnnc reads a single chain of nodes",
                    next.len(),
                    names.join(", ")
                )
            };
            return Err(NetFileError::new(msg));
        };
        let n = &g.node[i];
        let loc = node_loc(i, n);
        if visited[i] {
            return Err(NetFileError::new("the graph has a cycle").at(loc));
        }
        visited[i] = true;
        apply(n, &loc, cur, &consts, &mut b)?;
        cur = match &n.output[..] {
            [out] if !out.is_empty() => out.as_str(),
            _ => return Err(unsupported(n, &loc, "it must have exactly one output")),
        };
    }
    if let Some(i) = (0..g.node.len()).find(|&i| !visited[i] && !is_const[i]) {
        return Err(NetFileError::new(format!(
            "the node ({}) is not on the path from the input '{}' to the output '{}'",
            g.node[i].op_type, input.name, output.name
        ))
        .at(node_loc(i, &g.node[i])));
    }
    let net = b.finish()?;
    check_shape(input, net.inputs, "input")?;
    check_shape(output, net.outputs(), "output")?;
    Ok(net)
}

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // plain reference forward passes
mod tests {
    use super::super::{Activation, NetFile, NetFileError, NetFormat, read_network};
    use onnx_protobuf::attribute_proto::AttributeType;
    use onnx_protobuf::tensor_shape_proto::{Dimension, dimension};
    use onnx_protobuf::type_proto::{Tensor, Value};
    use onnx_protobuf::{
        AttributeProto, GraphProto, Message, ModelProto, NodeProto, OperatorSetIdProto, TensorProto, TensorShapeProto,
        TypeProto, ValueInfoProto,
    };
    use protobuf::MessageField;

    fn peers() -> Option<std::path::PathBuf> {
        let dir = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/peers"));
        if dir.is_dir() {
            Some(dir.join("arch_comp_onnx"))
        } else {
            eprintln!("skipped: peer networks not found at {}", dir.display());
            None
        }
    }

    fn value_info(name: &str, dims: &[i64]) -> ValueInfoProto {
        let dim = dims
            .iter()
            .map(|&d| Dimension {
                value: Some(if d > 0 { dimension::Value::DimValue(d) } else { dimension::Value::DimParam("N".into()) }),
                ..Default::default()
            })
            .collect();
        let shape = TensorShapeProto { dim, ..Default::default() };
        let tensor = Tensor { elem_type: 1, shape: MessageField::some(shape), ..Default::default() };
        ValueInfoProto {
            name: name.into(),
            type_: MessageField::some(TypeProto { value: Some(Value::TensorType(tensor)), ..Default::default() }),
            ..Default::default()
        }
    }

    /// float_data, double_data (`f64`) or raw little-endian f32 / f64 storage.
    #[derive(Clone, Copy)]
    enum Store {
        F32,
        F64,
        RawF32,
        RawF64,
    }

    fn init(name: &str, dims: &[i64], v: &[f64], store: Store) -> TensorProto {
        let mut t = TensorProto { name: name.into(), dims: dims.to_vec(), ..Default::default() };
        match store {
            Store::F32 => {
                t.data_type = 1;
                t.float_data = v.iter().map(|&x| x as f32).collect();
            }
            Store::F64 => {
                t.data_type = 11;
                t.double_data = v.to_vec();
            }
            Store::RawF32 => {
                t.data_type = 1;
                t.raw_data = v.iter().flat_map(|&x| (x as f32).to_le_bytes()).collect();
            }
            Store::RawF64 => {
                t.data_type = 11;
                t.raw_data = v.iter().flat_map(|&x| x.to_le_bytes()).collect();
            }
        }
        t
    }

    fn node(op: &str, name: &str, inputs: &[&str], output: &str) -> NodeProto {
        NodeProto {
            op_type: op.into(),
            name: name.into(),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.into()],
            ..Default::default()
        }
    }

    fn with_attr(mut n: NodeProto, name: &str, f: Option<f32>, i: Option<i64>, t: Option<TensorProto>) -> NodeProto {
        let mut a = AttributeProto { name: name.into(), ..Default::default() };
        if let Some(f) = f {
            a.type_ = AttributeType::FLOAT.into();
            a.f = f;
        }
        if let Some(i) = i {
            a.type_ = AttributeType::INT.into();
            a.i = i;
        }
        if let Some(t) = t {
            a.type_ = AttributeType::TENSOR.into();
            a.t = MessageField::some(t);
        }
        n.attribute.push(a);
        n
    }

    fn model(nodes: Vec<NodeProto>, inits: Vec<TensorProto>, input: ValueInfoProto, output: ValueInfoProto) -> Vec<u8> {
        let graph = GraphProto {
            node: nodes,
            initializer: inits,
            input: vec![input],
            output: vec![output],
            name: "test".into(),
            ..Default::default()
        };
        let m = ModelProto {
            ir_version: 8,
            opset_import: vec![OperatorSetIdProto { version: 13, ..Default::default() }],
            graph: MessageField::some(graph),
            ..Default::default()
        };
        m.write_to_bytes().unwrap()
    }

    fn read(bytes: &[u8]) -> Result<NetFile, NetFileError> {
        read_network(bytes, NetFormat::Onnx, None)
    }

    #[test]
    fn print_and_check_peer_node_lists() {
        let Some(dir) = peers() else { return };
        let nav = ["MatMul", "Add", "Relu", "MatMul", "Add", "Relu", "MatMul", "Add", "Tanh"];
        let cart = ["Gemm", "Tanh", "Gemm", "Tanh", "Gemm", "Tanh"];
        for (rel, want) in
            [("NAV/nn-nav-point.onnx", &nav[..]), ("NAV/nn-nav-set.onnx", &nav[..]), ("CartPole/model.onnx", &cart[..])]
        {
            let m = ModelProto::parse_from_bytes(&std::fs::read(dir.join(rel)).unwrap()).unwrap();
            let g = m.graph.as_ref().unwrap();
            println!(
                "{rel}: producer {} opset {:?}",
                m.producer_name,
                m.opset_import.iter().map(|o| o.version).collect::<Vec<_>>()
            );
            for n in &g.node {
                let attrs: Vec<String> = n.attribute.iter().map(|a| format!("{}={}/{}", a.name, a.f, a.i)).collect();
                println!("  {} '{}' {:?} -> {:?} {attrs:?}", n.op_type, n.name, n.input, n.output);
            }
            let ops: Vec<&str> = g.node.iter().map(|n| n.op_type.as_str()).collect();
            assert_eq!(ops, want, "{rel}");
        }
    }

    /// A separate forward pass straight from the raw f32 initializers.
    fn raw_forward(path: &std::path::Path, x: &[f64], acts: &[fn(f64) -> f64], trans_b: bool) -> Vec<f64> {
        let m = ModelProto::parse_from_bytes(&std::fs::read(path).unwrap()).unwrap();
        let g = m.graph.as_ref().unwrap();
        let f32s = |t: &TensorProto| -> Vec<f64> {
            t.raw_data.chunks(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64).collect()
        };
        let mut v = x.to_vec();
        for (k, act) in acts.iter().enumerate() {
            let (w, b) = (&g.initializer[2 * k], &g.initializer[2 * k + 1]);
            let (wv, bv) = (f32s(w), f32s(b));
            let out = bv.len();
            v = (0..out)
                .map(|i| {
                    let z: f64 =
                        (0..v.len()).map(|j| v[j] * if trans_b { wv[i * v.len() + j] } else { wv[j * out + i] }).sum();
                    act(z + bv[i])
                })
                .collect();
        }
        v
    }

    #[test]
    fn peer_models_load_and_match_the_initializers() {
        let Some(dir) = peers() else { return };
        let relu = |z: f64| z.max(0.0);
        for rel in ["NAV/nn-nav-point.onnx", "NAV/nn-nav-set.onnx"] {
            let net = read(&std::fs::read(dir.join(rel)).unwrap()).unwrap();
            let sizes: Vec<usize> = net.layers.iter().map(|l| l.bias.len()).collect();
            let acts: Vec<Activation> = net.layers.iter().map(|l| l.activation).collect();
            assert_eq!((net.inputs, sizes), (4, vec![64, 32, 2]), "{rel}");
            assert_eq!(acts, [Activation::Relu, Activation::Relu, Activation::Tanh]);
            assert_eq!((net.input_offset.clone(), net.input_scale.clone()), (vec![0.0; 4], vec![1.0; 4]));
            for x in [[0.5, -1.0, 2.0, 0.1], [-3.0, 2.0, 0.0, 1.5]] {
                let want = raw_forward(&dir.join(rel), &x, &[relu, relu, f64::tanh], false);
                let got = net.eval(&x);
                assert!(got.iter().zip(&want).all(|(g, w)| (g - w).abs() < 1e-12), "{rel}: {got:?} vs {want:?}");
            }
        }
        let rel = "CartPole/model.onnx";
        let net = read(&std::fs::read(dir.join(rel)).unwrap()).unwrap();
        let sizes: Vec<usize> = net.layers.iter().map(|l| l.bias.len()).collect();
        assert_eq!((net.inputs, sizes), (4, vec![64, 64, 1]));
        assert!(net.layers.iter().all(|l| l.activation == Activation::Tanh));
        let x = [0.1, -0.2, 0.05, 0.3];
        let want = raw_forward(&dir.join(rel), &x, &[f64::tanh, f64::tanh, f64::tanh], true);
        assert!((net.eval(&x)[0] - want[0]).abs() < 1e-12);
    }

    #[test]
    fn normalisation_gemm_matmul_add_and_output_transform() {
        // x(2) -> Sub mean -> Div std (Constant node) -> Gemm(alpha 2, beta 0.5, B (in,out))
        //      -> Relu -> Mul 3 -> MatMul -> Add -> Identity -> Flatten -> Mul 4 -> Add 1
        let mean = [1.0, -1.0];
        let std = [2.0, 0.5];
        let b1 = [[1.0, 2.0, 0.0], [-1.0, 0.5, 1.0]]; // (in=2, out=3)
        let c1 = [0.1, -0.2, 0.3];
        let w2 = [[1.0], [-2.0], [0.5]]; // (in=3, out=1)
        let nodes = vec![
            node("Sub", "norm_sub", &["x", "mean"], "a"),
            with_attr(
                node("Constant", "std_c", &[], "std"),
                "value",
                None,
                None,
                Some(init("", &[1, 2], &std, Store::F32)),
            ),
            node("Div", "norm_div", &["a", "std"], "b"),
            with_attr(
                with_attr(node("Gemm", "gemm", &["b", "B1", "C1"], "c"), "alpha", Some(2.0), None, None),
                "beta",
                Some(0.5),
                None,
                None,
            ),
            node("Relu", "relu", &["c"], "d"),
            node("Mul", "mid_mul", &["three", "d"], "e"),
            node("MatMul", "mm", &["e", "W2"], "f"),
            node("Add", "add", &["f", "b2"], "g"),
            node("Identity", "id", &["g"], "h"),
            node("Flatten", "flat", &["h"], "i"),
            node("Mul", "out_mul", &["i", "four"], "j"),
            node("Add", "out_add", &["j", "one"], "y"),
        ];
        let inits = vec![
            init("mean", &[2], &mean, Store::F64),
            init("B1", &[2, 3], &b1.concat(), Store::RawF64),
            init("C1", &[3], &c1, Store::F64),
            init("three", &[], &[3.0], Store::F32),
            init("W2", &[3, 1], &w2.concat(), Store::RawF32),
            init("b2", &[1], &[0.25], Store::F64),
            init("four", &[1], &[4.0], Store::F64),
            init("one", &[], &[1.0], Store::F64),
        ];
        let bytes = model(nodes, inits, value_info("x", &[0, 2]), value_info("y", &[0, 1]));
        let net = read(&bytes).unwrap();
        assert_eq!(net.inputs, 2);
        assert_eq!(net.layers.len(), 2);
        assert_eq!(net.input_offset, mean);
        assert_eq!(net.input_scale, [0.5, 2.0]);
        let manual = |x: [f64; 2]| {
            let u = [(x[0] - mean[0]) / std[0], (x[1] - mean[1]) / std[1]];
            let h: Vec<f64> =
                (0..3).map(|i| (2.0 * (u[0] * b1[0][i] + u[1] * b1[1][i]) + 0.5 * c1[i]).max(0.0)).collect();
            let z: f64 = (0..3).map(|i| 3.0 * h[i] * w2[i][0]).sum::<f64>() + 0.25;
            4.0 * z + 1.0
        };
        for x in [[0.3, 0.7], [2.0, -1.5], [-4.0, 3.0]] {
            let (got, want) = (net.eval(&x)[0], manual(x));
            assert!((got - want).abs() < 1e-12, "{x:?}: {got} vs {want}");
        }
    }

    #[test]
    fn reshape_constants_and_legacy_initializer_inputs() {
        // x(3) -> Reshape [1, -1] (int64 initializer) -> Gemm transB=1 without C
        //      -> Sigmoid -> Sub 0.5 (Constant value_float) ; W also listed as a graph input.
        let shape = TensorProto {
            name: "shape".into(),
            dims: vec![2],
            data_type: 7,
            int64_data: vec![1, -1],
            ..Default::default()
        };
        let half = NodeProto {
            attribute: vec![AttributeProto {
                name: "value_float".into(),
                type_: AttributeType::FLOAT.into(),
                f: 0.5,
                ..Default::default()
            }],
            ..node("Constant", "half", &[], "h")
        };
        let nodes = vec![
            node("Reshape", "rs", &["x", "shape"], "a"),
            with_attr(node("Gemm", "g", &["a", "W"], "b"), "transB", None, Some(1), None),
            node("Sigmoid", "s", &["b"], "c"),
            half,
            node("Sub", "centre", &["c", "h"], "y"),
        ];
        let wv = [1.0, 0.0, -1.0, 0.5, 0.5, 0.5]; // (out=2, in=3)
        let inits = vec![shape, init("W", &[2, 3], &wv, Store::F32)];
        let mut bytes = model(nodes.clone(), inits.clone(), value_info("x", &[1, 3]), value_info("y", &[1, 2]));
        let net = read(&bytes).unwrap();
        assert_eq!(net.layers[0].weights, vec![vec![1.0, 0.0, -1.0], vec![0.5, 0.5, 0.5]]);
        assert_eq!((net.output_offset.clone(), net.output_scale.clone()), (vec![0.5; 2], vec![1.0; 2]));
        let sig = |z: f64| 1.0 / (1.0 + (-z).exp());
        let y = net.eval(&[1.0, 2.0, 3.0]);
        assert!((y[0] - (sig(-2.0) - 0.5)).abs() < 1e-15 && (y[1] - (sig(3.0) - 0.5)).abs() < 1e-15);
        // IR < 4 style: initializers repeated in graph.input are not data inputs.
        let mut m = ModelProto::parse_from_bytes(&bytes).unwrap();
        m.graph.as_mut().unwrap().input.push(value_info("W", &[2, 3]));
        bytes = m.write_to_bytes().unwrap();
        assert_eq!(read(&bytes).unwrap(), net);
        // A second real data input is an error, and so is a reshape to a column.
        m.graph.as_mut().unwrap().input.push(value_info("z", &[1, 3]));
        assert!(err(&m.write_to_bytes().unwrap()).contains("2 data inputs"));
        let mut col = inits;
        col[0].int64_data = vec![3, 1];
        assert!(err(&model(nodes, col, value_info("x", &[1, 3]), value_info("y", &[1, 2]))).contains("node 'rs'"));
    }

    fn err(bytes: &[u8]) -> String {
        match read(bytes) {
            Ok(_) => panic!("accepted"),
            Err(e) => e.to_string(),
        }
    }

    fn w(name: &str, rows: i64, cols: i64) -> TensorProto {
        init(name, &[rows, cols], &vec![0.5; (rows * cols) as usize], Store::F32)
    }

    #[test]
    fn rejects_unsupported_graphs() {
        let x = || value_info("x", &[1, 2]);
        // An unsupported operator names itself and its node.
        let bytes = model(
            vec![node("MatMul", "mm", &["x", "W"], "a"), node("Softmax", "sm", &["a"], "y")],
            vec![w("W", 2, 3)],
            x(),
            value_info("y", &[1, 3]),
        );
        let e = err(&bytes);
        assert!(e.contains("'Softmax'") && e.contains("node 'sm'"), "{e}");
        // Branching data path.
        let bytes = model(
            vec![
                node("MatMul", "m1", &["x", "W"], "a"),
                node("MatMul", "m2", &["x", "W"], "b"),
                node("Add", "s", &["a", "b"], "y"),
            ],
            vec![w("W", 2, 3)],
            x(),
            value_info("y", &[1, 3]),
        );
        assert!(err(&bytes).contains("feeds 2 nodes"));
        // Activation before any linear node.
        let bytes = model(
            vec![node("Relu", "r", &["x"], "a"), node("MatMul", "m", &["a", "W"], "y")],
            vec![w("W", 2, 3)],
            x(),
            value_info("y", &[1, 3]),
        );
        assert!(err(&bytes).contains("node 'r'"));
        // Graph input shape disagrees with the weights.
        let bytes = model(
            vec![node("MatMul", "m", &["x", "W"], "y")],
            vec![w("W", 2, 3)],
            value_info("x", &[1, 5]),
            value_info("y", &[1, 3]),
        );
        assert!(err(&bytes).contains("graph input 'x'"));
        // Weight width mismatch between layers.
        let bytes = model(
            vec![node("MatMul", "m1", &["x", "W"], "a"), node("MatMul", "m2", &["a", "W"], "y")],
            vec![w("W", 2, 3)],
            x(),
            value_info("y", &[1, 3]),
        );
        assert!(err(&bytes).contains("node 'm2'"));
        // transA, data divided into a constant, data-dependent second operand, dead node.
        let gemm = with_attr(node("Gemm", "g", &["x", "W"], "y"), "transA", None, Some(1), None);
        assert!(err(&model(vec![gemm], vec![w("W", 2, 3)], x(), value_info("y", &[1, 3]))).contains("transA"));
        let div = vec![node("Div", "d", &["c", "x"], "a"), node("MatMul", "m", &["a", "W"], "y")];
        let inits = vec![w("W", 2, 3), init("c", &[], &[2.0], Store::F32)];
        assert!(err(&model(div, inits, x(), value_info("y", &[1, 3]))).contains("node 'd'"));
        let dead = vec![node("MatMul", "m", &["x", "W"], "y"), node("Tanh", "lonely", &["z"], "q")];
        assert!(err(&model(dead, vec![w("W", 2, 3)], x(), value_info("y", &[1, 3]))).contains("node 'lonely'"));
        // Stored size disagrees with the declared shape; non-finite initializer.
        let bad = init("W", &[2, 3], &[1.0; 5], Store::F32);
        assert!(
            err(&model(vec![node("MatMul", "m", &["x", "W"], "y")], vec![bad], x(), value_info("y", &[1, 3])))
                .contains("stores 5")
        );
        let nan = init("W", &[2, 1], &[1.0, f64::NAN], Store::RawF32);
        assert!(
            err(&model(vec![node("MatMul", "m", &["x", "W"], "y")], vec![nan], x(), value_info("y", &[1, 1])))
                .contains("non-finite")
        );
    }

    #[test]
    fn rejects_garbage_and_truncation() {
        assert!(err(b"\x08\x07\x12\xff\xff\xff\xff\x0f").contains("not a valid ONNX model"));
        assert!(err(&[0x80; 64]).contains("ONNX"));
        let Some(dir) = peers() else { return };
        let bytes = std::fs::read(dir.join("NAV/nn-nav-point.onnx")).unwrap();
        assert!(!err(&bytes[..bytes.len() / 2]).is_empty());
        // The ONNX file given to the text readers.
        for f in [NetFormat::Polar, NetFormat::Json] {
            let e = read_network(&bytes, f, None).unwrap_err();
            assert!(e.hint.unwrap_or_default().contains(".onnx"), "{f:?}");
        }
    }
}
