//! The C header declares exactly the Rust layouts: a C program compiled against
//! `include/spacehil.h` prints every size and field offset, which must equal Rust's, and
//! the header's layout hash must equal `layout_hash()`.

use std::process::Command;

use spacehil_interface::{layout_hash, layouts};

#[test]
fn c_header_matches_rust_layouts() {
    let dir = std::env::temp_dir().join(format!("spacehil-c-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut c = String::from(
        "#include <stdio.h>\n#include <stddef.h>\n#include \"spacehil.h\"\nint main(void) {\n",
    );
    c.push_str("    printf(\"hash %llx\\n\", (unsigned long long)SPACEHIL_LAYOUT_HASH);\n");
    let mut expected = vec![format!("hash {:x}", layout_hash())];
    for (name, size, fields) in layouts() {
        c.push_str(&format!(
            "    printf(\"{name} %zu\\n\", sizeof(spacehil_{name}));\n"
        ));
        expected.push(format!("{name} {size}"));
        for (f, off) in fields {
            c.push_str(&format!(
                "    printf(\"{name}.{f} %zu\\n\", offsetof(spacehil_{name}, {f}));\n"
            ));
            expected.push(format!("{name}.{f} {off}"));
        }
    }
    c.push_str("    return 0;\n}\n");
    let src = dir.join("layout.c");
    std::fs::write(&src, c).unwrap();
    let exe = dir.join("layout");
    let include = concat!(env!("CARGO_MANIFEST_DIR"), "/include");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Werror", "-I", include, "-o"])
        .arg(&exe)
        .arg(&src)
        .output()
        .expect("a C compiler (cc)");
    assert!(
        out.status.success(),
        "cc failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    let got: Vec<String> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    for (g, e) in got.iter().zip(&expected) {
        assert_eq!(
            g, e,
            "C and Rust disagree (C first); regenerate include/spacehil.h"
        );
    }
    assert_eq!(got.len(), expected.len());
}

#[test]
fn messages_have_no_padding() {
    // Each field ends where the next begins (and the last at the end): no padding bytes,
    // so a digest over a message's bytes is well defined.
    use spacehil_interface::*;
    let field_sizes: Vec<(&str, Vec<usize>)> = vec![
        ("Header", vec![4, 4, 4, 4, 32, 8, 8]),
        (
            "Hello",
            vec![64, 8, 8, 8, 8, 8, 4, 4, 4, 4, 8, 32 * MAX_JOINTS],
        ),
        ("Ready", vec![64, 8, 4, 4, 8]),
        ("Command", vec![64, 8 * MAX_JOINTS, 24, 24]),
        ("Event", vec![64, 4, 4, 8, 8, 96]),
        ("End", vec![64, 4, 4, 128]),
    ];
    for (name, size, fields) in layouts() {
        if let Some((_, sizes)) = field_sizes.iter().find(|(n, _)| *n == name) {
            let mut end = 0;
            for ((f, off), s) in fields.iter().zip(sizes) {
                assert_eq!(*off, end, "{name}.{f} does not follow the previous field");
                end = off + s;
            }
            assert_eq!(end, size, "{name} has trailing padding");
        } else {
            // All-8-byte payloads after the 64-byte header.
            assert_eq!(size % 8, 0, "{name}");
        }
    }
}
