//! How a replay compared with its log: field by field, per tick, bit for bit or within a
//! tolerance.

use spacehil_interface::MAX_JOINTS;
use spacehil_recorder::schema::{
    header_fields, message_schemas, read_number, MessageSchema, Prim, Value,
};

/// The largest difference found in one field.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDiff {
    pub field: String,
    pub max_abs: f64,
    pub first_tick: u64,
    pub ticks_differing: u64,
}

/// How a replay compared.
#[derive(Clone, Debug, Default)]
pub struct Comparison {
    /// Messages compared.
    pub compared: u64,
    /// Per differing field, in the order first met.
    pub fields: Vec<FieldDiff>,
    /// Ticks logged but not reproduced (or reproduced but not logged).
    pub missing: Vec<String>,
    /// Joints compared in joint arrays.
    pub n_joints: usize,
    /// Largest float difference that counts as equal (0: bit for bit).
    pub tolerance: f64,
}

impl Comparison {
    pub fn new(n_joints: usize, tolerance: f64) -> Self {
        Self {
            n_joints,
            tolerance,
            ..Default::default()
        }
    }

    pub fn identical(&self) -> bool {
        self.fields.is_empty() && self.missing.is_empty()
    }

    /// The first tick at which anything differed.
    pub fn first_tick(&self) -> Option<u64> {
        self.fields.iter().map(|f| f.first_tick).min()
    }

    /// Compares two messages of `schema` (bytes without CDR header) at `tick`: floats
    /// differ when `|a - b| > tolerance` (bit-for-bit when tolerance is 0), everything
    /// else when unequal. The run id, the pid and joint-array entries past `n` are skipped.
    pub fn compare(&mut self, schema: &MessageSchema, a: &[u8], b: &[u8], tick: u64, prefix: &str) {
        let (n_joints, tolerance) = (self.n_joints, self.tolerance);
        self.compared += 1;
        let mut record =
            |name: String, d: f64| match self.fields.iter_mut().find(|f| f.field == name) {
                Some(f) => {
                    f.max_abs = f.max_abs.max(d);
                    f.ticks_differing += 1;
                }
                None => self.fields.push(FieldDiff {
                    field: name,
                    max_abs: d,
                    first_tick: tick,
                    ticks_differing: 1,
                }),
            };
        let header = header_fields();
        for f in schema.fields {
            if f.prim == Prim::Header {
                for h in header.iter().filter(|h| h.name != "run_id") {
                    let mut hf = *h;
                    hf.offset += f.offset;
                    if read_number(a, &hf, 0) != read_number(b, &hf, 0) {
                        record(format!("{prefix}header.{}", h.name), f64::NAN);
                    }
                }
                continue;
            }
            if f.name == "pid" {
                continue;
            }
            let count = if f.count == MAX_JOINTS && f.prim == Prim::F64 {
                n_joints
            } else {
                f.count.max(1)
            };
            for i in 0..count {
                let (x, y) = (read_number(a, f, i), read_number(b, f, i));
                let name = || {
                    if f.count > 0 && f.prim != Prim::U8 {
                        format!("{prefix}{}[{i}]", f.public_name())
                    } else {
                        format!("{prefix}{}", f.public_name())
                    }
                };
                match (x, y) {
                    (Value::F(x), Value::F(y)) => {
                        let differs = if tolerance == 0.0 {
                            x.to_bits() != y.to_bits()
                        } else {
                            {
                                use std::cmp::Ordering::{Equal, Less};
                                // NaN differences count as different.
                                !matches!((x - y).abs().partial_cmp(&tolerance), Some(Less | Equal))
                            }
                        };
                        if differs {
                            record(name(), (x - y).abs());
                        }
                    }
                    (x, y) if x != y => record(name(), f64::NAN),
                    _ => {}
                }
            }
        }
    }

    /// A table for people.
    pub fn report(&self) -> String {
        let mut s = String::new();
        if self.identical() {
            s.push_str(&format!("identical: {} messages compared\n", self.compared));
            return s;
        }
        s.push_str(&format!(
            "DIFFERENT: {} messages compared; first difference at tick {}\n",
            self.compared,
            self.first_tick()
                .map(|t| t.to_string())
                .unwrap_or_else(|| "-".into())
        ));
        if !self.fields.is_empty() {
            s.push_str(&format!(
                "  {:<34} {:>14} {:>11} {:>9}\n",
                "field", "max |diff|", "first tick", "ticks"
            ));
            let mut fields = self.fields.clone();
            fields.sort_by_key(|f| f.first_tick);
            for f in &fields {
                let d = if f.max_abs.is_nan() {
                    "(not numeric)".to_string()
                } else {
                    format!("{:.6e}", f.max_abs)
                };
                s.push_str(&format!(
                    "  {:<34} {:>14} {:>11} {:>9}\n",
                    f.field, d, f.first_tick, f.ticks_differing
                ));
            }
        }
        for m in &self.missing {
            s.push_str(&format!("  {m}\n"));
        }
        s
    }
}

/// The schema of the interface message `type_name`.
pub(crate) fn schema_of(type_name: &str) -> MessageSchema {
    message_schemas()
        .into_iter()
        .find(|s| s.type_name == type_name)
        .expect("a known message")
}
