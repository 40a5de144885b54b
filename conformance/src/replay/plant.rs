//! The flight software's side to a plant: the logged commands, in order; every Truth and
//! Measurement the plant publishes is compared with the logged one.

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use spacehil_bridge::error::Peer;
use spacehil_bridge::ports::PlantPort;
use spacehil_bridge::BridgeError;
use spacehil_interface::{bytes_of, Command, End, Event, Hello, Measurement, Truth, NAME_LEN};
use spacehil_recorder::recorded::Recorded;
use spacehil_recorder::schema::MessageSchema;

use super::compare::{schema_of, Comparison};

/// The flight software's side for a plant re-run: the logged commands, in order; every
/// Truth and Measurement the plant publishes is compared with the logged one.
pub struct ReplayPlantPort {
    commands: VecDeque<Command>,
    truths: BTreeMap<u64, Truth>,
    measurements: BTreeMap<u64, Measurement>,
    run_id: [u8; NAME_LEN],
    pub comparison: Comparison,
    truth_schema: MessageSchema,
    measurement_schema: MessageSchema,
}

impl ReplayPlantPort {
    pub fn new(rec: &Recorded, tolerance: f64) -> Self {
        Self {
            commands: rec.commands.iter().copied().collect(),
            truths: rec.truths.iter().map(|t| (t.header.tick, *t)).collect(),
            measurements: rec
                .measurements
                .iter()
                .map(|m| (m.header.tick, *m))
                .collect(),
            run_id: [0; NAME_LEN],
            comparison: Comparison::new(rec.hello.header.n as usize, tolerance),
            truth_schema: schema_of("Truth"),
            measurement_schema: schema_of("Measurement"),
        }
    }

    /// How many control ticks the log lets the plant run.
    pub fn ticks(rec: &Recorded) -> u64 {
        let mut ticks: Vec<u64> = rec.commands.iter().map(|c| c.header.tick).collect();
        ticks.dedup();
        ticks.len() as u64
    }
}

impl PlantPort for ReplayPlantPort {
    fn handshake(
        &mut self,
        hello: &Hello,
        _require_recorder: bool,
        _timeout: Duration,
    ) -> Result<(), BridgeError> {
        self.run_id = hello.header.run_id;
        Ok(())
    }

    fn publish(
        &mut self,
        m: &Measurement,
        t: &Truth,
        _events: &[Event],
    ) -> Result<(), BridgeError> {
        let k = t.header.tick;
        match self.truths.get(&k) {
            Some(want) => self.comparison.compare(
                &self.truth_schema,
                bytes_of(t),
                bytes_of(want),
                k,
                "truth.",
            ),
            None => self
                .comparison
                .missing
                .push(format!("tick {k}: the log has no Truth")),
        }
        if let Some(want) = self.measurements.get(&k) {
            self.comparison.compare(
                &self.measurement_schema,
                bytes_of(m),
                bytes_of(want),
                k,
                "measurement.",
            );
        }
        Ok(())
    }

    fn publish_events(&mut self, _events: &[Event]) -> Result<(), BridgeError> {
        Ok(())
    }

    fn command(&mut self, _deadline: Instant) -> Result<Option<Command>, BridgeError> {
        Ok(self.commands.pop_front().map(|mut c| {
            c.header.run_id = self.run_id;
            c
        }))
    }

    fn end(&mut self, _end: &End) -> Result<(), BridgeError> {
        Ok(())
    }

    fn gnc(&self) -> Option<Peer> {
        Some(Peer {
            role: "gnc (replayed from the log)",
            pid: std::process::id(),
            last_tick: 0,
        })
    }
}
