//! spacehil's flight-software SDK: the C API of `include/spacehil_fsw.h`, over the
//! bridge's iceoryx2 transport, which it hides entirely.
//!
//! One handle per flight process: open it on the run (its id from the argument or
//! `SPACEHIL_RUN_ID`, the run's secret from `SPACEHIL_RUN_SECRET`, as the launcher sets
//! them), do the handshake, then per tick wait for the next Measurement (or End) and send
//! the Command. A handle is used by one thread at a time (thread-compatible, no global
//! state). The SDK allocates nothing per tick (iceoryx2 0.10's publisher allocates 48
//! bytes for each sample it sends: one per command). No panic crosses the C boundary: a
//! call that would panic returns [`ERR_INTERNAL`] with the reason in the last error.

use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use spacehil_bridge::auth::RunSecret;
use spacehil_bridge::ipc::WaitPolicy;
use spacehil_bridge::ports::{IpcGncPort, Next};
use spacehil_bridge::BridgeError;
use spacehil_interface::{Command, End, Hello, Measurement, Telemetry};

/// The SDK's version, `major << 16 | minor << 8 | patch` (see [`spacehil_fsw_version`]).
pub const VERSION: u32 = 1 << 16;
const VERSION_TEXT: &CStr = c"1.0.0";

/// Return codes (`SPACEHIL_FSW_*` in the header).
pub const TIMEOUT: i32 = 0;
pub const OK: i32 = 0;
pub const MEASUREMENT: i32 = 1;
pub const END: i32 = 2;
/// A null pointer or a run id that is not one.
pub const ERR_ARGUMENT: i32 = -1;
/// The shared-memory transport failed (or another process holds this run's ports).
pub const ERR_TRANSPORT: i32 = -2;
/// The plant speaks another interface version or layout, another run, or was refused.
pub const ERR_MISMATCH: i32 = -3;
/// The plant died, stalled, or never came.
pub const ERR_PEER: i32 = -4;
/// A call out of order (a command before the handshake, a second handshake).
pub const ERR_STATE: i32 = -5;
/// A bug in the SDK (a panic caught at the boundary).
pub const ERR_INTERNAL: i32 = -6;

/// `timeout_ms` meaning "the protocol's own bound": 60 s for the handshake and the first
/// measurement, then the plant's stall bound plus a control period (in lockstep, longer
/// while the plant is at work on a busy machine: see `IpcGncPort::next_within_bound`).
pub const DEFAULT_TIMEOUT: u32 = u32::MAX;

/// The startup bound of [`DEFAULT_TIMEOUT`].
const STARTUP: Duration = Duration::from_secs(60);

/// The environment variable that sets the startup bound of [`DEFAULT_TIMEOUT`] [s]
/// (`spacehil run` sets it to its `--startup-timeout-s`).
const STARTUP_ENV: &str = "SPACEHIL_STARTUP_TIMEOUT_S";

/// The startup bound: [`STARTUP_ENV`] when it holds a number of seconds, else 60 s.
fn startup() -> Duration {
    std::env::var(STARTUP_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .and_then(|s| Duration::try_from_secs_f64(s).ok())
        .unwrap_or(STARTUP)
}

/// An open connection to a run (opaque in C).
pub struct SpacehilFsw {
    /// On the heap: it is 11.5 KB, and every move of it would be a copy on a small stack.
    port: Option<Box<IpcGncPort>>,
    error: CString,
}

impl SpacehilFsw {
    fn fail(&mut self, code: i32, e: impl std::fmt::Display) -> i32 {
        self.error = CString::new(e.to_string().replace('\0', " ")).unwrap_or_default();
        code
    }

    fn bridge_error(&mut self, e: BridgeError) -> i32 {
        let code = match &e {
            BridgeError::Mismatch(_) | BridgeError::Intruder(_) => ERR_MISMATCH,
            BridgeError::NoPeer { .. }
            | BridgeError::PeerDied(_)
            | BridgeError::Stalled { .. }
            | BridgeError::Frozen { .. } => ERR_PEER,
            _ => ERR_TRANSPORT,
        };
        self.fail(code, e)
    }

    fn port(&mut self) -> Result<&mut IpcGncPort, i32> {
        match self.port.as_mut() {
            Some(p) => Ok(p),
            None => Err(ERR_STATE),
        }
    }
}

/// The stack of the SDK's own helper thread. Making the iceoryx2 node and its services
/// (in `open`, and the recorder's port in `handshake`) takes about 160 KiB of stack, more
/// than a flight framework's task may have (F´'s are 64 KiB): those calls run on a thread
/// of the SDK's, the caller's waiting, and hand the port back.
const HELPER_STACK: usize = 2 << 20;

/// A value handed between the caller's thread and the helper. The port holds iceoryx2's
/// single-threaded reference counts (`Rc`): moved whole from one thread to the other,
/// with the caller blocked while the helper runs, it is never used by two threads at once.
struct Handed<T>(T);

// SAFETY: see `Handed`: the value goes to the helper and comes back whole, every use of
// it ordered by the thread's spawn and join.
unsafe impl<T> Send for Handed<T> {}

/// `f` on the SDK's helper thread with [`HELPER_STACK`], the caller waiting; `None` if
/// the thread could not be made.
fn on_helper<T, F: FnOnce() -> T>(f: F) -> Option<T> {
    let job = Handed(f);
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .name("spacehil-fsw".into())
            .stack_size(HELPER_STACK)
            .spawn_scoped(s, move || {
                let job = job;
                Handed((job.0)())
            })
            .ok()?
            .join()
            .ok()
            .map(|h| h.0)
    })
}

/// Drops `port` on the SDK's helper thread; gives it back if there is none.
fn on_helper_owned(port: Handed<Box<IpcGncPort>>) -> Result<(), Box<IpcGncPort>> {
    let mut slot = Some(port);
    let dropped = on_helper(|| drop(slot.take()));
    match (dropped, slot) {
        (Some(()), _) | (None, None) => Ok(()),
        (None, Some(p)) => Err(p.0),
    }
}

/// Runs `f` on the handle, catching a panic.
fn with(h: *mut SpacehilFsw, f: impl FnOnce(&mut SpacehilFsw) -> i32) -> i32 {
    // SAFETY: a non-null handle comes from spacehil_fsw_open and is used by one thread at
    // a time (the header's contract).
    let Some(h) = (unsafe { h.as_mut() }) else {
        return ERR_ARGUMENT;
    };
    match catch_unwind(AssertUnwindSafe(|| f(h))) {
        Ok(code) => code,
        Err(_) => h.fail(ERR_INTERNAL, "internal error in the spacehil SDK (a panic)"),
    }
}

/// Sends `what` with `f` once the handshake is done.
fn send(
    h: *mut SpacehilFsw,
    what: &str,
    f: impl FnOnce(&mut IpcGncPort) -> Result<(), BridgeError>,
) -> i32 {
    with(h, |h| {
        let port = match h.port() {
            Ok(p) if p.hello().is_some() => p,
            _ => return h.fail(ERR_STATE, format!("{what} before the handshake")),
        };
        match f(port) {
            Ok(()) => OK,
            Err(e) => h.bridge_error(e),
        }
    })
}

fn timeout_of(timeout_ms: u32) -> Option<Duration> {
    (timeout_ms != DEFAULT_TIMEOUT).then(|| Duration::from_millis(timeout_ms as u64))
}

/// The SDK's version, `major << 16 | minor << 8 | patch`.
#[no_mangle]
pub extern "C" fn spacehil_fsw_version() -> u32 {
    VERSION
}

/// The SDK's version as text, e.g. "1.0.0".
#[no_mangle]
pub extern "C" fn spacehil_fsw_version_string() -> *const c_char {
    VERSION_TEXT.as_ptr()
}

/// The interface version this SDK speaks (`SPACEHIL_INTERFACE_VERSION` of its header).
#[no_mangle]
pub extern "C" fn spacehil_fsw_interface_version() -> u32 {
    spacehil_interface::INTERFACE_VERSION
}

/// The layout hash this SDK speaks (`SPACEHIL_LAYOUT_HASH` of its header).
#[no_mangle]
pub extern "C" fn spacehil_fsw_layout_hash() -> u64 {
    spacehil_interface::layout_hash()
}

/// Opens the run `run_id` (NULL: `SPACEHIL_RUN_ID`) as its flight software. Always
/// stores a handle in `*out` (close it with [`spacehil_fsw_close`]); returns OK or an
/// error whose text is [`spacehil_fsw_last_error`].
///
/// # Safety
/// `out` is a valid pointer; `run_id` is NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn spacehil_fsw_open(
    out: *mut *mut SpacehilFsw,
    run_id: *const c_char,
) -> i32 {
    if out.is_null() {
        return ERR_ARGUMENT;
    }
    let h = Box::into_raw(Box::new(SpacehilFsw {
        port: None,
        error: CString::default(),
    }));
    // SAFETY: `out` is valid (checked non-null; the caller's contract).
    unsafe { *out = h };
    let run_id = if run_id.is_null() {
        std::env::var("SPACEHIL_RUN_ID").ok()
    } else {
        // SAFETY: a NUL-terminated string (the caller's contract).
        unsafe { CStr::from_ptr(run_id) }
            .to_str()
            .ok()
            .map(String::from)
    };
    with(h, |h| {
        let Some(run_id) = run_id else {
            return h.fail(
                ERR_ARGUMENT,
                "no run id: pass one, or run under `spacehil run --gnc-cmd` (it sets SPACEHIL_RUN_ID)",
            );
        };
        let secret = match RunSecret::from_env() {
            Ok(s) => s,
            Err(e) => return h.fail(ERR_ARGUMENT, e),
        };
        let made =
            on_helper(|| IpcGncPort::new(&run_id, WaitPolicy::default(), secret).map(Box::new));
        match made {
            Some(Ok(p)) => {
                h.port = Some(p);
                OK
            }
            Some(Err(e)) => h.bridge_error(e),
            None => h.fail(ERR_INTERNAL, "the SDK could not start its helper thread"),
        }
    })
}

/// Waits for the plant's Hello (up to `timeout_ms`), checks it (interface version, layout,
/// run, the run's secret) and answers Ready. Fills `*hello` (may be NULL).
///
/// # Safety
/// `h` comes from [`spacehil_fsw_open`]; `hello` is NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn spacehil_fsw_handshake(
    h: *mut SpacehilFsw,
    hello: *mut Hello,
    timeout_ms: u32,
) -> i32 {
    with(h, |h| {
        let port = match h.port() {
            Ok(p) => p,
            Err(code) => return h.fail(code, "the run is not open (spacehil_fsw_open failed)"),
        };
        if port.hello().is_some() {
            return h.fail(ERR_STATE, "the handshake is done already");
        }
        let bound = timeout_of(timeout_ms).unwrap_or_else(startup);
        let done = on_helper(|| {
            let hello = port.handshake(bound, &mut |_| Ok(()))?;
            port.connect_now()?;
            Ok(hello)
        });
        let Some(done) = done else {
            return h.fail(ERR_INTERNAL, "the SDK could not start its helper thread");
        };
        match done {
            Ok(got) => {
                // SAFETY: NULL or valid (the caller's contract).
                if let Some(out) = unsafe { hello.as_mut() } {
                    *out = got;
                }
                OK
            }
            Err(e) => h.bridge_error(e),
        }
    })
}

/// Waits up to `timeout_ms` for the plant's next message: returns MEASUREMENT (filled into
/// `*m`), END (the run is over: `*e` says how; exit then), TIMEOUT (nothing yet, the plant
/// is alive; only with an explicit timeout), or an error (the plant died or stalled past
/// the protocol's bound). The last Measurement, tick == Hello.ticks, needs no command.
///
/// # Safety
/// `h` comes from [`spacehil_fsw_open`]; `m` and `e` are valid.
#[no_mangle]
pub unsafe extern "C" fn spacehil_fsw_next(
    h: *mut SpacehilFsw,
    m: *mut Measurement,
    e: *mut End,
    timeout_ms: u32,
) -> i32 {
    if m.is_null() || e.is_null() {
        return ERR_ARGUMENT;
    }
    with(h, |h| {
        let port = match h.port() {
            Ok(p) if p.hello().is_some() => p,
            _ => return h.fail(ERR_STATE, "next before the handshake"),
        };
        let explicit = timeout_of(timeout_ms);
        let got = match explicit {
            Some(wait) => port.next(Instant::now() + wait),
            None => port.next_within_bound(startup()).map(Some),
        };
        match got {
            Ok(Some(Next::Measurement(got))) => {
                // SAFETY: valid (checked non-null; the caller's contract).
                unsafe { *m = got };
                MEASUREMENT
            }
            Ok(Some(Next::End(got))) => {
                // SAFETY: as above.
                unsafe { *e = got };
                END
            }
            Ok(None) => TIMEOUT,
            Err(err) => h.bridge_error(err),
        }
    })
}

/// Sends the command for the last measurement (its header is stamped by the SDK; fill
/// `joint_effort[0..n]`, `base_force_b`, `base_torque_b`).
///
/// # Safety
/// `h` comes from [`spacehil_fsw_open`]; `cmd` is valid.
#[no_mangle]
pub unsafe extern "C" fn spacehil_fsw_send_command(
    h: *mut SpacehilFsw,
    cmd: *const Command,
) -> i32 {
    // SAFETY: NULL or valid (the caller's contract).
    let Some(cmd) = (unsafe { cmd.as_ref() }) else {
        return ERR_ARGUMENT;
    };
    send(h, "a command", |port| port.send_command(cmd))
}

/// Sends telemetry for the last measurement's tick (to the recorder too, when the run has
/// one); send it before that tick's command.
///
/// # Safety
/// `h` comes from [`spacehil_fsw_open`]; `t` is valid.
#[no_mangle]
pub unsafe extern "C" fn spacehil_fsw_send_telemetry(
    h: *mut SpacehilFsw,
    t: *const Telemetry,
) -> i32 {
    // SAFETY: NULL or valid (the caller's contract).
    let Some(t) = (unsafe { t.as_ref() }) else {
        return ERR_ARGUMENT;
    };
    send(h, "telemetry", |port| port.send_telemetry(t))
}

/// The last error's text ("" if none), valid until the next call on `h`.
///
/// # Safety
/// `h` is NULL or comes from [`spacehil_fsw_open`].
#[no_mangle]
pub unsafe extern "C" fn spacehil_fsw_last_error(h: *const SpacehilFsw) -> *const c_char {
    // SAFETY: NULL or a live handle (the caller's contract).
    match unsafe { h.as_ref() } {
        Some(h) => h.error.as_ptr(),
        None => c"no handle (spacehil_fsw_open was given a NULL out pointer)".as_ptr(),
    }
}

/// Closes the connection and frees the handle (NULL is ignored).
///
/// # Safety
/// `h` is NULL or comes from [`spacehil_fsw_open`], and is not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn spacehil_fsw_close(h: *mut SpacehilFsw) {
    if !h.is_null() {
        // SAFETY: from Box::into_raw in spacehil_fsw_open, closed once.
        let mut fsw = unsafe { Box::from_raw(h) };
        // Removing the node and its services takes a deep stack too: on the helper, when
        // it can be had (else here).
        let port = fsw.port.take();
        if let Some(p) = port {
            let handed = Handed(p);
            if let Err(back) = on_helper_owned(handed) {
                drop(back);
            }
        }
        drop(fsw);
    }
}

#[cfg(test)]
mod tests {
    /// The Python package's message module is the generated one, byte for byte.
    #[test]
    fn the_committed_python_messages_are_the_generated_ones() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/python/spacehil_fsw/messages.py"
        );
        let generated = spacehil_interface::py_module::generate();
        if std::env::var_os("SPACEHIL_BLESS").is_some() {
            std::fs::write(path, &generated).unwrap();
        }
        let committed = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            committed == generated,
            "fsw/python/spacehil_fsw/messages.py is not what the declarations generate; run \
             `SPACEHIL_BLESS=1 cargo test -p spacehil-fsw --lib` and commit it"
        );
    }
}
