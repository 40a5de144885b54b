//! Every malformed URDF in `tests/bad_urdf/` is refused with its specific error, naming
//! the element and the line it is on.

use spacehil_multibody::{Model, ModelErrorKind as K, Subject};

fn dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_urdf")
}

fn link(n: &str) -> Subject {
    Subject::Link(n.into())
}

fn joint(n: &str) -> Subject {
    Subject::Joint(n.into())
}

#[test]
fn each_bad_urdf_gets_its_error() {
    let cases: Vec<(&str, K, Subject, &str)> = vec![
        ("xml_error", K::Xml, Subject::Robot, "malformed XML"),
        ("cycle", K::Cycle, link("b"), "cycle"),
        ("two_parents", K::TwoParents, link("b"), "two parent joints"),
        (
            "several_roots",
            K::SeveralRoots,
            link("other_base"),
            "several root links",
        ),
        (
            "unreachable_link",
            K::Unreachable,
            link("orphan"),
            "not connected",
        ),
        (
            "unknown_link",
            K::UnknownLink,
            joint("j0"),
            "\"nope\" is not defined",
        ),
        (
            "floating_joint",
            K::UnsupportedJoint,
            joint("j_float"),
            "\"floating\" is not supported",
        ),
        (
            "planar_joint",
            K::UnsupportedJoint,
            joint("j_planar"),
            "\"planar\" is not supported",
        ),
        ("zero_axis", K::ZeroAxis, joint("j_zero"), "zero"),
        (
            "missing_inertial",
            K::MissingInertial,
            link("a"),
            "no <inertial>",
        ),
        ("zero_mass", K::NonPositiveMass, link("a"), "mass is 0"),
        ("negative_mass", K::NonPositiveMass, link("a"), "mass is -1"),
        (
            "inertia_not_pd",
            K::InertiaNotPositiveDefinite,
            link("a"),
            "not positive definite",
        ),
        (
            "triangle_inequality",
            K::TriangleInequality,
            link("a"),
            "triangle inequality",
        ),
        ("nan_mass", K::NotFinite, link("a"), "NaN"),
        ("inf_origin", K::NotFinite, joint("j0"), "NaN or infinite"),
        ("nan_axis", K::NotFinite, joint("j0"), "NaN or infinite"),
        (
            "huge_origin",
            K::NotFinite,
            joint("j0"),
            "<origin> is out of range",
        ),
        (
            "huge_mass",
            K::NotFinite,
            link("a"),
            "<inertial> is out of range",
        ),
        (
            "mimic_joint",
            K::MimicJoint,
            joint("j_mimic"),
            "mimic joints are not supported",
        ),
        ("duplicate_link", K::DuplicateName, link("a"), "used twice"),
        (
            "base_without_inertial",
            K::MissingInertial,
            link("base"),
            "base link has no <inertial>",
        ),
        (
            "limits_reversed",
            K::InvalidLimits,
            joint("j0"),
            "lower limit 1 is above upper limit -1",
        ),
        (
            "armature_negative",
            K::NotFinite,
            joint("j0"),
            "<dynamics armature=\"-0.5\">: expected the reflected rotor inertia, a number >= 0",
        ),
    ];
    let files = std::fs::read_dir(dir()).unwrap().count();
    assert_eq!(files, cases.len(), "every corpus file has a case");
    for (name, kind, subject, text) in cases {
        let path = dir().join(format!("{name}.urdf"));
        let err = Model::from_urdf_file(&path).expect_err(name);
        let shown = err.to_string();
        assert_eq!(err.kind, kind, "{name}: {shown}");
        assert_eq!(err.subject, subject, "{name}: {shown}");
        assert!(
            shown.contains(text),
            "{name}: message lacks {text:?}: {shown}"
        );
        assert!(
            shown.starts_with(&path.display().to_string()),
            "{name}: no file: {shown}"
        );
        let line = err
            .line
            .unwrap_or_else(|| panic!("{name}: no line: {shown}"));
        let source = std::fs::read_to_string(&path).unwrap();
        let line_text = source.lines().nth(line - 1).unwrap();
        match &err.subject {
            Subject::Link(n) | Subject::Joint(n) => assert!(
                line_text.contains(&format!("name=\"{n}\"")),
                "{name}: line {line} is {line_text:?}, not the element"
            ),
            Subject::Robot => {}
        }
    }
}

#[test]
fn missing_file_is_named() {
    let err = Model::from_urdf_file("/nonexistent/robot.urdf").unwrap_err();
    assert_eq!(err.kind, K::FileMissing);
    assert!(err
        .to_string()
        .starts_with("/nonexistent/robot.urdf: cannot read"));
}

/// What urdf-rs refuses (a number that is not one, an unknown joint type, a missing
/// attribute or element) is reported at the line of the element that holds it: the file
/// name ends in `_lineN`.
#[test]
fn urdf_syntax_errors_name_their_line() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_urdf_syntax");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        let line: usize = stem.rsplit("_line").next().unwrap().parse().unwrap();
        let err = Model::from_urdf_file(&path).expect_err(&stem);
        assert_eq!(err.kind, K::Xml, "{stem}: {err}");
        assert_eq!(err.line, Some(line), "{stem}: {err}");
        assert!(
            err.to_string()
                .starts_with(&format!("{}:{line}: ", path.display())),
            "{err}"
        );
        count += 1;
    }
    assert!(count >= 4);
}
