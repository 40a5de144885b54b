//! Replay: a log as a regression test.
//! - [`replay_gnc`] plays the plant's side to a flight-software peer: the logged Hello and
//!   Measurements go out tick by tick over a [`PlantPort`]; the commands that come back are
//!   compared, field by field, with the logged ones.
//! - [`ReplayPlantPort`] plays the flight software's side to a plant: it hands the plant
//!   the logged commands and compares every Truth and Measurement the plant publishes with
//!   the logged ones.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Component, Path, PathBuf};
use std::time::{Duration, Instant};

use spacehil_bridge::error::Peer;
use spacehil_bridge::ports::PlantPort;
use spacehil_bridge::BridgeError;
use spacehil_interface::{
    bytes_of, name_bytes, Command, End, EndReason, Event, Header, Hello, Kind, Measurement, Truth,
    MAX_JOINTS, NAME_LEN,
};

use crate::reader::Log;
use crate::schema::{message_schemas, read_number, MessageSchema, Prim, Value};

/// The largest difference found in one field.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDiff {
    pub field: String,
    pub max_abs: f64,
    pub first_tick: u64,
    pub ticks_differing: u64,
}

/// How a replay compared.
#[derive(Clone, Debug, Default)]
pub struct Comparison {
    /// Messages compared.
    pub compared: u64,
    /// Per differing field, in the order first met.
    pub fields: Vec<FieldDiff>,
    /// Ticks logged but not reproduced (or reproduced but not logged).
    pub missing: Vec<String>,
    /// Joints compared in joint arrays.
    pub n_joints: usize,
    /// Largest float difference that counts as equal (0: bit for bit).
    pub tolerance: f64,
}

impl Comparison {
    pub fn new(n_joints: usize, tolerance: f64) -> Self {
        Self {
            n_joints,
            tolerance,
            ..Default::default()
        }
    }

    pub fn identical(&self) -> bool {
        self.fields.is_empty() && self.missing.is_empty()
    }

    /// The first tick at which anything differed.
    pub fn first_tick(&self) -> Option<u64> {
        self.fields.iter().map(|f| f.first_tick).min()
    }

    /// Compares two messages of `schema` (bytes without CDR header) at `tick`: floats
    /// differ when `|a - b| > tolerance` (bit-for-bit when tolerance is 0), everything
    /// else when unequal. The run id, the pid and joint-array entries past `n` are skipped.
    pub fn compare(&mut self, schema: &MessageSchema, a: &[u8], b: &[u8], tick: u64, prefix: &str) {
        let (n_joints, tolerance) = (self.n_joints, self.tolerance);
        self.compared += 1;
        let mut record =
            |name: String, d: f64| match self.fields.iter_mut().find(|f| f.field == name) {
                Some(f) => {
                    f.max_abs = f.max_abs.max(d);
                    f.ticks_differing += 1;
                }
                None => self.fields.push(FieldDiff {
                    field: name,
                    max_abs: d,
                    first_tick: tick,
                    ticks_differing: 1,
                }),
            };
        let header = crate::schema::header_fields();
        for f in schema.fields {
            if f.prim == Prim::Header {
                for h in header.iter().filter(|h| h.name != "run_id") {
                    let mut hf = *h;
                    hf.offset += f.offset;
                    if read_number(a, &hf, 0) != read_number(b, &hf, 0) {
                        record(format!("{prefix}header.{}", h.name), f64::NAN);
                    }
                }
                continue;
            }
            if f.name == "pid" {
                continue;
            }
            let count = if f.count == MAX_JOINTS && f.prim == Prim::F64 {
                n_joints
            } else {
                f.count.max(1)
            };
            for i in 0..count {
                let (x, y) = (read_number(a, f, i), read_number(b, f, i));
                let name = || {
                    if f.count > 0 && f.prim != Prim::U8 {
                        format!("{prefix}{}[{i}]", f.public_name())
                    } else {
                        format!("{prefix}{}", f.public_name())
                    }
                };
                match (x, y) {
                    (Value::F(x), Value::F(y)) => {
                        let differs = if tolerance == 0.0 {
                            x.to_bits() != y.to_bits()
                        } else {
                            {
                                use std::cmp::Ordering::{Equal, Less};
                                // NaN differences count as different.
                                !matches!((x - y).abs().partial_cmp(&tolerance), Some(Less | Equal))
                            }
                        };
                        if differs {
                            record(name(), (x - y).abs());
                        }
                    }
                    (x, y) if x != y => record(name(), f64::NAN),
                    _ => {}
                }
            }
        }
    }

    /// A table for people.
    pub fn report(&self) -> String {
        let mut s = String::new();
        if self.identical() {
            s.push_str(&format!("identical: {} messages compared\n", self.compared));
            return s;
        }
        s.push_str(&format!(
            "DIFFERENT: {} messages compared; first difference at tick {}\n",
            self.compared,
            self.first_tick()
                .map(|t| t.to_string())
                .unwrap_or_else(|| "-".into())
        ));
        if !self.fields.is_empty() {
            s.push_str(&format!(
                "  {:<34} {:>14} {:>11} {:>9}\n",
                "field", "max |diff|", "first tick", "ticks"
            ));
            let mut fields = self.fields.clone();
            fields.sort_by_key(|f| f.first_tick);
            for f in &fields {
                let d = if f.max_abs.is_nan() {
                    "(not numeric)".to_string()
                } else {
                    format!("{:.6e}", f.max_abs)
                };
                s.push_str(&format!(
                    "  {:<34} {:>14} {:>11} {:>9}\n",
                    f.field, d, f.first_tick, f.ticks_differing
                ));
            }
        }
        for m in &self.missing {
            s.push_str(&format!("  {m}\n"));
        }
        s
    }
}

fn schema_of(type_name: &str) -> MessageSchema {
    message_schemas()
        .into_iter()
        .find(|s| s.type_name == type_name)
        .expect("a known message")
}

/// The logged inputs of a run, decoded.
pub struct Recorded {
    pub hello: Hello,
    pub measurements: Vec<Measurement>,
    pub truths: Vec<Truth>,
    pub commands: Vec<Command>,
}

impl Recorded {
    pub fn from_log(log: &Log) -> Result<Recorded, String> {
        let hello = *log
            .decoded::<Hello>("/hello")?
            .first()
            .ok_or("the log has no Hello")?;
        Ok(Recorded {
            hello,
            measurements: log.decoded("/measurement")?,
            truths: log.decoded("/truth")?,
            commands: log.decoded("/command")?,
        })
    }
}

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
) -> Result<Comparison, String> {
    let mut hello = rec.hello;
    hello.header.run_id = name_bytes(run_id);
    hello.pid = std::process::id();
    hello.flags = 0;
    hello.realtime = 0;
    port.handshake(&hello, false, startup)
        .map_err(|e| e.to_string())?;
    let mut logged: BTreeMap<u64, Command> = BTreeMap::new();
    for c in &rec.commands {
        logged.entry(c.header.tick).or_insert(*c);
    }
    let n = hello.header.n as usize;
    let schema = schema_of("Command");
    let mut cmp = Comparison::new(n, tolerance);
    // The flight software never reads Truth; the port publishes a blank one.
    let mut truth: Truth = crate::schema::zeroed();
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
            result = Err(e.to_string());
            break;
        }
        let got = match port.command(Instant::now() + stall) {
            Ok(Some(c)) => c,
            Ok(None) => {
                result = Err(format!(
                    "the flight software sent no command for tick {k} within {} ms",
                    stall.as_millis()
                ));
                break;
            }
            Err(e) => {
                result = Err(e.to_string());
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

/// Writes the log's scenario and robot files under `dir` (keeping their relative
/// layout) and returns the scenario's path there.
pub fn extract_inputs(log: &Log, dir: &Path) -> Result<PathBuf, String> {
    let run = log.run().ok_or("the log has no run metadata")?;
    let name = run
        .get("scenario")
        .ok_or("the run metadata names no scenario")?;
    // Names come from the file: the scenario's must be a plain file name, the robots'
    // relative paths that stay inside `dir` (never absolute, never above it).
    if Path::new(name).components().count() != 1
        || !matches!(
            Path::new(name).components().next(),
            Some(Component::Normal(_))
        )
    {
        return Err(format!(
            "the log names its scenario {name:?}: expected a plain file name; the log is \
             damaged or was not written by spacehil"
        ));
    }
    let scenario = log
        .attachment(name)
        .ok_or_else(|| format!("the log has no attachment {name}"))?;
    let robots: Vec<&str> = ["robot", "gnc_robot"]
        .iter()
        .filter_map(|k| run.get(*k).map(|s| s.as_str()))
        .collect();
    let mut depth = 0;
    for r in &robots {
        let p = Path::new(r);
        if p.is_absolute() {
            return Err(format!(
                "the scenario names its robot by an absolute path ({r}); replay needs paths relative to the scenario"
            ));
        }
        if !p.components().all(|c| {
            matches!(
                c,
                Component::Normal(_) | Component::ParentDir | Component::CurDir
            )
        }) || p.file_name().is_none()
        {
            return Err(format!(
                "the log names its robot {r:?}: expected a relative file path"
            ));
        }
        depth = depth.max(
            p.components()
                .filter(|c| *c == Component::ParentDir)
                .count(),
        );
    }
    let mut sdir = dir.to_path_buf();
    for _ in 0..depth.max(1) {
        sdir.push("s");
    }
    std::fs::create_dir_all(&sdir).map_err(|e| format!("{}: {e}", sdir.display()))?;
    let spath = sdir.join(name);
    std::fs::write(&spath, &scenario.data).map_err(|e| format!("{}: {e}", spath.display()))?;
    for r in robots {
        let a = log
            .attachment(r)
            .ok_or_else(|| format!("the log has no attachment {r}"))?;
        let p = sdir.join(r);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        std::fs::write(&p, &a.data).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(spath)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::LogAttachment;

    fn crafted(scenario: &str, robot: &str) -> Log {
        let mut log = Log::default();
        let mut run = BTreeMap::new();
        run.insert("scenario".to_string(), scenario.to_string());
        run.insert("robot".to_string(), robot.to_string());
        log.metadata.insert("spacehil.run".to_string(), run);
        for name in [scenario, robot] {
            log.attachments.push(LogAttachment {
                name: name.to_string(),
                media_type: "text/plain".into(),
                data: b"written by a crafted log".to_vec(),
            });
        }
        log
    }

    #[test]
    fn names_from_a_crafted_log_cannot_leave_the_scratch_folder() {
        let base = std::env::temp_dir().join(format!("spacehil-crafted-{}", std::process::id()));
        let dir = base.join("scratch");
        std::fs::create_dir_all(&dir).unwrap();
        let outside = base.join("evil.toml");
        for (scenario, robot) in [
            ("../evil.toml", "robots/r.urdf"),
            (outside.to_str().unwrap(), "robots/r.urdf"),
            ("a/b.toml", "robots/r.urdf"),
            ("s.toml", "/tmp/evil.urdf"),
        ] {
            let err = extract_inputs(&crafted(scenario, robot), &dir).unwrap_err();
            assert!(
                err.contains("expected") || err.contains("absolute path"),
                "{scenario} {robot}: {err}"
            );
        }
        assert!(!outside.exists());
        // Parent steps in a robot path stay inside: each is matched by a folder level.
        let s = extract_inputs(&crafted("s.toml", "../../robots/r.urdf"), &dir).unwrap();
        assert!(s.starts_with(&dir));
        assert!(dir.join("s/s/../../robots/r.urdf").exists());
        let _ = std::fs::remove_dir_all(&base);
    }
}
