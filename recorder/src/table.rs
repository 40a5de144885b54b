//! A stream of one interface message as named columns: what `log export --csv` writes and
//! the Python API hands out as arrays. Fixed-size arrays are cut to the run: joint arrays
//! to its joints, flexible-link arrays to its flexible links and elastic coordinates.

use spacehil_interface::{Hello, Message, MessageInfo, Truth, MAX_JOINTS};

use crate::schema::{Field, Prim};

/// How much of each fixed-size array a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Widths {
    pub joints: usize,
    pub flex_links: usize,
    pub elastic: usize,
}

impl Widths {
    /// From the run's Hello (its joints) and a Truth of it (its flexible links); what is
    /// missing counts in full (joints) or as none (flexible links).
    pub fn of(hello: Option<&Hello>, truth: Option<&Truth>) -> Widths {
        Widths {
            joints: hello.map_or(MAX_JOINTS, |h| (h.header.n as usize).min(MAX_JOINTS)),
            flex_links: truth.map_or(0, |t| t.n_flex_links as usize),
            elastic: truth.map_or(0, |t| t.n_elastic as usize),
        }
    }

    /// Elements of `f` the run uses (0 for a scalar; may be 0 for an unused array).
    pub fn of_field(&self, f: &Field) -> usize {
        let cut = |n: usize| n.min(f.count);
        match f.name {
            "elastic_position" | "elastic_rate" => cut(self.elastic),
            "flex_tip_deflection_m" | "flex_tip_rotation_rad" => cut(3 * self.flex_links),
            "flex_elastic_energy_j" => cut(self.flex_links),
            _ if f.count == MAX_JOINTS && f.prim == Prim::F64 => cut(self.joints),
            _ => f.count,
        }
    }
}

/// The numbers of a column, one per message (times its width, row after row).
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    F64(Vec<f64>),
    U64(Vec<u64>),
    I64(Vec<i64>),
    U32(Vec<u32>),
}

/// One field of a message over a stream.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// The field's public name (`header.` fields by their own name: `tick`, `t_ns`).
    pub name: &'static str,
    /// Elements per message (0: a scalar).
    pub width: usize,
    pub values: Values,
}

/// Header fields that make columns (the rest is the same in every message of a run).
const HEADER_COLUMNS: [&str; 2] = ["tick", "t_ns"];

/// The numeric fields of `info`, the header's tick and time first, over `messages` (each
/// the message's bytes in its C layout). Text and byte fields (names, run ids), padding
/// (`_`-prefixed) and arrays the run does not use are left out.
pub fn columns<'a>(
    info: &MessageInfo,
    widths: &Widths,
    messages: impl Iterator<Item = &'a [u8]> + Clone,
) -> Vec<Column> {
    let header = spacehil_interface::Header::INFO.fields;
    let fields = header
        .iter()
        .filter(|f| HEADER_COLUMNS.contains(&f.name))
        .chain(info.fields.iter().filter(|f| f.prim != Prim::Header));
    fields
        .filter(|f| f.prim != Prim::U8 && !f.name.starts_with('_'))
        .filter_map(|f| {
            let width = if f.count == 0 { 0 } else { widths.of_field(f) };
            (f.count == 0 || width > 0).then(|| Column {
                name: f.public_name(),
                width,
                values: read(f, width.max(1), messages.clone()),
            })
        })
        .collect()
}

/// Element `i` of field `f` in every message.
fn read<'a>(f: &Field, n: usize, messages: impl Iterator<Item = &'a [u8]>) -> Values {
    let size = f.prim.size();
    let at = |m: &'a [u8], i: usize| -> [u8; 8] {
        let mut b = [0u8; 8];
        let o = f.offset + i * size;
        b[..size].copy_from_slice(&m[o..o + size]);
        b
    };
    let all = messages.flat_map(|m| (0..n).map(move |i| at(m, i)));
    match f.prim {
        Prim::F64 => Values::F64(all.map(f64::from_ne_bytes).collect()),
        Prim::U64 => Values::U64(all.map(u64::from_ne_bytes).collect()),
        Prim::I64 => Values::I64(all.map(i64::from_ne_bytes).collect()),
        Prim::U32 => Values::U32(
            all.map(|b| u32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
        ),
        Prim::U8 | Prim::Header => unreachable!("not a column"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacehil_interface::Kind;

    #[test]
    fn columns_follow_the_fields_and_cut_the_joint_arrays() {
        let mut a: Truth = bytemuck::Zeroable::zeroed();
        a.header = spacehil_interface::Header::new(Kind::Truth, "r", 7, 3, 30_000_000);
        a.joint_position[6] = 1.5;
        a.joint_position[7] = 99.0;
        let mut b = a;
        b.header.tick = 4;
        let msgs = [a, b];
        let bytes = msgs.iter().map(bytemuck::bytes_of);
        let w = Widths {
            joints: 7,
            flex_links: 0,
            elastic: 0,
        };
        let cols = columns(&Truth::INFO, &w, bytes);
        assert_eq!(cols[0].name, "tick");
        assert_eq!(cols[0].values, Values::U64(vec![3, 4]));
        assert_eq!(cols[1].name, "t_ns");
        let q = cols.iter().find(|c| c.name == "joint_position").unwrap();
        assert_eq!(q.width, 7);
        let Values::F64(v) = &q.values else {
            panic!("f64")
        };
        assert_eq!((v.len(), v[6], v[13]), (14, 1.5, 1.5));
        assert!(!cols.iter().any(|c| c.name == "elastic_position"));
    }
}
