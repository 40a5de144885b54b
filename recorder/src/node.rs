//! The recorder process: joins the handshake, receives every sample losslessly on the
//! `rec/*` topics (the plant's copies, and the flight software's telemetry), and writes
//! the log. Tick k is written once Truth k+1 (or End) has arrived: everything of tick k
//! was sent before it (the plant sends a tick's messages in order; the flight software
//! sends its telemetry before its command), so the file's order never depends on
//! scheduling. A dead or silent plant is noticed in bounded time; the log is then closed
//! with an End that says so.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use spacehil_bridge::auth::{seal, RunSecret};
use spacehil_bridge::ipc::{pid_alive, wait_until, Participant, Rx, WaitPolicy};
use spacehil_bridge::ports::check_hello_auth;
use spacehil_bridge::ports::RECORDER_BUFFER;
use spacehil_bridge::timing::TickTiming;
use spacehil_config::Scenario;
use spacehil_interface::check::{check_header, check_layout};
use spacehil_interface::{
    layout_hash, name_bytes, Command, End, EndReason, Event, Header, Hello, Kind, Measurement,
    Ready, Role, Telemetry, Truth, HELLO_RECORDER,
};

use crate::error::RecordError;
use crate::writer::{run_metadata, ConsoleStream, LogOptions, LogSummary, LogWriter};

/// How long the recorder sleeps between polls of its inputs.
const POLL: Duration = Duration::from_micros(500);

/// How the recorder runs.
#[derive(Clone, Debug)]
pub struct RecorderOptions {
    pub run_id: String,
    /// The run id written into the log (the IPC run id changes from run to run).
    pub log_run_id: String,
    /// The MCAP file (None: only the live view of `log.live`).
    pub out: Option<PathBuf>,
    pub log: LogOptions,
    /// Extra run metadata (launcher options).
    pub metadata: BTreeMap<String, String>,
    /// How long to wait for the plant's Hello.
    pub startup_timeout: Duration,
    /// Longest silence of a live plant before the log is closed.
    pub stall_timeout: Duration,
    /// The run's secret (see `spacehil_bridge::auth`), if it is authenticated.
    pub secret: Option<RunSecret>,
    /// Read the flight software's console from stdin (the launcher's copy: a line each,
    /// `O<TAB>text` for stdout, `E<TAB>text` for stderr) onto `/gnc/console`.
    pub console_stdin: bool,
}

/// The console lines waiting for the recorder's loop (more are dropped, and counted).
const CONSOLE_QUEUE: usize = 4096;

/// What the launcher passes on the recorder's stdin, a line each: the flight software's
/// console (`O<TAB>text` stdout, `E<TAB>text` stderr) and, when a participant failed, who
/// it was as the launcher saw it (`L<TAB>text`).
enum FromLauncher {
    Console(ConsoleStream, String),
    Verdict(String),
}

/// The launcher's lines, read on a thread, and its verdict once it came.
struct Launcher {
    rx: std::sync::mpsc::Receiver<FromLauncher>,
    verdict: Option<String>,
    /// Console lines read before the log existed (before the plant's Hello).
    early: Vec<(ConsoleStream, String)>,
}

impl Launcher {
    fn start() -> Launcher {
        use std::io::BufRead;
        let (tx, rx) = std::sync::mpsc::sync_channel(CONSOLE_QUEUE);
        std::thread::spawn(move || {
            let mut stdin = std::io::stdin().lock();
            let mut line = Vec::new();
            loop {
                line.clear();
                match stdin.read_until(b'\n', &mut line) {
                    Ok(0) | Err(_) => break,
                    Ok(_) => {}
                }
                let text = String::from_utf8_lossy(&line);
                let text = text.trim_end_matches(['\n', '\r']);
                let got = match text.split_once('\t') {
                    Some(("L", t)) => FromLauncher::Verdict(t.to_string()),
                    Some(("E", t)) => FromLauncher::Console(ConsoleStream::Stderr, t.to_string()),
                    Some((_, t)) => FromLauncher::Console(ConsoleStream::Stdout, t.to_string()),
                    None => FromLauncher::Console(ConsoleStream::Stdout, text.to_string()),
                };
                // A full queue (a recorder behind a chatty binary) drops a console line
                // here (the console's text file has it); the verdict always goes.
                let sent = match got {
                    v @ FromLauncher::Verdict(_) => tx.send(v).is_ok(),
                    c => !matches!(
                        tx.try_send(c),
                        Err(std::sync::mpsc::TrySendError::Disconnected(_))
                    ),
                };
                if !sent {
                    break;
                }
            }
        });
        Launcher {
            rx,
            verdict: None,
            early: Vec::new(),
        }
    }

    /// Before the log exists: keeps the console lines (up to the queue's size) and the
    /// verdict.
    fn look(&mut self) {
        while let Ok(l) = self.rx.try_recv() {
            match l {
                FromLauncher::Console(stream, text) if self.early.len() < CONSOLE_QUEUE => {
                    self.early.push((stream, text))
                }
                FromLauncher::Console(..) => {}
                FromLauncher::Verdict(v) => self.verdict = Some(v),
            }
        }
    }

    /// Logs the console lines that came; keeps the verdict.
    fn pump(&mut self, log: &mut LogWriter) -> Result<(), RecordError> {
        for (stream, text) in std::mem::take(&mut self.early) {
            log.push_console(stream, &text)?;
        }
        while let Ok(l) = self.rx.try_recv() {
            match l {
                FromLauncher::Console(stream, text) => log.push_console(stream, &text)?,
                FromLauncher::Verdict(v) => self.verdict = Some(v),
            }
        }
        Ok(())
    }

    /// The launcher's verdict, waiting for it at most `bound` (it follows a failure within
    /// a poll of the launcher's, 10 ms).
    fn verdict_within(&mut self, log: &mut LogWriter, bound: Duration) -> Option<String> {
        let until = Instant::now() + bound;
        loop {
            if self.pump(log).is_err() || self.verdict.is_some() || Instant::now() > until {
                return self.verdict.clone();
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// How long the recorder waits for the launcher's word on a failed run.
const VERDICT_WAIT: Duration = Duration::from_millis(500);

/// What the recorder did.
#[derive(Clone, Debug)]
pub struct Recorded {
    pub summary: LogSummary,
    /// Why the log ended early (the plant died or went silent), if it did.
    pub lost: Option<String>,
    pub bytes: u64,
}

struct Inputs {
    measurement: Rx<Measurement>,
    truth: Rx<Truth>,
    command: Rx<Command>,
    telemetry: Rx<Telemetry>,
    event: Rx<Event>,
    end: Rx<End>,
    /// Each tick's timing, when the plant sends it (realtime, or `--log-timing`).
    timing: Rx<TickTiming>,
}

impl Inputs {
    /// The recorder's lossless subscriptions to the `rec/*` topics.
    fn open(part: &Participant) -> Result<Inputs, RecordError> {
        let rec = |t: &str| format!("rec/{t}");
        Ok(Inputs {
            measurement: part.lossless_receiver(&rec("measurement"), RECORDER_BUFFER)?,
            truth: part.lossless_receiver(&rec("truth"), RECORDER_BUFFER)?,
            command: part.lossless_receiver(&rec("command"), RECORDER_BUFFER)?,
            telemetry: part.lossless_receiver(&rec("telemetry"), RECORDER_BUFFER)?,
            event: part.lossless_receiver(&rec("event"), RECORDER_BUFFER)?,
            end: part.lossless_receiver(&rec("end"), RECORDER_BUFFER)?,
            timing: part.lossless_receiver(&rec("timing"), RECORDER_BUFFER)?,
        })
    }

    fn connect(&self) -> Result<(), RecordError> {
        self.measurement.connect()?;
        self.truth.connect()?;
        self.command.connect()?;
        self.telemetry.connect()?;
        self.event.connect()?;
        self.timing.connect()?;
        Ok(self.end.connect()?)
    }

    /// Everything queued into `log`: how many messages came, and the End if it did.
    fn drain(
        &self,
        log: &mut LogWriter,
        top_truth: &mut Option<u64>,
    ) -> Result<(usize, Option<End>), RecordError> {
        let mut got = 0usize;
        // Truth first: whatever the plant sent before the newest Truth is queued by now.
        while let Some(t) = self.truth.try_recv()? {
            *top_truth = Some(t.header.tick);
            log.push_truth(t);
            got += 1;
        }
        let end = self.end.try_recv()?;
        if end.is_some() {
            while let Some(t) = self.truth.try_recv()? {
                log.push_truth(t);
            }
        }
        while let Some(m) = self.measurement.try_recv()? {
            log.push_measurement(m);
            got += 1;
        }
        while let Some(c) = self.command.try_recv()? {
            log.push_command(c);
            got += 1;
        }
        while let Some(t) = self.telemetry.try_recv()? {
            log.push_telemetry(t);
            got += 1;
        }
        while let Some(e) = self.event.try_recv()? {
            log.push_event(e);
            got += 1;
        }
        while let Some(t) = self.timing.try_recv()? {
            log.push_timing(t);
            got += 1;
        }
        Ok((got, end))
    }
}

/// The plant's Hello, checked (same interface, same run, the run's secret, a recorder
/// expected).
/// A launcher that ends the run before the Hello (it was interrupted, a participant died)
/// says so: the recorder then leaves at once.
fn await_hello(
    hello_rx: &Rx<Hello>,
    opts: &RecorderOptions,
    mut launcher: Option<&mut Launcher>,
) -> Result<Hello, RecordError> {
    let policy = WaitPolicy {
        spin: Duration::ZERO,
        stall_timeout: opts.stall_timeout,
    };
    let deadline = Instant::now() + opts.startup_timeout;
    let hello = loop {
        let slice = (Instant::now() + Duration::from_millis(50)).min(deadline);
        if let Some(h) = wait_until(hello_rx, &policy, slice, None, || hello_rx.try_recv())? {
            break h;
        }
        if let Some(l) = launcher.as_deref_mut() {
            l.look();
            if let Some(v) = &l.verdict {
                return Err(RecordError::Incomplete(format!(
                    "the launcher ended the run before the plant's Hello: {v}"
                )));
            }
        }
        if Instant::now() >= deadline {
            return Err(RecordError::NoPlant {
                run_id: opts.run_id.clone(),
                waited_ms: opts.startup_timeout.as_millis() as u64,
            });
        }
    };
    check_header(&hello.header, Kind::Hello, &opts.run_id)
        .map_err(|r| RecordError::Hello(r.to_string()))?;
    check_layout(hello.layout_hash).map_err(|r| RecordError::Hello(r.to_string()))?;
    check_hello_auth(opts.secret.as_ref(), &hello)?;
    if hello.flags & HELLO_RECORDER == 0 {
        return Err(RecordError::Hello(
            "the plant does not expect a recorder (start it with --require-recorder)".into(),
        ));
    }
    Ok(hello)
}

/// Records one run into `opts.out` and/or its live view.
pub fn run_recorder(scenario: &Scenario, opts: &RecorderOptions) -> Result<Recorded, RecordError> {
    let part = Participant::new("recorder", &opts.run_id)?;
    let hello_rx: Rx<Hello> = part.receiver("hello", 1, 1)?;
    let ready_tx = part.sender::<Ready>("ready", 16, 0)?;
    let inputs = Inputs::open(&part)?;
    let mut launcher = opts.console_stdin.then(Launcher::start);
    let hello = await_hello(&hello_rx, opts, launcher.as_mut())?;
    let metadata = run_metadata(&hello, scenario, &opts.log_run_id, &opts.metadata);
    let log = LogWriter::create(
        opts.out.as_deref(),
        scenario,
        &hello,
        &metadata,
        opts.log.clone(),
    )?;
    if let (Some(port), Some(addr)) = (log.live_port(), &opts.log.live) {
        eprintln!("recorder: live view on ws://{}:{port}", addr.host);
    }
    inputs.connect()?;
    let mut ready = Ready {
        header: Header::new(Kind::Ready, &opts.run_id, hello.header.n as usize, 0, 0),
        layout_hash: layout_hash(),
        role: Role::Recorder as u32,
        pid: std::process::id(),
        auth: 0,
    };
    seal(opts.secret.as_ref(), &mut ready);
    ready_tx.send(&ready)?;
    record(&inputs, log, &hello, opts, launcher)
}

/// The log closed with `end` (`lost`: why the recorder closed it itself).
fn close(
    log: LogWriter,
    end: &End,
    lost: Option<String>,
    opts: &RecorderOptions,
) -> Result<Recorded, RecordError> {
    let summary = log.finish(end)?;
    Ok(Recorded {
        summary,
        lost,
        bytes: opts.out.as_deref().map_or(0, file_len),
    })
}

/// Writes ticks as they complete until End, or until the plant dies or goes silent.
fn record(
    inputs: &Inputs,
    mut log: LogWriter,
    hello: &Hello,
    opts: &RecorderOptions,
    mut launcher: Option<Launcher>,
) -> Result<Recorded, RecordError> {
    let mut last_heard = Instant::now();
    let mut top_truth: Option<u64> = None;
    loop {
        let (got, end) = inputs.drain(&mut log, &mut top_truth)?;
        if let Some(end) = end {
            // The plant names whom it lost; the launcher knows how it went (a signal).
            if end.reason != EndReason::Completed as u32 {
                if let Some(v) = launcher
                    .as_mut()
                    .and_then(|l| l.verdict_within(&mut log, VERDICT_WAIT))
                {
                    log.launcher_verdict(v);
                }
            }
            return close(log, &end, None, opts);
        }
        if let Some(k) = top_truth {
            log.release_below(k)?;
        }
        // After the ticks written: a line is logged at the last tick before it was read.
        if let Some(l) = launcher.as_mut() {
            l.pump(&mut log)?;
        }
        if got > 0 {
            last_heard = Instant::now();
            if got < RECORDER_BUFFER {
                std::thread::sleep(POLL);
            }
            continue;
        }
        let lost = if !pid_alive(hello.pid) {
            Some(format!(
                "the plant (pid {}) died after tick {}",
                hello.pid,
                log.last_tick()
            ))
        } else if last_heard.elapsed() > silence_bound(top_truth, opts) {
            Some(format!(
                "the plant (pid {}) sent nothing for {} ms after tick {}",
                hello.pid,
                silence_bound(top_truth, opts).as_millis(),
                log.last_tick()
            ))
        } else {
            None
        };
        if let Some(why) = lost {
            // One last look: it may have sent its End just before going.
            if let Some(end) = inputs.end.try_recv()? {
                return close(log, &end, None, opts);
            }
            // A plant the launcher stopped because another participant failed: that one
            // is to blame, as the launcher says.
            let verdict = launcher
                .as_mut()
                .and_then(|l| l.verdict_within(&mut log, VERDICT_WAIT));
            let why = match verdict {
                Some(v) => {
                    log.launcher_verdict(v.clone());
                    format!("the launcher ended the run: {v}")
                }
                None => why,
            };
            let tick = top_truth.unwrap_or(0);
            let end = End {
                header: Header::new(Kind::End, "", hello.header.n as usize, tick, 0),
                reason: EndReason::PeerLost as u32,
                _pad: 0,
                text: name_bytes(&format!("recorder: {why}; the log ends there")),
            };
            return close(log, &end, Some(why), opts);
        }
        // Keep up with late publishers (the flight software's telemetry), then poll again
        // in a while: the senders do not wake the recorder (that would cost the plant a
        // syscall per tick); the buffers hold far more than one poll period of ticks.
        inputs.telemetry.connect()?;
        std::thread::sleep(POLL);
    }
}

/// How long a live plant may send nothing: until its first tick, as long as it waits for
/// the other participants to join (a flight software may start seconds after it); then
/// the stall bound.
fn silence_bound(top_truth: Option<u64>, opts: &RecorderOptions) -> Duration {
    match top_truth {
        None => opts.startup_timeout.max(opts.stall_timeout),
        Some(_) => opts.stall_timeout,
    }
}

fn file_len(p: &std::path::Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}
