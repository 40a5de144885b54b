//! What a log's channels hold. The interface messages are stored as CDR (ros2msg
//! schemas): their `#[repr(C)]` layouts are padding-free and naturally aligned, so the CDR
//! of a message is the 4-byte little-endian encapsulation header followed by the struct's
//! bytes, exactly; decoding is a copy, and every number is kept bit for bit. The field
//! tables below are the single source of the schema texts, of decoding for export, and of
//! the per-field comparison in replay; a test checks them against the Rust layouts.
//! The Foxglove visualisation channels are JSON with Foxglove's schema names.

use bytemuck::{Pod, Zeroable};
use spacehil_bridge::msg::{
    Command, End, Event, Header, Hello, Measurement, Telemetry, Truth, MAX_CONTACTS, MAX_ELASTIC,
    MAX_FLEX_LINKS, MAX_JOINTS, NAME_LEN,
};

/// A primitive field type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    U8,
    U32,
    U64,
    I64,
    F64,
    /// The 64-byte message header (a nested message).
    Header,
}

impl Prim {
    pub fn size(self) -> usize {
        match self {
            Prim::U8 => 1,
            Prim::U32 => 4,
            Prim::U64 | Prim::I64 | Prim::F64 => 8,
            Prim::Header => std::mem::size_of::<Header>(),
        }
    }

    fn ros_name(self) -> &'static str {
        match self {
            Prim::U8 => "uint8",
            Prim::U32 => "uint32",
            Prim::U64 => "uint64",
            Prim::I64 => "int64",
            Prim::F64 => "float64",
            Prim::Header => "spacehil/Header",
        }
    }
}

/// One field of a message: name, type, array length (0 = scalar), byte offset.
#[derive(Clone, Copy, Debug)]
pub struct Field {
    pub name: &'static str,
    pub prim: Prim,
    pub count: usize,
    pub offset: usize,
}

impl Field {
    /// The field's size in bytes.
    pub fn size(&self) -> usize {
        self.prim.size() * self.count.max(1)
    }

    /// The name in schemas and exports (a leading `_` is not allowed in ros2msg).
    pub fn public_name(&self) -> &'static str {
        self.name.trim_start_matches('_')
    }
}

macro_rules! fields {
    ($t:ty { $($f:ident : $p:ident $([$n:expr])?),* $(,)? }) => {
        vec![$(Field {
            name: stringify!($f),
            prim: Prim::$p,
            count: 0 $(+ $n)?,
            offset: std::mem::offset_of!($t, $f),
        }),*]
    };
}

/// One interface message as stored in a log.
#[derive(Clone, Debug)]
pub struct MessageSchema {
    /// The bridge type, e.g. `Truth`.
    pub type_name: &'static str,
    /// The MCAP schema name, e.g. `spacehil/msg/Truth`.
    pub schema_name: &'static str,
    /// The log topic, e.g. `/truth`.
    pub topic: &'static str,
    pub size: usize,
    pub fields: Vec<Field>,
    /// One line for the schema text.
    pub doc: &'static str,
}

/// The header's fields.
pub fn header_fields() -> Vec<Field> {
    fields!(Header {
        magic: U32,
        interface_version: U32,
        kind: U32,
        n: U32,
        run_id: U8[NAME_LEN],
        tick: U64,
        t_ns: I64,
    })
}

/// Every interface message stored in a log, in the log's channel order.
pub fn message_schemas() -> Vec<MessageSchema> {
    use std::mem::size_of;
    const J: usize = MAX_JOINTS;
    const FL: usize = MAX_FLEX_LINKS;
    const EL: usize = MAX_ELASTIC;
    const C: usize = MAX_CONTACTS;
    vec![
        MessageSchema {
            type_name: "Hello",
            schema_name: "spacehil/msg/Hello",
            topic: "/hello",
            size: size_of::<Hello>(),
            doc: "The plant's Hello: timing, seed and joint names (16 x 32 bytes, NUL-padded).",
            fields: fields!(Hello {
                header: Header,
                layout_hash: U64,
                dt_ns: U64,
                control_period_ns: U64,
                ticks: U64,
                seed: U64,
                pid: U32,
                realtime: U32,
                command_latency_ticks: U32,
                flags: U32,
                auth: U64,
                joint_names: U8[J * NAME_LEN],
            }),
        },
        MessageSchema {
            type_name: "Measurement",
            schema_name: "spacehil/msg/Measurement",
            topic: "/measurement",
            size: size_of::<Measurement>(),
            doc: "What the sensors reported at a control tick (see bridge/README.md).",
            fields: fields!(Measurement {
                header: Header,
                joint_position: F64[J],
                joint_position_t_ns: I64,
                joint_rate: F64[J],
                joint_rate_t_ns: I64,
                base_q_b_to_o: F64[4],
                base_q_t_ns: I64,
                base_rate_b: F64[3],
                base_rate_t_ns: I64,
                base_position_o: F64[3],
                base_position_t_ns: I64,
                base_velocity_o: F64[3],
                base_velocity_t_ns: I64,
                target_position_b: F64[3],
                target_position_t_ns: I64,
                target_q_t_to_b: F64[4],
                target_q_t_ns: I64,
            }),
        },
        MessageSchema {
            type_name: "Truth",
            schema_name: "spacehil/msg/Truth",
            topic: "/truth",
            size: size_of::<Truth>(),
            doc: "The true state at a control tick, with the true end-effector errors.",
            fields: fields!(Truth {
                header: Header,
                base_q_b_to_o: F64[4],
                base_position_o: F64[3],
                base_rate_b: F64[3],
                base_velocity_o: F64[3],
                joint_position: F64[J],
                joint_rate: F64[J],
                joint_effort_applied: F64[J],
                base_force_applied_b: F64[3],
                base_torque_applied_b: F64[3],
                target_q_t_to_o: F64[4],
                target_rate_t: F64[3],
                ee_position_o: F64[3],
                ee_q_to_o: F64[4],
                orbit_radius_m: F64,
                orbit_radius_rate_m_s: F64,
                orbit_theta_rad: F64,
                orbit_theta_rate_rad_s: F64,
                kinetic_energy: F64,
                linear_momentum_o: F64[3],
                angular_momentum_o: F64[3],
                limit_events: U64,
                ee_error_axial_m: F64,
                ee_error_normal_m: F64,
                ee_error_attitude_rad: F64,
                ee_desired_position_o: F64[3],
                ee_desired_q_to_o: F64[4],
                flex_tip_deflection_m: F64[3 * FL],
                flex_tip_rotation_rad: F64[3 * FL],
                flex_elastic_energy_j: F64[FL],
                ee_flex_offset_m: F64,
                ee_flex_offset_rad: F64,
                n_flex_links: U32,
                n_elastic: U32,
                elastic_position: F64[EL],
                elastic_rate: F64[EL],
                target_position_o: F64[3],
                target_velocity_o: F64[3],
                n_contacts: U32,
                _pad_contacts: U32,
                contact_begins: U64,
                contact_body_a: U32[C],
                contact_body_b: U32[C],
                contact_point_o: F64[3 * C],
                contact_normal_o: F64[3 * C],
                contact_penetration_m: F64[C],
                contact_force_o: F64[3 * C],
                contact_peak_normal_force_n: F64,
            }),
        },
        MessageSchema {
            type_name: "Command",
            schema_name: "spacehil/msg/Command",
            topic: "/command",
            size: size_of::<Command>(),
            doc: "Every command the plant received, as sent by the flight software.",
            fields: fields!(Command {
                header: Header,
                joint_effort: F64[J],
                base_force_b: F64[3],
                base_torque_b: F64[3],
            }),
        },
        MessageSchema {
            type_name: "Telemetry",
            schema_name: "spacehil/msg/Telemetry",
            topic: "/telemetry",
            size: size_of::<Telemetry>(),
            doc: "The flight software's own (estimated) view, with every command.",
            fields: fields!(Telemetry {
                header: Header,
                ee_error_axial_m: F64,
                ee_error_normal_m: F64,
                ee_error_attitude_rad: F64,
                settle_time_s: F64,
                within_tolerance: U32,
                _pad: U32,
                target_q_t_to_o: F64[4],
                target_rate_t: F64[3],
                ee_desired_position_o: F64[3],
                ee_desired_q_to_o: F64[4],
            }),
        },
        MessageSchema {
            type_name: "Event",
            schema_name: "spacehil/msg/Event",
            topic: "/event",
            size: size_of::<Event>(),
            doc: "A limit hit or a fault (kinds in bridge/README.md); text NUL-padded.",
            fields: fields!(Event {
                header: Header,
                kind: U32,
                index: U32,
                value: F64,
                limit: F64,
                text: U8[96],
            }),
        },
        MessageSchema {
            type_name: "End",
            schema_name: "spacehil/msg/End",
            topic: "/end",
            size: size_of::<End>(),
            doc: "Why the run ended: 0 completed, 1 fault, 2 peer lost; text NUL-padded.",
            fields: fields!(End {
                header: Header,
                reason: U32,
                _pad: U32,
                text: U8[128],
            }),
        },
    ]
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
            spacehil_bridge::msg::INTERFACE_VERSION,
            self.doc
        );
        field_lines(&mut s, &self.fields);
        s.push_str(&"=".repeat(80));
        s.push_str("\nMSG: spacehil/Header\n");
        field_lines(&mut s, &header_fields());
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
    out.extend_from_slice(spacehil_bridge::msg::bytes_of(m));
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

/// The JSON schema of `foxglove.Log`.
pub fn log_jsonschema() -> String {
    format!(
        r#"{{"title":"foxglove.Log","description":"A log message","type":"object","properties":{{"timestamp":{TIME},"level":{{"type":"integer","description":"1 debug, 2 info, 3 warning, 4 error, 5 fatal"}},"message":{{"type":"string"}},"name":{{"type":"string"}},"file":{{"type":"string"}},"line":{{"type":"integer","minimum":0}}}}}}"#
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tables cover every byte of every message, in order, with no gap: the schema
    /// texts describe the Rust (and C) layouts exactly.
    #[test]
    fn field_tables_tile_the_layouts() {
        let mut all = vec![("Header", std::mem::size_of::<Header>(), header_fields())];
        for s in message_schemas() {
            all.push((s.type_name, s.size, s.fields.clone()));
        }
        for (name, size, fields) in all {
            let mut at = 0;
            for f in &fields {
                assert_eq!(
                    f.offset, at,
                    "{name}.{} starts where the previous ends",
                    f.name
                );
                at += f.size();
            }
            assert_eq!(at, size, "{name}: the fields add up to the struct");
        }
    }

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
        spacehil_bridge::msg::bytes_of(a) == spacehil_bridge::msg::bytes_of(b)
    }
}
