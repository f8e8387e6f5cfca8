//! Networks in hnnc's JSON format (`docs/language.md`, `network`): written by the
//! generator and read back and evaluated here by a forward pass of the harness's own,
//! independent of `hnnc::nn` and of the checker's reader.
// A plain reference evaluator: `tanh` and `exp` in f64 are what it is meant to compute.
#![allow(clippy::disallowed_methods)]

use serde_json::Value;

#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// One row per neuron, one entry per input of the layer.
    pub weights: Vec<Vec<f64>>,
    pub bias: Vec<f64>,
    pub activation: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Net {
    pub inputs: usize,
    pub layers: Vec<Layer>,
    /// The first layer sees `(x[j] - input_offset[j]) * input_scale[j]`.
    pub input_offset: Vec<f64>,
    pub input_scale: Vec<f64>,
    /// The output is `output_scale[i] * (y[i] - output_offset[i])`.
    pub output_offset: Vec<f64>,
    pub output_scale: Vec<f64>,
}

fn num(v: &Value, what: &str) -> Result<f64, String> {
    v.as_f64().ok_or_else(|| format!("{what}: expected a number, found {v}"))
}

fn nums(v: &Value, what: &str) -> Result<Vec<f64>, String> {
    v.as_array().ok_or_else(|| format!("{what}: expected an array, found {v}"))?.iter().map(|x| num(x, what)).collect()
}

/// A per-entry vector: absent (`default`), one number for all, or one per entry.
fn per_entry(v: &Value, n: usize, default: f64, what: &str) -> Result<Vec<f64>, String> {
    match v {
        Value::Null => Ok(vec![default; n]),
        Value::Number(_) => Ok(vec![num(v, what)?; n]),
        _ => {
            let out = nums(v, what)?;
            if out.len() != n {
                return Err(format!("{what}: {} entries for {n}", out.len()));
            }
            Ok(out)
        }
    }
}

impl Net {
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.bias.len())
    }

    /// Reads an hnnc JSON network.
    pub fn from_json(text: &str) -> Result<Net, String> {
        let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
        if v["format"] != "hnnc-network" {
            return Err("not an hnnc network".into());
        }
        let inputs = v["inputs"].as_u64().ok_or("no `inputs`")? as usize;
        let mut layers = Vec::new();
        for l in v["layers"].as_array().ok_or("no `layers`")? {
            let weights: Vec<Vec<f64>> = l["weights"]
                .as_array()
                .ok_or("no `weights`")?
                .iter()
                .map(|r| nums(r, "weights"))
                .collect::<Result<_, _>>()?;
            let bias = nums(&l["bias"], "bias")?;
            let activation = l["activation"].as_str().ok_or("no `activation`")?.to_string();
            layers.push(Layer { weights, bias, activation });
        }
        let outputs = layers.last().map_or(0, |l: &Layer| l.bias.len());
        Ok(Net {
            inputs,
            input_offset: per_entry(&v["input_offset"], inputs, 0.0, "input_offset")?,
            input_scale: per_entry(&v["input_scale"], inputs, 1.0, "input_scale")?,
            output_offset: per_entry(&v["output_offset"], outputs, 0.0, "output_offset")?,
            output_scale: per_entry(&v["output_scale"], outputs, 1.0, "output_scale")?,
            layers,
        })
    }

    pub fn eval(&self, input: &[f64]) -> Vec<f64> {
        let mut x: Vec<f64> =
            input.iter().zip(self.input_offset.iter().zip(&self.input_scale)).map(|(v, (o, s))| (v - o) * s).collect();
        for l in &self.layers {
            x = l
                .weights
                .iter()
                .zip(&l.bias)
                .map(|(row, b)| {
                    let mut z = 0.0;
                    for (w, xi) in row.iter().zip(&x) {
                        z += w * xi;
                    }
                    z += b;
                    match l.activation.as_str() {
                        "relu" => {
                            if z > 0.0 {
                                z
                            } else {
                                0.0
                            }
                        }
                        "tanh" => z.tanh(),
                        "sigmoid" => 1.0 / (1.0 + (-z).exp()),
                        _ => z,
                    }
                })
                .collect();
        }
        x.iter().zip(self.output_offset.iter().zip(&self.output_scale)).map(|(y, (o, s))| s * (y - o)).collect()
    }

    /// The file's text. Numbers are written with Rust's shortest round-trip formatting,
    /// so the file holds exactly these doubles.
    pub fn to_json(&self) -> String {
        let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
        let layers: Vec<String> = self
            .layers
            .iter()
            .map(|l| {
                let rows: Vec<String> = l.weights.iter().map(|r| format!("[{}]", list(r))).collect();
                format!(
                    "    {{\"weights\": [{}], \"bias\": [{}], \"activation\": \"{}\"}}",
                    rows.join(", "),
                    list(&l.bias),
                    l.activation
                )
            })
            .collect();
        let mut extra = String::new();
        for (key, v, default) in [
            ("input_offset", &self.input_offset, 0.0),
            ("input_scale", &self.input_scale, 1.0),
            ("output_offset", &self.output_offset, 0.0),
            ("output_scale", &self.output_scale, 1.0),
        ] {
            if v.iter().any(|x| *x != default) {
                extra.push_str(&format!(",\n  \"{key}\": [{}]", list(v)));
            }
        }
        format!(
            "{{\"format\": \"hnnc-network\", \"version\": 1, \"inputs\": {},\n  \"meta\": {{\"what\": \"generated by tests/differential\"}},\n  \"layers\": [\n{}\n  ]{extra}\n}}\n",
            self.inputs,
            layers.join(",\n")
        )
    }
}
