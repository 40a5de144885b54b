//! The command-line tests' harness: the repository's files, scratch folders, unique run
//! ids, and the `spacehil` binary run and read. A test file says `cli_harness!()` for
//! `exe()` and `run(args)` (the binary's path is its crate's `CARGO_BIN_EXE_spacehil`) and
//! imports the rest.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Defines `exe()`, the path of the `spacehil` binary this test crate was built with, and
/// `run(args)`, which runs it and returns its output.
#[macro_export]
macro_rules! cli_harness {
    () => {
        #[allow(dead_code)]
        fn exe() -> &'static str {
            env!("CARGO_BIN_EXE_spacehil")
        }

        #[allow(dead_code)]
        fn run(args: &[&str]) -> std::process::Output {
            $crate::cli::run_binary(exe(), args)
        }
    };
}

/// Runs `exe` with `args` (no shell), waiting for it.
pub fn run_binary(exe: &str, args: &[&str]) -> Output {
    Command::new(exe)
        .args(args)
        .output()
        .expect("spacehil runs")
}

/// What it printed, stdout then stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The repository's root.
pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("testkit/ in the repository")
}

/// A shipped scenario by name: `shipped("motion_sync")` is
/// `config/scenarios/motion_sync.toml`.
pub fn shipped(name: &str) -> PathBuf {
    repo().join("config/scenarios").join(format!("{name}.toml"))
}

/// A fresh, empty scratch folder for `tag`, this process's own.
pub fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spacehil-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("a scratch folder");
    d
}

/// Makes `dir` a working folder whose `config/iceoryx2.toml` gives iceoryx2 a root
/// (`dir/iox`) and a `prefix` of their own: a second "host" on this machine, whose
/// processes never meet the default root's in shared memory.
pub fn iceoryx2_home(dir: &Path, prefix: &str) {
    std::fs::create_dir_all(dir.join("config")).expect("a config folder");
    std::fs::write(
        dir.join("config/iceoryx2.toml"),
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"{prefix}\"\n",
            dir.join("iox").display()
        ),
    )
    .expect("an iceoryx2.toml");
}

/// A run id of its own for `tag` (process and time in it: runs of parallel tests and of
/// earlier test runs never share one).
pub fn unique(tag: &str) -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("after 1970")
        .as_micros()
        % 1_000_000_000;
    format!("t{tag}{}-{t}", std::process::id())
}
