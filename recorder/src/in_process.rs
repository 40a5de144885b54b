//! Recording an in-process run: [`TeePort`] wraps the in-process port and hands a copy of
//! every message to a recorder thread through a bounded, preallocated channel (a full
//! channel blocks the run, as a full iceoryx2 buffer does); the thread does the MCAP work
//! and, when asked, keeps the messages (for the Python API's arrays). The log is the same,
//! byte for byte, as that of the run in separate processes.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use spacehil_bridge::error::Peer;
use spacehil_bridge::ports::{InProcessPort, PlantPort};
use spacehil_bridge::BridgeError;
use spacehil_config::Scenario;
use spacehil_interface::Controller;
use spacehil_interface::{Command, End, Event, Hello, Measurement, Telemetry, Truth};

use crate::error::RecordError;
use crate::writer::{run_metadata, LogOptions, LogSummary, LogWriter};

/// One message on its way to the recorder thread.
#[allow(clippy::large_enum_variant)] // fixed-size slots: no allocation per message
#[derive(Clone, Copy)]
enum Item {
    Hello(Hello),
    Measurement(Measurement),
    Truth(Truth),
    Command(Command),
    Telemetry(Telemetry),
    Event(Event),
    End(End),
}

/// Messages in flight between the run and the recorder thread.
const CHANNEL: usize = 1024;

/// The in-process port, teeing every message to a recorder thread.
pub struct TeePort<C: Controller> {
    pub inner: InProcessPort<C>,
    tx: SyncSender<Item>,
}

/// Every message of a run, in the order the plant sent them.
#[derive(Clone, Debug, Default)]
pub struct Kept {
    pub hello: Option<Hello>,
    pub measurements: Vec<Measurement>,
    pub truths: Vec<Truth>,
    pub commands: Vec<Command>,
    pub telemetry: Vec<Telemetry>,
    pub events: Vec<Event>,
    pub end: Option<End>,
}

impl Kept {
    fn with_capacity(ticks: usize) -> Kept {
        Kept {
            measurements: Vec::with_capacity(ticks),
            truths: Vec::with_capacity(ticks),
            commands: Vec::with_capacity(ticks),
            telemetry: Vec::with_capacity(ticks),
            ..Kept::default()
        }
    }

    fn keep(&mut self, item: &Item) {
        match *item {
            Item::Hello(h) => self.hello = Some(h),
            Item::Measurement(m) => self.measurements.push(m),
            Item::Truth(t) => self.truths.push(t),
            Item::Command(c) => self.commands.push(c),
            Item::Telemetry(t) => self.telemetry.push(t),
            Item::Event(e) => self.events.push(e),
            Item::End(e) => self.end = Some(e),
        }
    }
}

/// What the recorder thread did: the log's summary (with a log), the messages (kept).
#[derive(Debug)]
pub struct Teed {
    pub log: Option<Result<LogSummary, RecordError>>,
    pub kept: Option<Kept>,
}

/// Where and how the thread writes.
pub struct ThreadLog {
    /// The MCAP file (None: only the live view of `options.live`).
    pub out: Option<PathBuf>,
    pub log_run_id: String,
    pub metadata: BTreeMap<String, String>,
    pub options: LogOptions,
}

fn send(tx: &SyncSender<Item>, item: Item) -> Result<(), BridgeError> {
    tx.send(item)
        .map_err(|_| BridgeError::Ipc("the recorder thread stopped (see its error)".into()))
}

impl<C: Controller> TeePort<C> {
    /// The port and the recorder thread writing `log` for `scenario` and, with `keep`,
    /// keeping every message.
    pub fn new(
        inner: InProcessPort<C>,
        scenario: &Scenario,
        log: Option<ThreadLog>,
        keep: bool,
    ) -> (Self, JoinHandle<Teed>) {
        let (tx, rx) = sync_channel(CHANNEL);
        let scenario = scenario.clone();
        let handle = std::thread::spawn(move || {
            let mut kept = keep.then(|| Kept::with_capacity(scenario.control_ticks() as usize + 1));
            let log = match &log {
                Some(l) => Some(write_log(&rx, &scenario, l, &mut kept)),
                None => {
                    while let Ok(item) = rx.recv() {
                        if let Some(k) = kept.as_mut() {
                            k.keep(&item);
                        }
                    }
                    None
                }
            };
            Teed { log, kept }
        });
        (Self { inner, tx }, handle)
    }
}

fn write_log(
    rx: &Receiver<Item>,
    scenario: &Scenario,
    log: &ThreadLog,
    kept: &mut Option<Kept>,
) -> Result<LogSummary, RecordError> {
    let mut next = || {
        let item = rx.recv().ok();
        if let (Some(k), Some(i)) = (kept.as_mut(), item.as_ref()) {
            k.keep(i);
        }
        item
    };
    let Some(Item::Hello(hello)) = next() else {
        return Err(RecordError::Incomplete(
            "the run ended before its Hello".into(),
        ));
    };
    let md = run_metadata(&hello, scenario, &log.log_run_id, &log.metadata);
    let mut w = LogWriter::create(
        log.out.as_deref(),
        scenario,
        &hello,
        &md,
        log.options.clone(),
    )?;
    loop {
        match next() {
            Some(Item::Measurement(m)) => w.push_measurement(m),
            Some(Item::Truth(t)) => {
                let k = t.header.tick;
                w.push_truth(t);
                w.release_below(k)?;
            }
            Some(Item::Command(c)) => w.push_command(c),
            Some(Item::Telemetry(t)) => w.push_telemetry(t),
            Some(Item::Event(e)) => w.push_event(e),
            Some(Item::End(e)) => return w.finish(&e),
            Some(Item::Hello(_)) => {}
            None => {
                let why = "the run stopped without an End";
                return Err(RecordError::Incomplete(why.into()));
            }
        }
    }
}

impl<C: Controller> PlantPort for TeePort<C> {
    fn handshake(
        &mut self,
        hello: &Hello,
        require_recorder: bool,
        timeout: Duration,
    ) -> Result<(), BridgeError> {
        send(&self.tx, Item::Hello(*hello))?;
        self.inner.handshake(hello, require_recorder, timeout)
    }

    fn publish(&mut self, m: &Measurement, t: &Truth, events: &[Event]) -> Result<(), BridgeError> {
        self.publish_events(events)?;
        send(&self.tx, Item::Measurement(*m))?;
        send(&self.tx, Item::Truth(*t))?;
        self.inner.publish(m, t, &[])
    }

    fn publish_events(&mut self, events: &[Event]) -> Result<(), BridgeError> {
        for e in events {
            send(&self.tx, Item::Event(*e))?;
        }
        self.inner.publish_events(events)
    }

    fn command(&mut self, deadline: Instant) -> Result<Option<Command>, BridgeError> {
        let c = self.inner.command(deadline)?;
        if let Some(c) = &c {
            if let Some(t) = self.inner.controller.telemetry() {
                send(&self.tx, Item::Telemetry(*t))?;
            }
            send(&self.tx, Item::Command(*c))?;
        }
        Ok(c)
    }

    fn end(&mut self, end: &End) -> Result<(), BridgeError> {
        send(&self.tx, Item::End(*end))?;
        self.inner.end(end)
    }

    fn gnc(&self) -> Option<Peer> {
        self.inner.gnc()
    }
}
