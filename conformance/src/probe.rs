//! The plant's port as the conformance battery drives it: the real iceoryx2 port, plus the
//! fault a check injects into what the flight software sees, and the timings it measures.

use std::time::{Duration, Instant};

use spacehil_bridge::ports::{IpcPlantPort, PlantPort};
use spacehil_bridge::{BridgeError, Intruder, Peer};
use spacehil_interface::{
    name_bytes, Command, End, EndReason, Event, Header, Hello, Kind, Measurement, Truth,
};

/// What the flight software is made to see.
#[derive(Clone, Copy, Debug)]
pub enum Fault {
    None,
    /// Hello claims this interface version.
    HelloVersion(u32),
    /// Hello carries another layout hash.
    HelloLayout,
    /// End with this reason in place of Measurement `tick`.
    EndAt {
        tick: u64,
        reason: EndReason,
    },
    /// Nothing from Measurement `tick` on: the plant falls silent but stays alive.
    SilentAt(u64),
    /// Measurement `tick` carries NaN in joint_position[0] (a failed sensor).
    NanAt(u64),
    /// Measurement `tick` goes out `delay` late.
    LateAt {
        tick: u64,
        delay: Duration,
    },
}

/// The error a port returns where it injected an End or silence: the run stops there.
const INJECTED: &str = "conformance: fault injected";

pub struct Probe {
    port: IpcPlantPort,
    run_id: String,
    fault: Fault,
    ticks: u64,
    /// The tick of the last Measurement out, and when it went.
    tick: u64,
    sent: Instant,
    answered: bool,
    /// Per tick: Measurement out to its Command in [ns] (capacity for every tick).
    pub response_ns: Vec<u64>,
    /// From the first Hello to the flight software's Ready.
    pub joined_after: Option<Duration>,
    /// When the injected End or silence happened, or the final End went out.
    pub stopped_at: Option<Instant>,
    /// A command for the final Measurement (tick == Hello.ticks) came.
    pub answered_final: bool,
}

impl Probe {
    pub fn new(port: IpcPlantPort, run_id: &str, fault: Fault, ticks: u64) -> Self {
        Self {
            port,
            run_id: run_id.to_string(),
            fault,
            ticks,
            tick: 0,
            sent: Instant::now(),
            answered: true,
            response_ns: Vec::with_capacity(ticks as usize + 1),
            joined_after: None,
            stopped_at: None,
            answered_final: false,
        }
    }

    fn stop(&mut self) -> Result<(), BridgeError> {
        self.stopped_at = Some(Instant::now());
        Err(BridgeError::Ipc(INJECTED.into()))
    }
}

impl PlantPort for Probe {
    fn handshake(
        &mut self,
        hello: &Hello,
        require_recorder: bool,
        timeout: Duration,
    ) -> Result<(), BridgeError> {
        let mut hello = *hello;
        match self.fault {
            Fault::HelloVersion(v) => hello.header.interface_version = v,
            Fault::HelloLayout => hello.layout_hash ^= 1,
            _ => {}
        }
        let start = Instant::now();
        self.port.handshake(&hello, require_recorder, timeout)?;
        self.joined_after = Some(start.elapsed());
        Ok(())
    }

    fn publish(&mut self, m: &Measurement, t: &Truth, events: &[Event]) -> Result<(), BridgeError> {
        let k = m.header.tick;
        let mut m = *m;
        match self.fault {
            Fault::EndAt { tick, reason } if tick == k => {
                let end = End {
                    header: Header::new(
                        Kind::End,
                        &self.run_id,
                        m.header.n as usize,
                        k,
                        m.header.t_ns,
                    ),
                    reason: reason as u32,
                    _pad: 0,
                    text: name_bytes(match reason {
                        EndReason::Fault => "conformance: an injected plant fault",
                        _ => "conformance: an injected lost peer",
                    }),
                };
                self.port.end(&end)?;
                return self.stop();
            }
            Fault::SilentAt(tick) if tick == k => return self.stop(),
            Fault::NanAt(tick) if tick == k => m.joint_position[0] = f64::NAN,
            Fault::LateAt { tick, delay } if tick == k => std::thread::sleep(delay),
            _ => {}
        }
        self.port.publish(&m, t, events)?;
        self.tick = k;
        self.sent = Instant::now();
        self.answered = false;
        Ok(())
    }

    fn publish_events(&mut self, events: &[Event]) -> Result<(), BridgeError> {
        self.port.publish_events(events)
    }

    fn command(&mut self, deadline: Instant) -> Result<Option<Command>, BridgeError> {
        let got = self.port.command(deadline)?;
        if let Some(c) = &got {
            if c.header.tick == self.tick && !self.answered {
                self.answered = true;
                self.response_ns.push(self.sent.elapsed().as_nanos() as u64);
            }
        }
        Ok(got)
    }

    fn end(&mut self, end: &End) -> Result<(), BridgeError> {
        self.stopped_at = Some(Instant::now());
        let sent = self.port.end(end);
        // The port lingered until the flight software left: any answer to the final
        // Measurement is queued by now.
        while let Ok(Some(c)) = self.port.command(Instant::now()) {
            self.answered_final |= c.header.tick == self.ticks;
        }
        sent
    }

    fn gnc(&self) -> Option<Peer> {
        self.port.gnc()
    }

    fn intruders(&self) -> &[Intruder] {
        self.port.intruders()
    }
}
