//! The flight-host side: the plant of the run as far as the local flight software can tell
//! (it publishes Hello, the Measurements and End, from this process), relaying the bench's
//! plant. One thread carries the bench's frames onto the local topics; another carries the
//! flight software's Ready, Telemetry and Commands out, watching that it lives.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use spacehil_bridge::auth::seal;
use spacehil_bridge::ipc::{pid_alive, silent_peer, wait_until, Participant, Rx, Tx};
use spacehil_bridge::liveness::Progress;
use spacehil_bridge::ports::{check_hello_auth, CMD_BUFFER, RECORDER_BUFFER, TICK_BUFFER};
use spacehil_bridge::Peer;
use spacehil_interface::check::check_header;
use spacehil_interface::{
    name_bytes, Command, End, EndReason, Header, Hello, Kind, Measurement, Ready, Role, Telemetry,
    HELLO_AUTHENTICATED, HELLO_RECORDER,
};

use crate::frame::Frame;
use crate::link::{self, LinkRx, LinkTx, Side};
use crate::{FirstError, Options};

/// How often Hello is published locally until the flight software answers.
const HELLO_EVERY: Duration = Duration::from_millis(100);
/// How long the local flight software has to exit after End.
const EXIT_WAIT: Duration = Duration::from_secs(1);
const SLICE: Duration = Duration::from_millis(20);

struct Shared {
    joined: AtomicBool,
    gnc_pid: AtomicU32,
    hello_flags: AtomicU32,
    realtime: AtomicBool,
    /// Tick + 1 of the last Measurement published (0: none yet), and of the last Command
    /// sent on; the flight software owes a command while the first is ahead.
    measured: AtomicU64,
    answered: AtomicU64,
    /// Ticks in the run (the final Measurement needs no command).
    ticks: AtomicU64,
    failed: FirstError,
    finished: AtomicBool,
}

/// Runs the flight side until the run ends; `Ok(())` when it completed.
pub fn run(o: &Options) -> Result<(), String> {
    let (tx, rx) = link::open(
        Side::Flight,
        &o.endpoint,
        &o.run_id,
        o.secret.clone(),
        o.link_timeout,
    )?;
    eprintln!(
        "spacehil-gateway: flight side of run {} connecting to {}",
        o.run_id, o.endpoint
    );
    let shared = Arc::new(Shared {
        joined: AtomicBool::new(false),
        gnc_pid: AtomicU32::new(0),
        hello_flags: AtomicU32::new(0),
        realtime: AtomicBool::new(false),
        measured: AtomicU64::new(0),
        answered: AtomicU64::new(0),
        ticks: AtomicU64::new(u64::MAX),
        failed: FirstError::default(),
        finished: AtomicBool::new(false),
    });
    let (ports_made, ports) = mpsc::channel::<Result<(), String>>();
    let outbound = {
        let (shared, o, tx) = (shared.clone(), o.clone(), tx.clone());
        std::thread::Builder::new()
            .name("gnc-to-link".into())
            .spawn(move || {
                if let Err(e) = gnc_to_link(&tx, &shared, &o, &ports_made) {
                    let _ = ports_made.send(Err(e.clone()));
                    shared.failed.set(e.clone());
                    crate::exit_if_stuck(&shared.finished, &e);
                }
            })
            .map_err(|e| format!("cannot start a thread: {e}"))?
    };
    // Its receivers exist before the first Hello: nothing the flight software sends is missed.
    let out = match ports.recv_timeout(Duration::from_secs(10)) {
        Ok(Ok(())) => link_to_gnc(rx, &tx, &shared, o),
        Ok(Err(e)) => Err(e),
        Err(_) => Err("the flight software's ports were not made within 10 s".into()),
    };
    shared.finished.store(true, Ordering::Release);
    let _ = outbound.join();
    out
}

fn end_msg(run_id: &str, hello: Option<&Hello>, tick: u64, reason: EndReason, text: &str) -> End {
    let n = hello.map_or(0, |h| h.header.n as usize);
    let t_ns = hello.map_or(0, |h| (tick * h.control_period_ns) as i64);
    End {
        header: Header::new(Kind::End, run_id, n, tick, t_ns),
        reason: reason as u32,
        _pad: 0,
        text: name_bytes(text),
    }
}

/// The main thread: the bench's frames onto the local topics.
fn link_to_gnc(mut rx: LinkRx, tx: &LinkTx, shared: &Shared, o: &Options) -> Result<(), String> {
    let part = Participant::new("plant", &o.run_id).map_err(|e| e.to_string())?;
    let hello_tx: Tx<Hello> = part.sender("hello", 1, 1).map_err(|e| e.to_string())?;
    let measurement: Tx<Measurement> = part
        .sender("measurement", TICK_BUFFER, 0)
        .map_err(|e| e.to_string())?;
    let end_tx: Tx<End> = part.sender("end", 1, 1).map_err(|e| e.to_string())?;
    let mut hello: Option<Hello> = None;
    let mut last_hello = Instant::now();
    let mut tick = 0;
    let startup = Instant::now() + o.startup;
    // Ends the local flight software's run with `reason` and `text`, once it has read End.
    let end_local = |hello: Option<&Hello>, tick: u64, reason: EndReason, text: &str| {
        let e = end_msg(&o.run_id, hello, tick, reason, text);
        let _ = end_tx.send(&e);
        linger(shared)
    };
    loop {
        if let Some(why) = shared.failed.get() {
            end_local(hello.as_ref(), tick, EndReason::PeerLost, &why);
            return Err(why);
        }
        let frame = match rx.recv(Instant::now() + SLICE) {
            Ok(f) => f,
            Err(why) => {
                end_local(hello.as_ref(), tick, EndReason::PeerLost, &why);
                return Err(why);
            }
        };
        match frame {
            None => {
                if hello.is_none() && Instant::now() > startup {
                    return Err(format!(
                        "no Hello from the bench within {} ms on {}: is `spacehil run ... \
                         --remote-gnc` running there, with run id {}?{}",
                        o.startup.as_millis(),
                        o.endpoint,
                        o.run_id,
                        rx.refused().map(|r| format!(" ({r})")).unwrap_or_default()
                    ));
                }
                if let Some(h) = &hello {
                    if !shared.joined.load(Ordering::Acquire) && last_hello.elapsed() >= HELLO_EVERY
                    {
                        hello_tx.send(h).map_err(|e| e.to_string())?;
                        last_hello = Instant::now();
                    }
                }
            }
            Some(Frame::Hello(mut h)) if hello.is_none() => {
                let checked = check_header(&h.header, Kind::Hello, &o.run_id)
                    .map_err(|e| format!("the bench's Hello: {e}"))
                    .and_then(|_| {
                        check_hello_auth(o.secret.as_ref(), &h).map_err(|e| e.to_string())
                    });
                if let Err(why) = checked {
                    let _ = tx.send(&Frame::Lost(format!("refused the bench's Hello: {why}")));
                    return Err(why);
                }
                // The flight software watches this process: Hello names it, sealed again.
                h.pid = std::process::id();
                if h.flags & HELLO_AUTHENTICATED != 0 {
                    seal(o.secret.as_ref(), &mut h);
                }
                shared.hello_flags.store(h.flags, Ordering::Release);
                shared.realtime.store(h.realtime != 0, Ordering::Release);
                shared.ticks.store(h.ticks, Ordering::Release);
                hello_tx.send(&h).map_err(|e| e.to_string())?;
                last_hello = Instant::now();
                hello = Some(h);
            }
            Some(Frame::Hello(_)) => {}
            Some(Frame::Measurement(m)) => {
                tick = m.header.tick;
                shared.measured.store(tick + 1, Ordering::Release);
                measurement.send(&m).map_err(|e| e.to_string())?;
            }
            Some(Frame::End(e)) => {
                end_tx.send(&e).map_err(|e| e.to_string())?;
                let word = linger(shared);
                let _ = tx.send(&Frame::Done(word));
                if e.reason == EndReason::Completed as u32 {
                    return Ok(());
                }
                return Err(format!(
                    "the bench ended the run: {}",
                    spacehil_bridge::ports::end_text(&e)
                ));
            }
            Some(Frame::Lost(why)) => {
                let why = format!("the bench: {why}");
                end_local(hello.as_ref(), tick, EndReason::PeerLost, &why);
                return Err(why);
            }
            Some(other) => {
                let why = format!("an unexpected {} from the bench", other.name());
                let _ = tx.send(&Frame::Lost(why.clone()));
                return Err(why);
            }
        }
    }
}

/// Waits (bounded) for the local flight software to exit after End; says how it went.
fn linger(shared: &Shared) -> String {
    let pid = shared.gnc_pid.load(Ordering::Acquire);
    if pid == 0 {
        return "no flight software had joined".into();
    }
    let deadline = Instant::now() + EXIT_WAIT;
    while pid_alive(pid) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
    if pid_alive(pid) {
        format!(
            "the flight software (pid {pid}) was still running {} ms after End",
            EXIT_WAIT.as_millis()
        )
    } else {
        format!("the flight software (pid {pid}) exited after End")
    }
}

/// The second thread: the local flight software's messages out over the link.
fn gnc_to_link(
    tx: &LinkTx,
    shared: &Shared,
    o: &Options,
    ports_made: &mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let part = Participant::new("plantlink", &o.run_id).map_err(|e| e.to_string())?;
    let ready: Rx<Ready> = part
        .receiver("ready", CMD_BUFFER, 0)
        .map_err(|e| e.to_string())?;
    let command: Rx<Command> = part
        .receiver("command", CMD_BUFFER, 0)
        .map_err(|e| e.to_string())?;
    let telemetry: Rx<Telemetry> = part
        .receiver("telemetry", TICK_BUFFER, 0)
        .map_err(|e| e.to_string())?;
    let rec_telemetry: Rx<Telemetry> = part
        .lossless_receiver("rec/telemetry", RECORDER_BUFFER)
        .map_err(|e| e.to_string())?;
    let _ = ports_made.send(Ok(()));
    let mut gnc = loop {
        if shared.finished.load(Ordering::Acquire) {
            return Ok(());
        }
        let got = wait_until(&ready, &o.policy, Instant::now() + SLICE, None, || {
            ready.try_recv()
        })
        .map_err(|e| e.to_string())?;
        let Some(r) = got else { continue };
        if Role::from_u32(r.role) != Some(Role::Gnc) {
            continue;
        }
        // The bench's plant checks the rest (version, layout, secret) and names a mismatch.
        check_header(&r.header, Kind::Ready, &o.run_id)
            .map_err(|e| format!("the flight software's Ready: {e}"))?;
        shared.gnc_pid.store(r.pid, Ordering::Release);
        // Its lossless telemetry sender exists by now (it is made before Ready).
        rec_telemetry.connect().map_err(|e| e.to_string())?;
        tx.send(&Frame::Ready(r))?;
        shared.joined.store(true, Ordering::Release);
        break Peer {
            role: "gnc",
            pid: r.pid,
            last_tick: 0,
        };
    };
    let recorder = shared.hello_flags.load(Ordering::Acquire) & HELLO_RECORDER != 0;
    let mut origin: Option<u128> = None;
    let mut owed: Option<Owed> = None;
    let mut progress: Option<Progress> = None;
    while !shared.finished.load(Ordering::Acquire) {
        let got = wait_until(
            &command,
            &o.policy,
            Instant::now() + SLICE,
            Some(&gnc),
            || command.try_recv_from(),
        );
        let got = match got {
            Ok(g) => g,
            Err(e) => {
                let why = e.to_string();
                let _ = tx.send(&Frame::Lost(why.clone()));
                return Err(why);
            }
        };
        let Some((c, from)) = got else {
            if let Some(why) = stalled(shared, &gnc, o, &mut owed, &mut progress) {
                let _ = tx.send(&Frame::Lost(why.clone()));
                return Err(why);
            }
            continue;
        };
        if origin != Some(from) {
            let pid = command
                .publishers()
                .into_iter()
                .find(|(id, _)| *id == from)
                .map(|(_, pid)| pid);
            if origin.is_some() || pid != Some(gnc.pid) {
                let why = format!(
                    "intruder: a command from {}, not from the flight software that joined \
                     (pid {})",
                    pid.map(|p| format!("process {p}"))
                        .unwrap_or_else(|| "a publisher that is gone".into()),
                    gnc.pid
                );
                let _ = tx.send(&Frame::Lost(why.clone()));
                return Err(why);
            }
            origin = Some(from);
        }
        // Telemetry of a tick is sent before its command: it goes first.
        let source = if recorder { &rec_telemetry } else { &telemetry };
        while let Some(t) = source.try_recv().map_err(|e| e.to_string())? {
            tx.send(&Frame::Telemetry(t))?;
        }
        tx.send(&Frame::Command(c))?;
        gnc.last_tick = c.header.tick;
        shared
            .answered
            .fetch_max(c.header.tick + 1, Ordering::AcqRel);
        owed = None;
    }
    Ok(())
}

/// A command the flight software owes: for which tick, since when, and when to look at
/// it next.
struct Owed {
    measured: u64,
    since: Instant,
    next_look: Instant,
}

/// Why the flight software counts as stalled, if it does: in lockstep, a command owed for
/// longer than the peer timeout by a process that is not at work (see [`Progress`]), looked
/// at once per timeout. Realtime runs leave lateness to the bench's plant (deadline misses).
fn stalled(
    shared: &Shared,
    gnc: &Peer,
    o: &Options,
    owed: &mut Option<Owed>,
    progress: &mut Option<Progress>,
) -> Option<String> {
    let measured = shared.measured.load(Ordering::Acquire);
    let ticks = shared.ticks.load(Ordering::Acquire);
    let owes = measured > shared.answered.load(Ordering::Acquire) && measured <= ticks;
    if !owes || shared.realtime.load(Ordering::Acquire) {
        *owed = None;
        return None;
    }
    let bound = o.policy.stall_timeout;
    let now = Instant::now();
    let o = match owed {
        Some(o) if o.measured == measured => o,
        _ => {
            *progress = None;
            owed.insert(Owed {
                measured,
                since: now,
                next_look: now + bound,
            })
        }
    };
    if now < o.next_look {
        return None;
    }
    let silent = o.since.elapsed();
    if progress
        .get_or_insert_with(|| Progress::new(gnc.pid))
        .bear_with(silent, bound)
    {
        o.next_look = now + bound;
        return None;
    }
    Some(silent_peer(gnc, silent).to_string())
}
