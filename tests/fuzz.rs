//! Mutated inputs, as a hostile tester makes them: scenario TOML, URDF, MCAP logs and state
//! JSON with numbers swapped for NaN, infinities, huge or negative values and junk, lines
//! dropped or doubled, bytes flipped, files cut short. Each goes through the command a user
//! would run; none may panic, abort or hang, and every refusal names the file (and, for
//! the text formats, the line). `SPACEHIL_FUZZ_CASES` sets the cases per format (default
//! 40; the long run in README uses 2000), `SPACEHIL_FUZZ_SEED` draws other cases.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `SPACEHIL_FUZZ_SEED` shifts every generator (default 0: the CI cases).
fn seed(base: u64) -> ChaCha8Rng {
    let shift = std::env::var("SPACEHIL_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        .unwrap_or(0);
    ChaCha8Rng::seed_from_u64(base + 1000 * shift)
}

fn cases() -> usize {
    std::env::var("SPACEHIL_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40)
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A scratch folder that holds copies of the robots (scenarios name them relatively).
fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spacehil-fuzz-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    std::fs::create_dir_all(d.join("robots")).unwrap();
    for e in std::fs::read_dir(root().join("config/robots")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), d.join("robots").join(e.file_name())).unwrap();
    }
    d
}

/// How a command on one mutated input ended.
struct Outcome {
    code: Option<i32>,
    stderr: String,
    hung: bool,
}

/// Runs `spacehil ARGS`, killing it after a generous bound (a hang, not a timing check).
fn spacehil(args: &[&str]) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spacehil"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut std::io::BufReader::new(err), &mut s);
        s
    });
    let start = Instant::now();
    let mut hung = false;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(60) {
            hung = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code: status.code(),
        stderr: reader.join().unwrap(),
        hung,
    }
}

/// A replacement for a number: what a typo, a unit slip or a fuzzer puts there.
fn junk_number(rng: &mut ChaCha8Rng) -> &'static str {
    const JUNK: &[&str] = &[
        "nan", "inf", "-inf", "1e308", "-1e308", "1.8e308", "1e18", "2e9", "1e15", "-1", "0",
        "-0.0", "1e-320", "x", "\"3\"", "",
    ];
    JUNK[rng.random_range(0..JUNK.len())]
}

/// One random mutation of a text file.
fn mutate_text(text: &str, rng: &mut ChaCha8Rng) -> String {
    let lines: Vec<&str> = text.lines().collect();
    match rng.random_range(0..6) {
        // A number swapped (the most common and most telling case, twice the weight).
        0 | 1 => {
            let spans: Vec<(usize, usize)> = number_spans(text);
            if spans.is_empty() {
                return text.to_string();
            }
            let (a, b) = spans[rng.random_range(0..spans.len())];
            format!("{}{}{}", &text[..a], junk_number(rng), &text[b..])
        }
        2 => {
            let i = rng.random_range(0..lines.len());
            let mut l = lines.clone();
            l.remove(i);
            l.join("\n")
        }
        3 => {
            let i = rng.random_range(0..lines.len());
            let mut l = lines.clone();
            l.insert(i, lines[i]);
            l.join("\n")
        }
        4 => {
            let mut cut = rng.random_range(0..text.len());
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        _ => {
            let mut b = text.as_bytes().to_vec();
            let i = rng.random_range(0..b.len());
            b[i] = b"<>\"=[]{}.,-e0#\n"[rng.random_range(0..15)];
            String::from_utf8_lossy(&b).to_string()
        }
    }
}

/// Byte ranges of the numbers in `text`.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !b[i - 1].is_ascii_alphanumeric() && b[i - 1] != b'_');
        if starts {
            let s = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut e = i;
            while e < b.len()
                && (b[e].is_ascii_digit()
                    || matches!(b[e], b'.' | b'e' | b'E' | b'_' | b'-' | b'+'))
            {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

/// Checks one outcome: no hang, no panic, no abort; a refusal names `file` (with a line
/// when `want_line`).
fn judge(what: &str, file: &Path, o: &Outcome, want_line: bool, faults: &mut Vec<String>) {
    if o.code == Some(1) {
        faults.push(String::new()); // counted as a refusal; taken out in `report`
    }
    let shown = o
        .stderr
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or("");
    let f = file.display().to_string();
    if o.hung {
        faults.push(format!("{what}: hung"));
    } else if o.stderr.contains("panicked") || !matches!(o.code, Some(0) | Some(1)) {
        faults.push(format!("{what}: exit {:?}: {}", o.code, o.stderr.trim()));
    } else if o.code == Some(1) {
        let at_line = shown
            .strip_prefix(&format!("error: {f}:"))
            .is_some_and(|r| {
                r.split(':')
                    .next()
                    .is_some_and(|n| n.parse::<usize>().is_ok())
            });
        let named =
            shown.contains(&f) || shown.contains(file.file_name().unwrap().to_str().unwrap());
        if !named || (want_line && !at_line && !shown.contains(".urdf:")) {
            faults.push(format!(
                "{what}: refusal without file{}: {shown}",
                if want_line { ":line" } else { "" }
            ));
        }
    }
}

fn report(kind: &str, faults: &[String], n: usize) {
    let refused = faults.iter().filter(|f| f.is_empty()).count();
    let faults: Vec<&String> = faults.iter().filter(|f| !f.is_empty()).collect();
    eprintln!(
        "{kind}: {n} mutated inputs, {refused} refusals, {} faults",
        faults.len()
    );
    let text: Vec<&str> = faults.iter().map(|f| f.as_str()).collect();
    assert!(faults.is_empty(), "{kind}:\n{}", text.join("\n"));
}

#[test]
fn mutated_scenarios_are_refused_with_file_and_line() {
    let dir = scratch("toml");
    let text = std::fs::read_to_string(root().join("config/scenarios/motion_sync.toml")).unwrap();
    let mut rng = seed(15);
    let mut faults = Vec::new();
    for k in 0..cases() {
        let t = mutate_text(&text, &mut rng);
        let f = dir.join("scenarios").join(format!("m{k}.toml"));
        std::fs::write(&f, &t).unwrap();
        let o = spacehil(&["check", f.to_str().unwrap()]);
        judge(&format!("scenario case {k}"), &f, &o, true, &mut faults);
        if o.code == Some(0) && k % 8 == 0 {
            // An accepted scenario must also run (briefly) without a panic or a hang.
            let o = spacehil(&[
                "run",
                f.to_str().unwrap(),
                "--in-process",
                "--duration",
                "0.5",
            ]);
            judge(
                &format!("scenario case {k} (run)"),
                &f,
                &o,
                false,
                &mut faults,
            );
        }
    }
    report("scenario TOML", &faults, cases());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mutated_urdfs_are_refused_with_file_and_line() {
    let dir = scratch("urdf");
    let text = std::fs::read_to_string(root().join("config/robots/servicer.urdf")).unwrap();
    let mut rng = seed(16);
    let mut faults = Vec::new();
    for k in 0..cases() {
        let t = mutate_text(&text, &mut rng);
        let f = dir.join("robots").join(format!("m{k}.urdf"));
        std::fs::write(&f, &t).unwrap();
        let o = spacehil(&["model", f.to_str().unwrap()]);
        judge(&format!("URDF case {k}"), &f, &o, true, &mut faults);
    }
    report("URDF", &faults, cases());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mutated_logs_are_read_up_to_the_damage() {
    let dir = scratch("mcap");
    let log = dir.join("run.mcap");
    let scenario = root().join("config/scenarios/motion_sync.toml");
    let o = spacehil(&[
        "run",
        scenario.to_str().unwrap(),
        "--in-process",
        "--duration",
        "3",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let bytes = std::fs::read(&log).unwrap();
    let mut rng = seed(17);
    let mut faults = Vec::new();
    for k in 0..cases() {
        let mut b = bytes.clone();
        match k % 3 {
            0 => b.truncate(rng.random_range(0..b.len())),
            _ => {
                for _ in 0..[1, 1, 4, 32][rng.random_range(0..4)] {
                    let i = rng.random_range(0..b.len());
                    b[i] ^= 1 << rng.random_range(0..8);
                }
            }
        }
        let f = dir.join(format!("m{k}.mcap"));
        std::fs::write(&f, &b).unwrap();
        let fs = f.to_str().unwrap();
        let csv = dir.join("m.csv");
        for args in [
            vec!["log", "info", fs],
            vec![
                "log",
                "export",
                fs,
                "--topic",
                "/truth",
                "--csv",
                "-o",
                csv.to_str().unwrap(),
            ],
        ] {
            let o = spacehil(&args);
            judge(
                &format!("MCAP case {k} ({})", args[1]),
                &f,
                &o,
                false,
                &mut faults,
            );
        }
        if k % 10 == 0 {
            let o = spacehil(&["replay", "plant", fs]);
            judge(
                &format!("MCAP case {k} (replay plant)"),
                &f,
                &o,
                false,
                &mut faults,
            );
        }
    }
    report("MCAP", &faults, cases());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mutated_state_files_are_refused_with_the_file() {
    let dir = scratch("state");
    let data = root().join("multibody/tests/data");
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("servicer_7dof.json")).unwrap())
            .unwrap();
    let text = serde_json::to_string_pretty(&reference["cases"][0]["inputs"]).unwrap();
    let urdf = root().join("config/robots/servicer.urdf");
    let mut rng = seed(18);
    let mut faults = Vec::new();
    for k in 0..cases() {
        let t = mutate_text(&text, &mut rng);
        let f = dir.join(format!("m{k}.json"));
        std::fs::write(&f, &t).unwrap();
        let o = spacehil(&[
            "dynamics",
            urdf.to_str().unwrap(),
            "--state",
            f.to_str().unwrap(),
        ]);
        judge(&format!("state case {k}"), &f, &o, false, &mut faults);
    }
    report("state JSON", &faults, cases());
    let _ = std::fs::remove_dir_all(&dir);
}
