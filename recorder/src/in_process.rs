//! Recording an in-process run: [`TeePort`] wraps the in-process port and hands a copy of
//! every message to a recorder thread through a bounded, preallocated channel (a full
//! channel blocks the run, as a full iceoryx2 buffer does); the thread does the MCAP work.
//! The log is the same, byte for byte, as that of the run in separate processes.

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
    /// The port and the recorder thread writing `log` for `scenario`.
    pub fn new(
        inner: InProcessPort<C>,
        scenario: &Scenario,
        log: ThreadLog,
    ) -> (Self, JoinHandle<Result<LogSummary, String>>) {
        let (tx, rx) = sync_channel(CHANNEL);
        let scenario = scenario.clone();
        let handle = std::thread::spawn(move || write_log(rx, &scenario, &log));
        (Self { inner, tx }, handle)
    }
}

fn write_log(
    rx: Receiver<Item>,
    scenario: &Scenario,
    log: &ThreadLog,
) -> Result<LogSummary, String> {
    let Ok(Item::Hello(hello)) = rx.recv() else {
        return Err("the run ended before its Hello".into());
    };
    let md = run_metadata(&hello, scenario, &log.log_run_id, &log.metadata);
    let mut w = LogWriter::create(log.out.as_deref(), scenario, &hello, &md, log.options.clone())?;
    loop {
        match rx.recv() {
            Ok(Item::Measurement(m)) => w.push_measurement(m),
            Ok(Item::Truth(t)) => {
                let k = t.header.tick;
                w.push_truth(t);
                w.release_below(k)?;
            }
            Ok(Item::Command(c)) => w.push_command(c),
            Ok(Item::Telemetry(t)) => w.push_telemetry(t),
            Ok(Item::Event(e)) => w.push_event(e),
            Ok(Item::End(e)) => return w.finish(&e),
            Ok(Item::Hello(_)) => {}
            Err(_) => return Err("the run stopped without an End".into()),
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
