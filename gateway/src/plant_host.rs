//! The bench side: the flight software of the run as far as the plant can tell (it answers
//! the handshake and sends the commands, from this process), relaying to the flight host.
//! One thread carries the plant's Hello, Measurements and End out; another carries Ready,
//! Telemetry and Commands in, so that neither direction waits on the other.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use spacehil_bridge::auth::{seal, verify};
use spacehil_bridge::ipc::{wait_until, Participant, Rx, Tx};
use spacehil_bridge::ports::{
    check_hello_auth, end_text, CMD_BUFFER, RECORDER_BUFFER, TICK_BUFFER,
};
use spacehil_bridge::{BridgeError, Peer};
use spacehil_interface::check::check_header;
use spacehil_interface::{
    Command, End, EndReason, Hello, Kind, Measurement, Ready, Telemetry, HELLO_RECORDER,
};

use crate::frame::Frame;
use crate::link::{self, LinkRx, LinkTx, Side};
use crate::{FirstError, Options, RoundTrips};

/// How often Hello is sent over the link until the flight host answers.
const HELLO_EVERY: Duration = Duration::from_millis(200);
/// How long the bench waits after End for the flight host to say its flight software is done.
const DONE_WAIT: Duration = Duration::from_secs(2);
/// The slice of every wait between looks at the other thread.
const SLICE: Duration = Duration::from_millis(20);

/// What the two threads share.
struct Shared {
    /// The flight software on the flight host answered the handshake.
    joined: AtomicBool,
    hello_flags: AtomicU32,
    /// The first fatal error of either thread.
    failed: FirstError,
    /// The flight host's word after End.
    done: Mutex<Option<String>>,
    /// The main thread is finished: the link thread stops.
    finished: AtomicBool,
    epoch: Instant,
    /// When Measurement k went out (ns since `epoch`), at k % 64.
    sent_ns: [AtomicU64; 64],
    round_trips: Mutex<RoundTrips>,
}

/// Runs the bench side until the run ends; `Ok(())` when it completed.
pub fn run(o: &Options) -> Result<(), String> {
    let (tx, rx) = link::open(
        Side::Bench,
        &o.endpoint,
        &o.run_id,
        o.secret.clone(),
        o.link_timeout,
    )?;
    eprintln!(
        "spacehil-gateway: bench side of run {} listening on {}",
        o.run_id, o.endpoint
    );
    let shared = Arc::new(Shared {
        joined: AtomicBool::new(false),
        hello_flags: AtomicU32::new(0),
        failed: FirstError::default(),
        done: Mutex::new(None),
        finished: AtomicBool::new(false),
        epoch: Instant::now(),
        sent_ns: std::array::from_fn(|_| AtomicU64::new(0)),
        round_trips: Mutex::new(RoundTrips::default()),
    });
    let inbound = {
        let (shared, o) = (shared.clone(), o.clone());
        std::thread::Builder::new()
            .name("link-to-plant".into())
            .spawn(move || {
                if let Err(e) = link_to_plant(rx, &shared, &o) {
                    shared.failed.set(e.clone());
                    crate::exit_if_stuck(&shared.finished, &e);
                }
            })
            .map_err(|e| format!("cannot start a thread: {e}"))?
    };
    let out = plant_to_link(&tx, &shared, o);
    shared.finished.store(true, Ordering::Release);
    let _ = inbound.join();
    shared
        .round_trips
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .report(&o.endpoint);
    out
}

/// The main thread: the plant's messages out over the link.
fn plant_to_link(tx: &LinkTx, shared: &Shared, o: &Options) -> Result<(), String> {
    let part = Participant::new("gnc", &o.run_id).map_err(|e| e.to_string())?;
    let hello_rx: Rx<Hello> = part.receiver("hello", 1, 1).map_err(|e| e.to_string())?;
    let measurement: Rx<Measurement> = part
        .receiver("measurement", TICK_BUFFER, 0)
        .map_err(|e| e.to_string())?;
    let end: Rx<End> = part.receiver("end", 1, 1).map_err(|e| e.to_string())?;
    let hello = wait_until(
        &hello_rx,
        &o.policy,
        Instant::now() + o.startup,
        None,
        || hello_rx.try_recv(),
    )
    .map_err(|e| e.to_string())?
    .ok_or_else(|| {
        format!(
            "no plant on this bench sent Hello within {} ms",
            o.startup.as_millis()
        )
    })?;
    check_header(&hello.header, Kind::Hello, &o.run_id)
        .map_err(|e| format!("the plant's Hello: {e}"))?;
    check_hello_auth(o.secret.as_ref(), &hello).map_err(|e| e.to_string())?;
    shared.hello_flags.store(hello.flags, Ordering::Release);
    let mut plant = Peer {
        role: "plant",
        pid: hello.pid,
        last_tick: 0,
    };
    // The handshake: Hello over the link until the flight software there answered.
    // A little after the link thread's own bound, whose message says more (frames refused).
    let give_up = Instant::now() + o.startup + Duration::from_millis(250);
    let mut last_hello: Option<Instant> = None;
    while !shared.joined.load(Ordering::Acquire) {
        if let Some(why) = shared.failed.get() {
            return Err(why);
        }
        if Instant::now() > give_up {
            return Err(format!(
                "no flight host answered within {} ms on {}: start `spacehil gateway --connect \
                 tcp/THIS_HOST:PORT --run-id {}` there (or `spacehil gnc ... --connect`)",
                o.startup.as_millis(),
                o.endpoint,
                o.run_id
            ));
        }
        if last_hello.is_none_or(|t| t.elapsed() >= HELLO_EVERY) {
            tx.send(&Frame::Hello(hello))?;
            last_hello = Some(Instant::now());
        }
        // The plant may give up first (its own startup timeout): pass its End on.
        let got = wait_until(
            &end,
            &o.policy,
            Instant::now() + SLICE,
            Some(&plant),
            || end.try_recv(),
        )
        .map_err(|e| plant_lost(tx, e))?;
        if let Some(e) = got {
            return finish(tx, shared, &e);
        }
    }
    loop {
        if let Some(why) = shared.failed.get() {
            return Err(why);
        }
        let got = wait_until(
            &measurement,
            &o.policy,
            Instant::now() + SLICE,
            Some(&plant),
            || {
                if let Some(e) = end.try_recv()? {
                    return Ok(Some(Frame::End(e)));
                }
                Ok(measurement.try_recv()?.map(Frame::Measurement))
            },
        )
        .map_err(|e| plant_lost(tx, e))?;
        match got {
            Some(Frame::Measurement(m)) => {
                plant.last_tick = m.header.tick;
                let at = shared.epoch.elapsed().as_nanos() as u64;
                shared.sent_ns[(m.header.tick % 64) as usize].store(at, Ordering::Release);
                tx.send(&Frame::Measurement(m))?;
            }
            Some(Frame::End(e)) => return finish(tx, shared, &e),
            _ => {}
        }
    }
}

/// The plant is gone: says so over the link, and why here.
fn plant_lost(tx: &LinkTx, e: BridgeError) -> String {
    let why = format!("on the bench: {e}");
    let _ = tx.send(&Frame::Lost(why.clone()));
    why
}

/// Passes End on, waits (bounded) for the flight host's word, and ends as End says.
fn finish(tx: &LinkTx, shared: &Shared, e: &End) -> Result<(), String> {
    tx.send(&Frame::End(*e))?;
    let deadline = Instant::now() + DONE_WAIT;
    let mut done = None;
    while Instant::now() < deadline && done.is_none() {
        done = shared
            .done
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        if done.is_none() && shared.failed.get().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let remote = match (done, shared.failed.get()) {
        (Some(d), _) => d,
        (None, Some(f)) => f,
        (None, None) => format!(
            "the flight host did not confirm End within {} ms",
            DONE_WAIT.as_millis()
        ),
    };
    eprintln!("spacehil-gateway: flight host: {remote}");
    if e.reason == EndReason::Completed as u32 {
        Ok(())
    } else {
        Err(format!("the plant ended the run: {}", end_text(e)))
    }
}

/// The second thread: the flight host's frames in, onto the bench's topics.
fn link_to_plant(mut rx: LinkRx, shared: &Shared, o: &Options) -> Result<(), String> {
    let part = Participant::new("gnclink", &o.run_id).map_err(|e| e.to_string())?;
    let ready: Tx<Ready> = part
        .sender("ready", CMD_BUFFER, 0)
        .map_err(|e| e.to_string())?;
    let command: Tx<Command> = part
        .sender("command", CMD_BUFFER, 0)
        .map_err(|e| e.to_string())?;
    let telemetry: Tx<Telemetry> = part
        .sender("telemetry", TICK_BUFFER, 0)
        .map_err(|e| e.to_string())?
        .quiet();
    let mut rec_telemetry: Option<Tx<Telemetry>> = None;
    let mut rec_connected = false;
    let startup = Instant::now() + o.startup;
    while !shared.finished.load(Ordering::Acquire) {
        let frame = match rx.recv(Instant::now() + SLICE)? {
            Some(f) => f,
            None => {
                if !rx.heard() && Instant::now() > startup {
                    return Err(format!(
                        "nothing heard from the flight host within {} ms on {}{}",
                        o.startup.as_millis(),
                        o.endpoint,
                        rx.refused().map(|r| format!(": {r}")).unwrap_or_default()
                    ));
                }
                continue;
            }
        };
        match frame {
            Frame::Ready(mut r) if !shared.joined.load(Ordering::Acquire) => {
                // The plant watches this process: it answers with this pid, sealed again
                // (only if the flight software's seal held, else the plant refuses it).
                let remote_gnc = r.pid;
                let sealed = verify(o.secret.as_ref(), &r);
                r.pid = std::process::id();
                if sealed {
                    seal(o.secret.as_ref(), &mut r);
                }
                if shared.hello_flags.load(Ordering::Acquire) & HELLO_RECORDER != 0 {
                    rec_telemetry = Some(
                        part.lossless_sender(
                            "rec/telemetry",
                            RECORDER_BUFFER,
                            o.policy.stall_timeout,
                        )
                        .map_err(|e| e.to_string())?
                        .quiet(),
                    );
                }
                ready.send(&r).map_err(|e| e.to_string())?;
                eprintln!(
                    "spacehil-gateway: the flight software (pid {remote_gnc} on the flight host) joined"
                );
                shared.joined.store(true, Ordering::Release);
            }
            Frame::Telemetry(t) => {
                if let Some(rt) = &rec_telemetry {
                    if !rec_connected {
                        rt.connect().map_err(|e| e.to_string())?;
                        rec_connected = true;
                    }
                    rt.send(&t).map_err(|e| e.to_string())?;
                }
                telemetry.send(&t).map_err(|e| e.to_string())?;
            }
            Frame::Command(c) => {
                let sent = shared.sent_ns[(c.header.tick % 64) as usize].load(Ordering::Acquire);
                let now = shared.epoch.elapsed().as_nanos() as u64;
                command.send(&c).map_err(|e| e.to_string())?;
                if sent > 0 && now > sent {
                    shared
                        .round_trips
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .add(now - sent);
                }
            }
            Frame::Lost(why) => return Err(format!("on the flight host: {why}")),
            Frame::Done(word) => {
                *shared.done.lock().unwrap_or_else(|e| e.into_inner()) = Some(word);
            }
            other => {
                return Err(format!(
                    "an unexpected {} from the flight host{}",
                    other.name(),
                    if matches!(other, Frame::Ready(_)) {
                        " after the handshake: a second flight host on this run"
                    } else {
                        ""
                    }
                ))
            }
        }
    }
    Ok(())
}
