//! The Zenoh gateway (`spacehil-gateway`, a binary of its own so that Zenoh is compiled
//! only by those who use it): `spacehil gateway`, the bench side of `spacehil run
//! --remote-gnc` and the flight side of `spacehil gnc --connect`.

use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};

/// How long a remote run waits for the other host by default [s].
pub const REMOTE_WAIT_S: u64 = 120;

/// The gateway binary beside this one.
pub fn exe() -> Result<PathBuf> {
    let here = std::env::current_exe()?;
    let gw = here.with_file_name("spacehil-gateway");
    if gw.is_file() {
        return Ok(gw);
    }
    Err(anyhow!(
        "{} is not built: it carries Zenoh and is built on its own, `cargo build --release -p \
         spacehil-gateway` (about 4 min the first time on 2 cores)",
        gw.display()
    ))
}

/// `spacehil gateway ARGS`: runs the gateway in this process's place.
pub fn exec(args: &[String]) -> Result<()> {
    use std::os::unix::process::CommandExt;
    let err = Command::new(exe()?).args(args).exec();
    Err(anyhow!("cannot start spacehil-gateway: {err}"))
}

/// The gateway's command line: `side` is `--listen` (bench) or `--connect` (flight host).
fn command(
    side: &str,
    endpoint: &str,
    run_id: &str,
    wait: Duration,
    peer_timeout_ms: u64,
) -> Result<Command> {
    let mut c = Command::new(exe()?);
    c.args([
        side,
        endpoint,
        "--run-id",
        run_id,
        "--startup-timeout-ms",
        &wait.as_millis().to_string(),
        "--peer-timeout-ms",
        &peer_timeout_ms.to_string(),
    ]);
    Ok(c)
}

/// The bench side's command line, for the launcher (which sets the secret).
pub fn bench_command(
    endpoint: &str,
    run_id: &str,
    wait: Duration,
    peer_timeout_ms: u64,
) -> Result<Command> {
    command("--listen", endpoint, run_id, wait, peer_timeout_ms)
}

/// The flight side for `spacehil gnc --connect`, started before the flight software; it
/// dies with this process.
pub fn start_flight_side(
    endpoint: &str,
    run_id: &str,
    wait: Duration,
    peer_timeout_ms: u64,
) -> Result<FlightSide> {
    use std::os::unix::process::CommandExt;
    let mut c = command("--connect", endpoint, run_id, wait, peer_timeout_ms)?;
    // SAFETY: prctl(2) in the child between fork and exec: async-signal-safe.
    unsafe {
        c.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong);
            Ok(())
        });
    }
    let child = c
        .spawn()
        .map_err(|e| anyhow!("cannot start spacehil-gateway: {e}"))?;
    Ok(FlightSide { child })
}

/// A running flight side.
pub struct FlightSide {
    child: Child,
}

impl FlightSide {
    /// Waits until `done()` says the flight software ended, or the gateway failed (an
    /// error: its reason is on stderr).
    pub fn watch(&mut self, done: impl Fn() -> bool) -> Result<()> {
        while !done() {
            if let Some(s) = self.child.try_wait()? {
                if !s.success() {
                    return Err(anyhow!(
                        "spacehil-gateway ended with {s} (its reason is above): the flight \
                         software stops with it"
                    ));
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }

    /// Waits (at most `bound`) for it to end, then stops it; whether it ended well.
    pub fn finish(mut self, bound: Duration) -> Result<()> {
        let deadline = Instant::now() + bound;
        loop {
            match self.child.try_wait()? {
                Some(s) if s.success() => return Ok(()),
                Some(s) => {
                    return Err(anyhow!(
                        "spacehil-gateway ended with {s} (its reason is above)"
                    ))
                }
                None if Instant::now() >= deadline => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    return Err(anyhow!(
                        "spacehil-gateway was still running {} ms after the flight software ended",
                        bound.as_millis()
                    ));
                }
                None => std::thread::sleep(Duration::from_millis(5)),
            }
        }
    }
}
