//! The F´ types, generated from the message declarations: the FPP structs the F´ adapter's
//! ports carry (`adapters/fprime/Spacehil/Types/SpacehilTypes.fpp`) and the C++ that copies
//! them to and from the C header's structs (`SpacehilConvert.hpp` beside it). Both files are
//! this text, byte for byte (a test checks it; `SPACEHIL_BLESS=1 cargo test -p
//! spacehil-interface --test c_header` rewrites them after a change).

use std::fmt::Write;

use crate::c_header::{array_lengths, c_length, comment_lines, upper_snake};
use crate::layout::MESSAGES;
use crate::messages::*;
use crate::{CEnum, Field, MessageInfo, Prim};

/// The messages an F´ flight software handles as FPP structs, `Header` first.
const STRUCTS: [&str; 3] = ["Header", "Measurement", "Command"];

/// The constants the FPP module defines, with their doc.
fn constants() -> [(&'static str, u64, &'static str); 4] {
    [
        (
            "MAX_JOINTS",
            MAX_JOINTS as u64,
            "Most joints a robot may have.",
        ),
        (
            "NAME_LEN",
            NAME_LEN as u64,
            "Length of names (NUL-padded UTF-8).",
        ),
        (
            "SENSOR_COUNT",
            SENSOR_COUNT as u64,
            "Sensors of the Measurement (entries of its stale array).",
        ),
        (
            "INTERFACE_VERSION",
            INTERFACE_VERSION as u64,
            "The interface version these types are of.",
        ),
    ]
}

const GENERATED: [&str; 2] = [
    "GENERATED from spacehil's interface/src/messages.rs; do not edit (run",
    "`SPACEHIL_BLESS=1 cargo test -p spacehil-interface --test c_header` after a change).",
];

fn message(name: &str) -> &'static MessageInfo {
    MESSAGES
        .iter()
        .find(|m| m.name == name)
        .expect("a declared message")
}

/// The fields an FPP struct carries: all but padding (`_pad`).
fn carried(m: &MessageInfo) -> impl Iterator<Item = &Field> {
    m.fields.iter().filter(|f| !f.name.starts_with('_'))
}

fn fpp_type(p: Prim) -> &'static str {
    match p {
        Prim::U8 => "U8",
        Prim::U32 => "U32",
        Prim::U64 => "U64",
        Prim::I64 => "I64",
        Prim::F64 => "F64",
        Prim::Header => "Header",
    }
}

/// `lines` as FPP annotations (`@ text`) indented by `indent`.
fn annotate(out: &mut String, indent: &str, lines: &[String]) {
    for l in lines {
        let _ = writeln!(out, "{indent}@ {l}");
    }
}

fn fpp_enum(out: &mut String, name: &str, e: &CEnum) {
    annotate(out, "  ", &comment_lines(e.doc));
    let _ = writeln!(out, "  enum {name} : U32 {{");
    for (variant, value, doc) in e.variants {
        annotate(out, "    ", &comment_lines(doc));
        let _ = writeln!(out, "    {} = {value}", upper_snake(variant));
    }
    out.push_str("  }\n\n");
}

fn fpp_struct(out: &mut String, m: &MessageInfo) {
    annotate(out, "  ", &comment_lines(m.doc));
    let _ = writeln!(out, "  struct {} {{", m.name);
    for f in carried(m) {
        annotate(out, "    ", &comment_lines(f.doc));
        let size: String = array_lengths(f.rust_type)
            .iter()
            .map(|l| format!("[{l}] "))
            .collect();
        let _ = writeln!(out, "    {}: {size}{}", f.name, fpp_type(f.prim));
    }
    out.push_str("  }\n\n");
}

/// The text of `SpacehilTypes.fpp`: module `Spacehil` with the constants, `EndReason`, the
/// structs and a port for each of Measurement and Command.
pub fn fpp_types() -> String {
    let mut out = String::new();
    let lines = [
        "The spacehil flight-computer interface's messages as FPP types.",
        GENERATED[0],
        GENERATED[1],
        "Units and frames: spacehil.h and bridge/README.md.",
    ];
    for l in lines {
        let _ = writeln!(out, "# {l}");
    }
    out.push_str("\nmodule Spacehil {\n\n");
    for (name, value, doc) in constants() {
        let _ = writeln!(out, "  @ {doc}\n  constant {name} = {value}\n");
    }
    fpp_enum(&mut out, "EndReason", &EndReason::C);
    for name in STRUCTS {
        fpp_struct(&mut out, message(name));
    }
    out.push_str(
        "  @ A Measurement, handed on as it came\n  port MeasurementPort(m: Measurement)\n\n",
    );
    out.push_str("  @ The command for the last Measurement\n  port CommandPort(cmd: Command)\n\n");
    out.push_str("}\n");
    out
}

/// One field copied from `from` to `to` (`get`/`set` name the FPP side's accessors).
fn copy_field(out: &mut String, f: &Field, to_fpp: bool) {
    let n = f.name;
    let lengths = array_lengths(f.rust_type);
    match (f.prim, lengths.as_slice(), to_fpp) {
        (Prim::Header, [], true) => {
            let _ = writeln!(out, "    fromC(c.{n}, f.get{n}());");
        }
        (Prim::Header, [], false) => {
            let _ = writeln!(out, "    toC(f.get{n}(), c.{n});");
        }
        (_, [], true) => {
            let _ = writeln!(out, "    f.set{n}(c.{n});");
        }
        (_, [], false) => {
            let _ = writeln!(out, "    c.{n} = f.get{n}();");
        }
        (_, [len], true) => {
            let len = c_length(len);
            let _ = writeln!(
                out,
                "    for (FwSizeType i = 0; i < {len}; i++) f.get{n}()[i] = c.{n}[i];"
            );
        }
        (_, [len], false) => {
            let len = c_length(len);
            let _ = writeln!(
                out,
                "    for (FwSizeType i = 0; i < {len}; i++) c.{n}[i] = f.get{n}()[i];"
            );
        }
        _ => panic!("{n}: F´ structs carry scalars and one-dimensional arrays"),
    }
}

/// The text of `SpacehilConvert.hpp`: `fromC` and `toC` for each struct.
pub fn cpp_convert() -> String {
    let mut out = String::new();
    let lines = [
        "The spacehil SDK's C structs (spacehil.h) to and from the FPP structs of",
        "SpacehilTypes.fpp, field by field (padding is not carried). Allocates nothing.",
        GENERATED[0],
        GENERATED[1],
    ];
    for l in lines {
        let _ = writeln!(out, "// {l}");
    }
    out.push_str("#ifndef SPACEHIL_TYPES_CONVERT_HPP\n#define SPACEHIL_TYPES_CONVERT_HPP\n\n");
    out.push_str("#include <spacehil.h>\n\n");
    for name in STRUCTS {
        let _ = writeln!(out, "#include \"Spacehil/Types/{name}SerializableAc.hpp\"");
    }
    let _ = writeln!(
        out,
        "\nstatic_assert(SPACEHIL_INTERFACE_VERSION == {INTERFACE_VERSION}u, \
         \"spacehil.h and SpacehilTypes.fpp are of different interface versions\");"
    );
    out.push_str("\nnamespace Spacehil {\n");
    for name in STRUCTS {
        let m = message(name);
        let _ = writeln!(
            out,
            "\n//! The C struct spacehil_{name} as the FPP struct {name}."
        );
        let _ = writeln!(
            out,
            "inline void fromC(const spacehil_{name}& c, {name}& f) {{"
        );
        for fld in carried(m) {
            copy_field(&mut out, fld, true);
        }
        out.push_str("}\n");
        let _ = writeln!(
            out,
            "\n//! The FPP struct {name} as the C struct spacehil_{name} (padding zeroed)."
        );
        let _ = writeln!(
            out,
            "inline void toC(const {name}& f, spacehil_{name}& c) {{"
        );
        out.push_str("    c = {};\n");
        for fld in carried(m) {
            copy_field(&mut out, fld, false);
        }
        out.push_str("}\n");
    }
    out.push_str("\n}  // namespace Spacehil\n\n#endif\n");
    out
}
