//! The plant's side to a flight software: the logged Hello and Measurements go out tick by
//! tick over a [`PlantPort`]; the commands that come back are compared, field by field,
//! with the logged ones.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use spacehil_bridge::ports::PlantPort;
use spacehil_interface::{bytes_of, name_bytes, Command, End, EndReason, Header, Kind, Truth};
use spacehil_mission::RunError;
use spacehil_recorder::recorded::Recorded;
use spacehil_runtime::run_error;

use super::compare::{schema_of, Comparison};

/// Feeds the logged measurements to a flight-software peer over `port` and compares its
/// commands with the logged ones (per tick, the first logged command).
pub fn replay_gnc(
    rec: &Recorded,
    port: &mut dyn PlantPort,
    run_id: &str,
    tolerance: f64,
    startup: Duration,
    stall: Duration,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Comparison, RunError> {
    let mut hello = rec.hello;
    hello.header.run_id = name_bytes(run_id);
    hello.pid = std::process::id();
    hello.flags = 0;
    hello.realtime = 0;
    port.handshake(&hello, false, startup)
        .map_err(|e| run_error(&e))?;
    let mut logged: BTreeMap<u64, Command> = BTreeMap::new();
    for c in &rec.commands {
        logged.entry(c.header.tick).or_insert(*c);
    }
    let n = hello.header.n as usize;
    let schema = schema_of("Command");
    let mut cmp = Comparison::new(n, tolerance);
    // The flight software never reads Truth; the port publishes a blank one.
    let mut truth: Truth = spacehil_recorder::schema::zeroed();
    let total = logged.len() as u64;
    let mut done = 0;
    let mut result = Ok(());
    for m in &rec.measurements {
        let k = m.header.tick;
        let Some(want) = logged.get(&k) else {
            continue;
        };
        let mut m = *m;
        m.header.run_id = name_bytes(run_id);
        truth.header = m.header;
        if let Err(e) = port.publish(&m, &truth, &[]) {
            result = Err(run_error(&e));
            break;
        }
        let got = match port.command(Instant::now() + stall) {
            Ok(Some(c)) => c,
            Ok(None) => {
                result = Err(super::silent(k, stall));
                break;
            }
            Err(e) => {
                result = Err(run_error(&e));
                break;
            }
        };
        if got.header.tick != k {
            cmp.missing.push(format!(
                "tick {k}: the command came for tick {}",
                got.header.tick
            ));
        }
        cmp.compare(&schema, bytes_of(&got), bytes_of(want), k, "");
        done += 1;
        progress(done, total);
    }
    let (reason, text) = match &result {
        Ok(()) => (EndReason::Completed, "replay completed".to_string()),
        Err(e) => (EndReason::Fault, format!("replay: {e}")),
    };
    let _ = port.end(&End {
        header: Header::new(Kind::End, run_id, n, done, 0),
        reason: reason as u32,
        _pad: 0,
        text: name_bytes(&text),
    });
    result.map(|()| cmp)
}
