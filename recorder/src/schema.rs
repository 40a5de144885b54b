//! What a log's channels hold. The interface messages are stored as CDR (ros2msg
//! schemas): their `#[repr(C)]` layouts are padding-free and naturally aligned, so the CDR
//! of a message is the 4-byte little-endian encapsulation header followed by the struct's
//! bytes, exactly; decoding is a copy, and every number is kept bit for bit. The field
//! tables come from the interface's declarations (`spacehil-interface`): they are the
//! single source of the schema texts, of decoding for export, and of the per-field
//! comparison in replay.
//! The Foxglove visualisation channels are JSON with Foxglove's schema names.

use bytemuck::{Pod, Zeroable};
use spacehil_interface::{Header, Message, LOGGED};

pub use spacehil_interface::{Field, Prim};

/// One interface message as stored in a log.
#[derive(Clone, Debug)]
pub struct MessageSchema {
    /// The interface type, e.g. `Truth`.
    pub type_name: &'static str,
    /// The MCAP schema name, e.g. `spacehil/msg/Truth`.
    pub schema_name: &'static str,
    /// The log topic, e.g. `/truth`.
    pub topic: &'static str,
    pub size: usize,
    pub fields: &'static [Field],
    /// One line for the schema text.
    pub doc: &'static str,
}

/// The header's fields.
pub fn header_fields() -> &'static [Field] {
    Header::INFO.fields
}

/// Every interface message stored in a log, in the log's channel order.
pub fn message_schemas() -> Vec<MessageSchema> {
    LOGGED
        .iter()
        .map(|m| {
            let log = m.log.expect("a logged message has a channel");
            MessageSchema {
                type_name: m.name,
                schema_name: log.schema_name,
                topic: log.topic,
                size: m.size,
                fields: m.fields,
                doc: log.doc,
            }
        })
        .collect()
}

fn field_lines(out: &mut String, fields: &[Field]) {
    for f in fields {
        let ty = f.prim.ros_name();
        if f.count > 0 {
            out.push_str(&format!("{ty}[{}] {}\n", f.count, f.public_name()));
        } else {
            out.push_str(&format!("{ty} {}\n", f.public_name()));
        }
    }
}

impl MessageSchema {
    /// The ros2msg schema text, with the nested Header definition appended.
    pub fn ros2msg(&self) -> String {
        let mut s = format!(
            "# spacehil {} (interface version {}): {}\n# SI units; frames and conventions in bridge/README.md.\n",
            self.type_name,
            spacehil_interface::INTERFACE_VERSION,
            self.doc
        );
        field_lines(&mut s, self.fields);
        s.push_str(&"=".repeat(80));
        s.push_str("\nMSG: spacehil/Header\n");
        field_lines(&mut s, header_fields());
        s
    }

    /// The field called `name`.
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.public_name() == name)
    }
}

/// CDR encapsulation header: plain CDR, little endian.
pub const CDR_LE: [u8; 4] = [0, 1, 0, 0];

/// A message's CDR bytes into `out` (cleared first).
pub fn encode_cdr<T: Pod>(m: &T, out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&CDR_LE);
    out.extend_from_slice(spacehil_interface::bytes_of(m));
}

/// A message from its CDR bytes; None if the size or encapsulation is wrong.
pub fn decode_cdr<T: Pod>(data: &[u8]) -> Option<T> {
    if data.len() != 4 + std::mem::size_of::<T>() || data[..4] != CDR_LE {
        return None;
    }
    bytemuck::try_pod_read_unaligned(&data[4..]).ok()
}

/// An interface message with every byte zero.
pub fn zeroed<T: Zeroable>() -> T {
    T::zeroed()
}

/// A numeric value of a field, element `i`, from a message's bytes (without the CDR
/// header): integers widened to f64 only for export.
pub fn read_number(bytes: &[u8], f: &Field, i: usize) -> Value {
    let at = f.offset + i * f.prim.size();
    let b = |n: usize| -> [u8; 8] {
        let mut x = [0u8; 8];
        x[..n].copy_from_slice(&bytes[at..at + n]);
        x
    };
    match f.prim {
        Prim::U8 => Value::U(bytes[at] as u64),
        Prim::U32 => Value::U(u64::from_le_bytes(b(4))),
        Prim::U64 => Value::U(u64::from_le_bytes(b(8))),
        Prim::I64 => Value::I(i64::from_le_bytes(b(8))),
        Prim::F64 => Value::F(f64::from_le_bytes(b(8))),
        Prim::Header => Value::U(0),
    }
}

/// One number read from a message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    U(u64),
    I(i64),
    F(f64),
}

/// Foxglove's schema names of the visualisation channels (JSON encoded).
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
pub const LOG: &str = "foxglove.Log";

const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#;
const VEC3: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#;
const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"#;

fn pose() -> String {
    format!(r#"{{"type":"object","properties":{{"position":{VEC3},"orientation":{QUAT}}}}}"#)
}

/// The JSON schema of `foxglove.FrameTransforms`.
pub fn frame_transforms_jsonschema() -> String {
    format!(
        r#"{{"title":"foxglove.FrameTransforms","description":"A list of transforms","type":"object","properties":{{"transforms":{{"type":"array","items":{{"title":"foxglove.FrameTransform","type":"object","properties":{{"timestamp":{TIME},"parent_frame_id":{{"type":"string"}},"child_frame_id":{{"type":"string"}},"translation":{VEC3},"rotation":{QUAT}}}}}}}}}}}"#
    )
}

/// The JSON schema of `foxglove.SceneUpdate` (the primitives spacehil uses, plus models).
pub fn scene_update_jsonschema() -> String {
    let p = pose();
    let arrow = format!(
        r#"{{"type":"object","properties":{{"pose":{p},"shaft_length":{{"type":"number"}},"shaft_diameter":{{"type":"number"}},"head_length":{{"type":"number"}},"head_diameter":{{"type":"number"}},"color":{COLOR}}}}}"#
    );
    let solid =
        format!(r#"{{"type":"object","properties":{{"pose":{p},"size":{VEC3},"color":{COLOR}}}}}"#);
    let cylinder = format!(
        r#"{{"type":"object","properties":{{"pose":{p},"size":{VEC3},"bottom_scale":{{"type":"number"}},"top_scale":{{"type":"number"}},"color":{COLOR}}}}}"#
    );
    let model = format!(
        r#"{{"type":"object","properties":{{"pose":{p},"scale":{VEC3},"color":{COLOR},"override_color":{{"type":"boolean"}},"url":{{"type":"string"}},"media_type":{{"type":"string"}},"data":{{"type":"string","contentEncoding":"base64"}}}}}}"#
    );
    let text = format!(
        r#"{{"type":"object","properties":{{"pose":{p},"billboard":{{"type":"boolean"}},"font_size":{{"type":"number"}},"scale_invariant":{{"type":"boolean"}},"color":{COLOR},"text":{{"type":"string"}}}}}}"#
    );
    format!(
        r#"{{"title":"foxglove.SceneUpdate","description":"An update to the entities displayed in a 3D scene","type":"object","properties":{{"deletions":{{"type":"array","items":{{"type":"object","properties":{{"timestamp":{TIME},"type":{{"type":"integer"}},"id":{{"type":"string"}}}}}}}},"entities":{{"type":"array","items":{{"title":"foxglove.SceneEntity","type":"object","properties":{{"timestamp":{TIME},"frame_id":{{"type":"string"}},"id":{{"type":"string"}},"lifetime":{TIME},"frame_locked":{{"type":"boolean"}},"metadata":{{"type":"array","items":{{"type":"object","properties":{{"key":{{"type":"string"}},"value":{{"type":"string"}}}}}}}},"arrows":{{"type":"array","items":{arrow}}},"cubes":{{"type":"array","items":{solid}}},"spheres":{{"type":"array","items":{solid}}},"cylinders":{{"type":"array","items":{cylinder}}},"texts":{{"type":"array","items":{text}}},"models":{{"type":"array","items":{model}}}}}}}}}}}}}"#
    )
}

/// The schema name of the `/timing` channel.
pub const TICK_TIMING: &str = "spacehil.TickTiming";

/// The JSON schema of `/timing`: each tick's timing on the plant's wall clock.
pub fn tick_timing_jsonschema() -> String {
    r#"{"title":"spacehil.TickTiming","description":"A tick's timing on the plant's wall clock","type":"object","properties":{"tick":{"type":"integer"},"response_us":{"type":"number","description":"Measurement out to Command in [us]; absent on a deadline miss"},"missed":{"type":"boolean"},"wake_late_us":{"type":"number","description":"realtime: how late the bench clock woke for the tick [us]"}}}"#.to_string()
}

/// The JSON schema of `foxglove.Log`.
pub fn log_jsonschema() -> String {
    format!(
        r#"{{"title":"foxglove.Log","description":"A log message","type":"object","properties":{{"timestamp":{TIME},"level":{{"type":"integer","description":"1 debug, 2 info, 3 warning, 4 error, 5 fatal"}},"message":{{"type":"string"}},"name":{{"type":"string"}},"file":{{"type":"string"}},"line":{{"type":"integer","minimum":0}}}}}}"#
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacehil_interface::{Command, Truth};

    #[test]
    fn cdr_round_trips_and_rejects_wrong_sizes() {
        let mut t: Truth = zeroed();
        t.header.tick = 42;
        t.ee_error_axial_m = -0.0;
        t.joint_position[3] = f64::MIN_POSITIVE;
        let mut buf = Vec::new();
        encode_cdr(&t, &mut buf);
        let back: Truth = decode_cdr(&buf).unwrap();
        assert!(bytes_of_eq(&back, &t));
        assert!(decode_cdr::<Truth>(&buf[..buf.len() - 1]).is_none());
        assert!(decode_cdr::<Command>(&buf).is_none());
        let s = message_schemas();
        let truth = s.iter().find(|s| s.type_name == "Truth").unwrap();
        let f = truth.field("joint_position").unwrap();
        assert_eq!(read_number(&buf[4..], f, 3), Value::F(f64::MIN_POSITIVE));
        assert!(truth.ros2msg().contains("float64[16] joint_position\n"));
        assert!(truth.ros2msg().contains("MSG: spacehil/Header\n"));
    }

    fn bytes_of_eq<T: Pod>(a: &T, b: &T) -> bool {
        spacehil_interface::bytes_of(a) == spacehil_interface::bytes_of(b)
    }
}
