//! Every bad scenario in `tests/bad_scenarios/` is refused with an error that names the
//! file, the line marked `# ERROR` in it, and says what was expected (first-line
//! `# expect:` comment).

use spacehil_config::Scenario;

#[test]
fn each_bad_scenario_names_file_line_and_expectation() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenarios");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text
            .lines()
            .next()
            .unwrap()
            .strip_prefix("# expect: ")
            .expect("expect line");
        let line = text
            .lines()
            .position(|l| l.contains("# ERROR"))
            .expect("ERROR marker")
            + 1;
        let err = Scenario::from_file(&path)
            .err()
            .unwrap_or_else(|| panic!("{} accepted", path.display()));
        let shown = err.to_string();
        assert!(
            shown.starts_with(&format!("{}:{line}: ", path.display())),
            "wrong place: {shown}"
        );
        assert!(
            shown.contains(expect),
            "{}: {shown}\nlacks: {expect}",
            path.display()
        );
        assert_eq!(shown.lines().count(), 1, "one line: {shown}");
        count += 1;
    }
    assert!(count >= 18, "corpus has {count} files");
}

#[test]
fn shipped_scenarios_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let s = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.robot_path.exists());
        assert_eq!(s.steps_per_control(), 10);
    }
}
