//! The committed C header is the generated one, byte for byte.

#[test]
fn the_committed_header_is_the_generated_one() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/include/spacehil.h");
    let generated = spacehil_interface::c_header::generate();
    if std::env::var_os("SPACEHIL_BLESS").is_some() {
        std::fs::write(path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == generated,
        "interface/include/spacehil.h is not what the declarations generate; run \
         `SPACEHIL_BLESS=1 cargo test -p spacehil-interface --test c_header` and commit it"
    );
}

/// `text` is the committed file at `path` (relative to the repository root), or, with
/// `SPACEHIL_BLESS`, becomes it.
fn committed_is(path: &str, text: &str) -> bool {
    let path = format!("{}/../{path}", env!("CARGO_MANIFEST_DIR"));
    if std::env::var_os("SPACEHIL_BLESS").is_some() {
        std::fs::write(&path, text).unwrap();
    }
    std::fs::read_to_string(&path).unwrap_or_default() == text
}

#[test]
fn the_committed_fprime_types_are_the_generated_ones() {
    for (path, text) in [
        (
            "adapters/fprime/Spacehil/Types/SpacehilTypes.fpp",
            spacehil_interface::fpp::fpp_types(),
        ),
        (
            "adapters/fprime/Spacehil/Types/SpacehilConvert.hpp",
            spacehil_interface::fpp::cpp_convert(),
        ),
    ] {
        assert!(
            committed_is(path, &text),
            "{path} is not what the declarations generate; run \
             `SPACEHIL_BLESS=1 cargo test -p spacehil-interface --test c_header` and commit it"
        );
    }
}
