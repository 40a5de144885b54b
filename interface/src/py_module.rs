//! The Python module of the message layouts, generated from the declarations like the C
//! header: ctypes structs, the constants and the enums. The SDK's Python package ships it
//! as `fsw/python/spacehil_fsw/messages.py` (a test checks it is this text).

use std::fmt::Write;

use crate::c_header::{array_lengths, comment_lines, constant_values, upper_snake};
use crate::layout::MESSAGES;
use crate::messages::*;
use crate::{CEnum, Field, MessageInfo, Prim};

const INTRO: &str = "\
spacehil flight-computer interface: the message layouts as ctypes structures.

GENERATED from interface/src/messages.rs, like spacehil.h; do not edit (run
`SPACEHIL_BLESS=1 cargo test -p spacehil-fsw` after changing the declarations).

Every message is a fixed-size, pointer-free struct starting with a Header. `type_name()`
gives the iceoryx2 type name. Frames and units: bridge/README.md. Importing this module
loads no library.";

fn ctype(p: Prim) -> &'static str {
    match p {
        Prim::U8 => "ctypes.c_uint8",
        Prim::U32 => "ctypes.c_uint32",
        Prim::U64 => "ctypes.c_uint64",
        Prim::I64 => "ctypes.c_int64",
        Prim::F64 => "ctypes.c_double",
        Prim::Header => "Header",
    }
}

/// A field's ctypes type: `ctypes.c_double * MAX_JOINTS`, innermost length first.
fn field_type(f: &Field) -> String {
    array_lengths(f.rust_type)
        .iter()
        .rev()
        .fold(ctype(f.prim).to_string(), |ty, len| {
            let len = if len.contains(' ') {
                format!("({len})")
            } else {
                len.to_string()
            };
            if ty.contains(' ') {
                format!("({ty}) * {len}")
            } else {
                format!("{ty} * {len}")
            }
        })
}

/// `spacehil_end_reason` as `EndReason`.
fn class_name(c_name: &str) -> String {
    c_name
        .trim_start_matches("spacehil_")
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

fn py_enum(out: &mut String, e: &CEnum) {
    let _ = writeln!(out, "\nclass {}(enum.IntEnum):", class_name(e.name));
    let _ = writeln!(out, "    \"\"\"{}\"\"\"\n", comment_lines(e.doc).join(" "));
    for (name, value, doc) in e.variants {
        let _ = writeln!(out, "    {} = {value}", upper_snake(name));
        let doc = comment_lines(doc).join(" ");
        if !doc.is_empty() {
            let _ = writeln!(out, "    \"\"\"{doc}\"\"\"");
        }
    }
    out.push('\n');
}

fn py_struct(out: &mut String, m: &MessageInfo) {
    let _ = writeln!(out, "\nclass {}(ctypes.Structure):", m.name);
    let _ = writeln!(out, "    \"\"\"{}\"\"\"\n", comment_lines(m.doc).join(" "));
    let offsets: Vec<String> = m.fields.iter().map(|f| f.offset.to_string()).collect();
    let _ = writeln!(out, "    SIZE = {}", m.size);
    let _ = writeln!(out, "    OFFSETS = ({},)", offsets.join(", "));
    out.push_str("    _fields_ = [\n");
    for f in m.fields {
        let doc = comment_lines(f.doc).join(" ");
        if !doc.is_empty() {
            let _ = writeln!(out, "        # {doc}");
        }
        let _ = writeln!(out, "        (\"{}\", {}),", f.name, field_type(f));
    }
    out.push_str("    ]\n\n    @staticmethod\n    def type_name():\n");
    let _ = writeln!(out, "        return \"{}\"\n", m.type_name);
}

/// The text of `spacehil_fsw/messages.py`.
pub fn generate() -> String {
    let mut out = format!("\"\"\"{INTRO}\n\"\"\"\n\nimport ctypes\nimport enum\n\n");
    for (name, value, doc) in constant_values() {
        let _ = writeln!(out, "{name} = {value}\n\"\"\"{doc}\"\"\"");
    }
    out.push('\n');
    for e in ENUMS {
        py_enum(&mut out, &e);
    }
    for m in MESSAGES {
        py_struct(&mut out, m);
    }
    let names: Vec<&str> = MESSAGES.iter().map(|m| m.name).collect();
    let _ = writeln!(
        out,
        "\nMESSAGES = ({},)\n\"\"\"Every message, in the order the layout hash covers them.\"\"\"\n",
        names.join(", ")
    );
    out.push_str(
        "for _m in MESSAGES:\n    \
         _offsets = tuple(getattr(_m, _f[0]).offset for _f in _m._fields_)\n    \
         if ctypes.sizeof(_m) != _m.SIZE or _offsets != _m.OFFSETS:\n        \
         raise ImportError(f\"spacehil_fsw.messages: {_m.__name__} is laid out differently \
         from spacehil.h here (an unusual ctypes ABI)\")\n",
    );
    out
}
