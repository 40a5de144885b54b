//! The C header, generated from the message declarations: `include/spacehil.h` is this
//! text, byte for byte (a test checks it; `SPACEHIL_BLESS=1 cargo test -p
//! spacehil-interface` rewrites it after a change).

use std::fmt::Write;

use crate::layout::{layout_hash, MESSAGES};
use crate::messages::*;
use crate::{CEnum, Field, MessageInfo};

/// The constants the header defines, with their C literal and a comment.
fn constants() -> Vec<(&'static str, String, &'static str)> {
    vec![
        (
            "MAX_JOINTS",
            MAX_JOINTS.to_string(),
            "Most joints a robot may have.",
        ),
        (
            "MAX_FLEX_LINKS",
            MAX_FLEX_LINKS.to_string(),
            "Flexible links the truth stream carries.",
        ),
        (
            "MAX_ELASTIC",
            MAX_ELASTIC.to_string(),
            "Elastic coordinates the truth stream carries.",
        ),
        (
            "MAX_CONTACTS",
            MAX_CONTACTS.to_string(),
            "Contacts the truth stream carries at a tick.",
        ),
        (
            "NAME_LEN",
            NAME_LEN.to_string(),
            "Length of names (NUL-padded UTF-8).",
        ),
        (
            "SENSOR_COUNT",
            SENSOR_COUNT.to_string(),
            "Sensors of the Measurement (entries of its stale array).",
        ),
        (
            "MAX_FAULTS",
            MAX_FAULTS.to_string(),
            "Most faults a scenario may have (bits of Truth.faults_active).",
        ),
        (
            "CONTACT_BODY_TARGET",
            format!("0x{CONTACT_BODY_TARGET:08X}u"),
            "The contact body index of the target.",
        ),
        (
            "MAGIC",
            format!("0x{MAGIC:08X}u"),
            "\"SHIL\" little-endian.",
        ),
        (
            "INTERFACE_VERSION",
            format!("{INTERFACE_VERSION}u"),
            "Bumped on any change of meaning or layout.",
        ),
        (
            "HELLO_RECORDER",
            format!("{HELLO_RECORDER}u"),
            "Hello.flags: a recorder is required.",
        ),
        (
            "HELLO_AUTHENTICATED",
            format!("{HELLO_AUTHENTICATED}u"),
            "Hello.flags: only holders of the run's secret may join.",
        ),
        (
            "LAYOUT_HASH",
            format!("0x{:016x}ULL", layout_hash()),
            "Hash of every layout below; sent in Hello and Ready.",
        ),
    ]
}

const INTRO: &str = "\
spacehil flight-computer interface: the message layouts.

GENERATED from interface/src/messages.rs; do not edit (run
`SPACEHIL_BLESS=1 cargo test -p spacehil-interface` after changing the declarations).

Every message is a fixed-size, pointer-free struct starting with a spacehil_Header.
Services are iceoryx2 publish-subscribe services named \"spacehil/<run_id>/<topic>\", with
the iceoryx2 type names given next to each struct. See bridge/README.md for units, frames
and the lockstep protocol.

Frames: O = simulation frame (origin in free fall on the target's reference orbit, where
the target CoM starts and stays unless contact pushes it; inertial axes, = LVLH at t = 0);
B = servicer base frame (base CoM, base inertial axes); T = target body frame. Quaternions
are Hamilton [x, y, z, w], rotating the named frame into its parent.
";

/// A doc comment as C comment text: one line per doc line, Rust link marks removed.
pub(crate) fn comment_lines(doc: &str) -> Vec<String> {
    doc.lines()
        .map(|l| {
            l.trim()
                .replace("[`", "")
                .replace("`]", "")
                .replace('`', "")
        })
        .filter(|l| !l.is_empty())
        .collect()
}

/// `lines` as a C comment indented by `indent`.
fn comment(out: &mut String, indent: &str, lines: &[String]) {
    match lines {
        [] => {}
        [one] => {
            let _ = writeln!(out, "{indent}/* {one} */");
        }
        _ => {
            for (i, l) in lines.iter().enumerate() {
                let open = if i == 0 { "/* " } else { " * " };
                let close = if i + 1 == lines.len() { " */" } else { "" };
                let _ = writeln!(out, "{indent}{open}{l}{close}");
            }
        }
    }
}

/// An array length written in Rust (`3 * MAX_CONTACTS`) as C.
pub(crate) fn c_length(rust: &str) -> String {
    rust.split_whitespace()
        .map(|tok| {
            if tok.chars().all(|c| c.is_ascii_uppercase() || c == '_') {
                format!("SPACEHIL_{tok}")
            } else {
                tok.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The array lengths of a Rust field type as written, outermost first:
/// `[[u8; NAME_LEN]; MAX_JOINTS]` gives `["MAX_JOINTS", "NAME_LEN"]`.
pub(crate) fn array_lengths(rust_type: &str) -> Vec<&str> {
    let mut ty = rust_type.trim();
    let mut lengths = Vec::new();
    while let Some(inner) = ty.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        let semi = inner.rfind(';').expect("an array type has a length");
        lengths.push(inner[semi + 1..].trim());
        ty = inner[..semi].trim();
    }
    lengths
}

/// A field's C declaration: `double joint_position[SPACEHIL_MAX_JOINTS]`.
fn declaration(f: &Field) -> String {
    let dims: String = array_lengths(f.rust_type)
        .iter()
        .map(|l| format!("[{}]", c_length(l)))
        .collect();
    format!("{} {}{dims};", f.prim.c_name(), f.name)
}

/// `JointEffortSaturated` as `JOINT_EFFORT_SATURATED`.
pub(crate) fn upper_snake(camel: &str) -> String {
    let mut out = String::new();
    for (i, c) in camel.chars().enumerate() {
        if c.is_ascii_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

fn c_enum(out: &mut String, e: &CEnum) {
    comment(out, "", &comment_lines(e.doc));
    let _ = writeln!(out, "enum {} {{", e.name);
    for (name, value, doc) in e.variants {
        comment(out, "    ", &comment_lines(doc));
        let _ = writeln!(out, "    {}{} = {value},", e.prefix, upper_snake(name));
    }
    out.push_str("};\n\n");
}

fn c_struct(out: &mut String, m: &MessageInfo) {
    let mut lines = comment_lines(m.doc);
    let topic = if m.name == "Header" {
        String::new()
    } else {
        format!(", topic \"{}\"", m.name.to_lowercase())
    };
    lines.push(format!("iceoryx2 type name \"{}\"{topic}.", m.type_name));
    comment(out, "", &lines);
    out.push_str("typedef struct {\n");
    for f in m.fields {
        comment(out, "    ", &comment_lines(f.doc));
        let _ = writeln!(out, "    {}", declaration(f));
    }
    let _ = writeln!(out, "}} spacehil_{};\n", m.name);
}

/// The header's constants as `(name, value, doc)`, the value a Python literal.
pub(crate) fn constant_values() -> Vec<(&'static str, String, &'static str)> {
    constants()
        .into_iter()
        .map(|(name, c, doc)| {
            let value = c.trim_end_matches(['U', 'L', 'u']).to_lowercase();
            (name, value, doc)
        })
        .collect()
}

/// The text of `include/spacehil.h`.
pub fn generate() -> String {
    let mut out = String::new();
    let intro: Vec<String> = INTRO.lines().map(str::to_string).collect();
    out.push_str("/* ");
    out.push_str(&intro.join("\n * ").replace(" * \n", " *\n"));
    out.push_str("\n */\n#ifndef SPACEHIL_H\n#define SPACEHIL_H\n\n#include <stdint.h>\n\n");
    for (name, value, doc) in constants() {
        let _ = writeln!(out, "/* {doc} */\n#define SPACEHIL_{name} {value}");
    }
    out.push('\n');
    for e in ENUMS {
        c_enum(&mut out, &e);
    }
    for m in MESSAGES {
        c_struct(&mut out, m);
    }
    out.push_str("#endif\n");
    out
}
