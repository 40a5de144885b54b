//! The MCAP log of a run. Messages are written in a canonical order that does not depend
//! on how the processes were scheduled: tick by tick, and within a tick Measurement,
//! Truth, FrameTransforms, Command(s), Telemetry, Event(s). Log time is simulation time
//! (`tick * control_period_ns`); no wall clock reaches the file, and the IPC run id and
//! the plant's pid are blanked, so the same binary, scenario and seed give the same bytes.
//! A chunk is closed and flushed to the OS at every multiple of the flush period of
//! simulated time, so a killed recorder leaves a file readable up to the last one.

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use spacehil_bridge::timing::{TickTiming, NO_RESPONSE};
use spacehil_config::Scenario;
use spacehil_interface::{
    name_str, Command, End, EndReason, Event, Hello, Measurement, Telemetry, Truth, NAME_LEN,
};
use spacehil_mission::{Latencies, RunStats, TimingSummary};

use crate::error::RecordError;
use crate::live::{LiveAddr, LiveView};
use crate::metadata::summary_metadata;
pub use crate::metadata::{
    launcher_metadata, run_metadata, LogSummary, RUN_METADATA, SUMMARY_METADATA,
};
use crate::scene::Scene;
use crate::schema::{self, encode_cdr};
use crate::sinks::{write_records, Sinks};
use crate::story::{Level, Story, Verdict};

/// How a log is written.
#[derive(Clone, Debug)]
pub struct LogOptions {
    /// Close a chunk at every multiple of this much simulated time [ns].
    pub flush_every_ns: i64,
    /// zstd level (1 fast .. 19 small).
    pub zstd_level: u32,
    /// Also stream every message to a live view listening here (see [`crate::live`]).
    pub live: Option<LiveAddr>,
    /// Before the first tick, wait this long at most for a viewer to subscribe.
    pub live_wait: std::time::Duration,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            flush_every_ns: 1_000_000_000,
            zstd_level: 1,
            live: None,
            live_wait: std::time::Duration::ZERO,
        }
    }
}

/// Channel ids, in the order they are created.
struct Channels {
    hello: u16,
    measurement: u16,
    truth: u16,
    command: u16,
    telemetry: u16,
    event: u16,
    end: u16,
    tf: u16,
    scene: u16,
    log: u16,
    /// The contact force arrows (scenarios with `[contact]`): fast updates on their own
    /// topic, so that the last `/scene` message is always the whole scene (a viewer that
    /// seeks shows the last message of each topic).
    contact_forces: Option<u16>,
}

/// Writes one run's MCAP file, and feeds the live view (either or both).
pub struct LogWriter {
    /// None: no file, only the live view.
    mcap: Option<mcap::Writer<BufWriter<File>>>,
    live: Option<LiveView>,
    ch: Channels,
    sequence: BTreeMap<u16, u32>,
    scene: Scene,
    opts: LogOptions,
    control_period_ns: i64,
    /// The UTC instant of t = 0 [ns since 1970]: log times and the viewer messages' stamps
    /// are `epoch_ns + t_ns` (the interface messages keep their simulation time).
    epoch_ns: i64,
    /// The run id every logged message carries (the run metadata's, the same from run to
    /// run of a stream; the IPC run id is not).
    log_run_id: [u8; NAME_LEN],
    next_flush_ns: i64,
    cdr: Vec<u8>,
    /// The run's statistics, the same as the plant's node keeps (one verdict).
    stats: RunStats,
    last_truth: Option<Truth>,
    summary: LogSummary,
    pending: Pending,
    /// The run's story on `/log`.
    story: Story,
    /// Channels made so far (the next one's id without a file).
    n_channels: u16,
    /// `/gnc/console`, made with the flight software's first line.
    console: Option<u16>,
    /// `/timing`, made with the first tick's timing (realtime, or `--log-timing`), and
    /// the timings written [ns] (for the summary's quantiles).
    timing: Option<u16>,
    responses_ns: Vec<u64>,
    wakes_ns: Vec<u64>,
    missed: u64,
}

/// Nearest-rank quantiles of `ns` [us] (sorts it).
fn latencies(ns: &mut [u64]) -> Latencies {
    ns.sort_unstable();
    let at = |q: f64| match ns.len() {
        0 => 0.0,
        n => ns[((q * n as f64).ceil() as usize).clamp(1, n) - 1] as f64 * 1e-3,
    };
    Latencies {
        count: ns.len() as u64,
        p50_us: at(0.5),
        p99_us: at(0.99),
        p999_us: at(0.999),
        max_us: at(1.0),
    }
}

/// The most console lines of the flight software a log holds (the console's text file
/// has them all, up to its own cap).
pub const MAX_CONSOLE_LINES: u64 = 20_000;
/// The longest console line a log holds [bytes]; longer ones are cut.
pub const MAX_CONSOLE_LINE: usize = 2_000;

/// A line of the flight software's console.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConsoleStream {
    Stdout,
    Stderr,
}

impl LogWriter {
    /// Creates the file (`out`, None for a live view alone), its channels, the run
    /// metadata and the attachments (scenario and robot files), starts the live view when
    /// asked, and writes the Hello.
    pub fn create(
        out: Option<&Path>,
        scenario: &Scenario,
        hello: &Hello,
        metadata: &BTreeMap<String, String>,
        opts: LogOptions,
    ) -> Result<LogWriter, RecordError> {
        let scene = Scene::new(scenario)?;
        if out.is_none() && opts.live.is_none() {
            return Err(RecordError::Write(
                "nothing to write: neither a log file nor a live view".into(),
            ));
        }
        let mut mcap = match out {
            Some(path) => {
                let file = File::create(path)
                    .map_err(|e| RecordError::Write(format!("{}: {e}", path.display())))?;
                Some(
                    mcap::WriteOptions::new()
                        .compression(Some(mcap::Compression::Zstd))
                        .compression_level(opts.zstd_level)
                        .compression_threads(0)
                        .chunk_size(Some(8 << 20))
                        .profile("")
                        .create(BufWriter::with_capacity(1 << 20, file))
                        .map_err(RecordError::from)?,
                )
            }
            None => None,
        };
        // The metadata and attachments first: each closes the chunk open before it, and a
        // chunk of schemas and channels alone would have no message times (its index says
        // 0 to 0, and a viewer takes the log to start in 1970).
        if let Some(mcap) = mcap.as_mut() {
            write_records(mcap, scenario, metadata)?;
        }
        let run_name = metadata.get("run_id").map_or("run", |s| s.as_str());
        let live = match &opts.live {
            Some(addr) => Some(LiveView::start(addr, run_name)?),
            None => None,
        };
        let mut sinks = Sinks {
            mcap,
            live,
            n_channels: 0,
        };
        let cdr_channel = |sinks: &mut Sinks, type_name: &str| {
            let s = schema::message_schemas()
                .into_iter()
                .find(|s| s.type_name == type_name)
                .expect("a known message");
            sinks.channel(
                s.topic,
                s.schema_name,
                "ros2msg",
                s.ros2msg().as_bytes(),
                "cdr",
            )
        };
        let hello_ch = cdr_channel(&mut sinks, "Hello")?;
        let measurement = cdr_channel(&mut sinks, "Measurement")?;
        let truth = cdr_channel(&mut sinks, "Truth")?;
        let command = cdr_channel(&mut sinks, "Command")?;
        let telemetry = cdr_channel(&mut sinks, "Telemetry")?;
        let event = cdr_channel(&mut sinks, "Event")?;
        let end = cdr_channel(&mut sinks, "End")?;
        let json_channel = |sinks: &mut Sinks, name: &str, text: String, topic| {
            sinks.channel(topic, name, "jsonschema", text.as_bytes(), "json")
        };
        let tf = json_channel(
            &mut sinks,
            schema::FRAME_TRANSFORMS,
            schema::frame_transforms_jsonschema(),
            "/tf",
        )?;
        let scene_ch = json_channel(
            &mut sinks,
            schema::SCENE_UPDATE,
            schema::scene_update_jsonschema(),
            "/scene",
        )?;
        let log = json_channel(&mut sinks, schema::LOG, schema::log_jsonschema(), "/log")?;
        let contact_forces = match scenario.spec.contact {
            Some(_) => Some(json_channel(
                &mut sinks,
                schema::SCENE_UPDATE,
                schema::scene_update_jsonschema(),
                "/contact_forces",
            )?),
            None => None,
        };
        let Sinks {
            mcap,
            live,
            n_channels,
        } = sinks;
        if let Some(l) = live.as_ref().filter(|_| !opts.live_wait.is_zero()) {
            if !l.wait_for_viewer(opts.live_wait) {
                eprintln!(
                    "live view: no viewer subscribed within {:.0} s; the run goes on",
                    opts.live_wait.as_secs_f64()
                );
            }
        }
        let mut w = LogWriter {
            mcap,
            live,
            ch: Channels {
                hello: hello_ch,
                measurement,
                truth,
                command,
                telemetry,
                event,
                end,
                tf,
                scene: scene_ch,
                log,
                contact_forces,
            },
            sequence: BTreeMap::new(),
            scene,
            control_period_ns: hello.control_period_ns as i64,
            epoch_ns: scenario.epoch_unix_ns(),
            log_run_id: spacehil_interface::name_bytes(
                metadata.get("run_id").map_or("", |s| s.as_str()),
            ),
            next_flush_ns: opts.flush_every_ns,
            opts,
            cdr: Vec::with_capacity(4096),
            stats: RunStats::new(scenario, hello.ticks, hello.header.n as usize),
            last_truth: None,
            summary: LogSummary {
                peak_contact_force_n: scenario.spec.contact.as_ref().map(|_| 0.0),
                ..LogSummary::default()
            },
            pending: Pending::default(),
            story: Story::new(scenario),
            n_channels,
            console: None,
            timing: None,
            responses_ns: Vec::new(),
            wakes_ns: Vec::new(),
            missed: 0,
        };
        let mut h = *hello;
        // What differs from run to run of the same stream stays out of the log.
        h.pid = 0;
        h.auth = 0;
        h.flags &= !spacehil_interface::HELLO_AUTHENTICATED;
        h.header.run_id = [0; NAME_LEN];
        w.cdr_message(w.ch.hello, 0, &h)?;
        let scene = w.scene.scene_update(w.epoch_ns).to_vec();
        w.raw(w.ch.scene, 0, &scene)?;
        for warning in std::mem::take(&mut w.scene.warnings) {
            w.story.recorder(0, Level::Warn, warning);
        }
        w.write_story()?;
        Ok(w)
    }

    fn raw(&mut self, channel: u16, t_ns: i64, data: &[u8]) -> Result<(), RecordError> {
        let seq = self.sequence.entry(channel).or_insert(0);
        *seq += 1;
        let t = (self.epoch_ns + t_ns).max(0) as u64;
        self.summary.messages += 1;
        self.summary.payload_bytes += data.len() as u64;
        if let Some(mcap) = self.mcap.as_mut() {
            mcap.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: *seq,
                    log_time: t,
                    publish_time: t,
                },
                data,
            )
            .map_err(RecordError::from)?;
        }
        // After the file: a viewer never holds up or changes the log.
        if let Some(live) = &self.live {
            live.log(channel, t, data);
        }
        Ok(())
    }

    fn cdr_message<T: bytemuck::Pod>(
        &mut self,
        channel: u16,
        t_ns: i64,
        m: &T,
    ) -> Result<(), RecordError> {
        let mut buf = std::mem::take(&mut self.cdr);
        encode_cdr(m, &mut buf);
        // The IPC run id changes from run to run: the log's own goes in its place.
        let run_id = 4 + std::mem::offset_of!(spacehil_interface::Header, run_id);
        buf[run_id..run_id + NAME_LEN].copy_from_slice(&self.log_run_id);
        let r = self.raw(channel, t_ns, &buf);
        self.cdr = buf;
        r
    }

    /// The story's new lines as `foxglove.Log` messages, each at its own time.
    fn write_story(&mut self) -> Result<(), RecordError> {
        let lines: Vec<_> = self.story.drain().collect();
        for line in lines {
            let mut j = crate::json::Json::default();
            j.open();
            j.time("timestamp", self.epoch_ns + line.t_ns);
            j.int("level", line.level as i64);
            j.string("message", &line.text);
            j.string("name", line.name);
            j.string("file", "");
            j.int("line", 0);
            j.close();
            self.raw(self.ch.log, line.t_ns, j.buf.as_bytes())?;
        }
        Ok(())
    }

    /// Who failed, as the launcher saw it: on `/log` and in the summary metadata
    /// (`launcher_verdict`).
    pub fn launcher_verdict(&mut self, text: String) {
        let t_ns = self.t_of(self.summary.ticks);
        self.summary.launcher_verdict = Some(text.clone());
        self.story.say_as(t_ns, Level::Error, "launcher", text);
    }

    /// A line the flight software printed, on `/gnc/console` (`foxglove.Log`, INFO for
    /// stdout, WARNING for stderr) at the time of the last tick written: when it was read.
    /// The channel is made with the first line (the log of a silent flight software is
    /// as it was); past [`MAX_CONSOLE_LINES`] lines are counted, not logged.
    pub fn push_console(&mut self, stream: ConsoleStream, text: &str) -> Result<(), RecordError> {
        if self.summary.console_lines >= MAX_CONSOLE_LINES {
            self.summary.console_dropped += 1;
            return Ok(());
        }
        let ch = match self.console {
            Some(ch) => ch,
            None => {
                let made = self.add_channel("/gnc/console", schema::LOG, &schema::log_jsonschema());
                *self.console.insert(made?)
            }
        };
        self.summary.console_lines += 1;
        let t_ns = self.t_of(self.summary.ticks);
        let mut end = text.len().min(MAX_CONSOLE_LINE);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let capped = self.summary.console_lines == MAX_CONSOLE_LINES;
        let message = if capped {
            format!(
                "{} [spacehil: the log keeps the first {MAX_CONSOLE_LINES} console lines; \
                 the console's text file has the rest]",
                &text[..end]
            )
        } else {
            text[..end].to_string()
        };
        let (level, name) = match stream {
            ConsoleStream::Stdout => (Level::Info, "gnc.stdout"),
            ConsoleStream::Stderr => (Level::Warn, "gnc.stderr"),
        };
        let mut j = crate::json::Json::default();
        j.open();
        j.time("timestamp", self.epoch_ns + t_ns);
        j.int("level", level as i64);
        j.string("message", &message);
        j.string("name", name);
        j.string("file", "");
        j.int("line", 0);
        j.close();
        self.raw(ch, t_ns, j.buf.as_bytes())
    }

    /// A tick's timing on `/timing` (the channel made with the first).
    fn write_timing(&mut self, t: &TickTiming, t_ns: i64) -> Result<(), RecordError> {
        let ch = match self.timing {
            Some(ch) => ch,
            None => {
                let made = self.add_channel(
                    "/timing",
                    schema::TICK_TIMING,
                    &schema::tick_timing_jsonschema(),
                );
                *self.timing.insert(made?)
            }
        };
        let mut j = crate::json::Json::default();
        j.open();
        j.int("tick", t.tick as i64);
        if t.response_ns == NO_RESPONSE {
            self.missed += 1;
            j.bool("missed", true);
        } else {
            self.responses_ns.push(t.response_ns);
            j.num("response_us", t.response_ns as f64 * 1e-3);
            j.bool("missed", false);
        }
        if t.tick > 0 {
            self.wakes_ns.push(t.wake_late_ns);
        }
        j.num("wake_late_us", t.wake_late_ns as f64 * 1e-3);
        j.close();
        self.raw(ch, t_ns, j.buf.as_bytes())
    }

    /// A JSON channel made mid-run, on every sink.
    fn add_channel(&mut self, topic: &str, name: &str, schema: &str) -> Result<u16, RecordError> {
        let mut sinks = Sinks {
            mcap: self.mcap.take(),
            live: self.live.take(),
            n_channels: self.n_channels,
        };
        let made = sinks.channel(topic, name, "jsonschema", schema.as_bytes(), "json");
        (self.mcap, self.live, self.n_channels) = (sinks.mcap, sinks.live, sinks.n_channels);
        made
    }

    fn t_of(&self, tick: u64) -> i64 {
        tick as i64 * self.control_period_ns
    }

    /// Before writing at `t_ns`: close the chunk at each flush boundary passed, and
    /// repeat the scene so that every chunk can be viewed on its own.
    fn flush_due(&mut self, t_ns: i64) -> Result<(), RecordError> {
        if t_ns < self.next_flush_ns {
            return Ok(());
        }
        while self.next_flush_ns <= t_ns {
            self.next_flush_ns += self.opts.flush_every_ns;
        }
        if let Some(mcap) = self.mcap.as_mut() {
            mcap.flush().map_err(RecordError::from)?;
        }
        let scene = self.scene.scene_update(self.epoch_ns + t_ns).to_vec();
        self.raw(self.ch.scene, t_ns, &scene)
    }

    pub fn push_measurement(&mut self, m: Measurement) {
        self.pending.measurement.push_back(m);
    }
    pub fn push_truth(&mut self, t: Truth) {
        self.pending.truth.push_back(t);
    }
    pub fn push_command(&mut self, c: Command) {
        self.pending.command.push_back(c);
    }
    pub fn push_telemetry(&mut self, t: Telemetry) {
        self.pending.telemetry.push_back(t);
    }
    pub fn push_event(&mut self, e: Event) {
        self.pending.event.push_back(e);
    }
    pub fn push_timing(&mut self, t: TickTiming) {
        self.pending.timing.push_back(t);
    }

    /// Writes every pending message of ticks below `tick`, tick by tick, in canonical order.
    pub fn release_below(&mut self, tick: u64) -> Result<(), RecordError> {
        while let Some(k) = self.pending.min_tick().filter(|&k| k < tick) {
            let t_ns = self.t_of(k);
            self.flush_due(t_ns)?;
            while let Some(m) = self.pending.measurement.pop_through(k) {
                self.cdr_message(self.ch.measurement, t_ns, &m)?;
            }
            while let Some(t) = self.pending.truth.pop_through(k) {
                self.cdr_message(self.ch.truth, t_ns, &t)?;
                let stamp = self.epoch_ns + t_ns;
                let tf = self.scene.frame_transforms(&t, stamp).to_vec();
                self.raw(self.ch.tf, t_ns, &tf)?;
                let lifetime = 2 * self.control_period_ns;
                if let Some(ch) = self.ch.contact_forces {
                    if let Some(arrows) = self.scene.contact_update(&t, stamp, lifetime) {
                        let arrows = arrows.to_vec();
                        self.raw(ch, t_ns, &arrows)?;
                    }
                }
                self.stats.observe(&t);
                self.story.truth(&t);
                self.summary.ticks = k;
                self.last_truth = Some(t);
            }
            while let Some(c) = self.pending.command.pop_through(k) {
                self.cdr_message(self.ch.command, t_ns, &c)?;
            }
            while let Some(t) = self.pending.telemetry.pop_through(k) {
                self.cdr_message(self.ch.telemetry, t_ns, &t)?;
                self.stats.observe_telemetry(&t);
                let grasp_s = self.stats.grasp_s();
                self.story.telemetry(&t, grasp_s);
            }
            while let Some(e) = self.pending.event.pop_through(k) {
                self.cdr_message(self.ch.event, t_ns, &e)?;
                self.stats.observe_event(&e);
                self.story.event(&e, t_ns);
            }
            while self.pending.timing.front().is_some_and(|t| t.tick <= k) {
                let t = self.pending.timing.pop_front().expect("looked at");
                self.write_timing(&t, t_ns)?;
            }
            self.story.tick_done(t_ns);
            self.write_story()?;
        }
        Ok(())
    }

    /// Writes what is pending, the End, the summary metadata, and closes the file.
    pub fn finish(mut self, end: &End) -> Result<LogSummary, RecordError> {
        // Telemetry belongs with its command: the flight software's answer to the last
        // measurement of a completed run may or may not have arrived, so it is not kept.
        let commands: Vec<u64> = self.pending.command.iter().map(|c| c.tick()).collect();
        let end_tick = end.header.tick;
        self.pending
            .telemetry
            .retain(|t| t.tick() < end_tick || commands.contains(&t.tick()));
        self.release_below(u64::MAX)?;
        let t_ns = self.t_of(end.header.tick);
        self.flush_due(t_ns)?;
        self.cdr_message(self.ch.end, t_ns, end)?;
        let reason = match end.reason {
            r if r == EndReason::Completed as u32 => "completed",
            r if r == EndReason::Fault as u32 => "fault",
            r if r == EndReason::PeerLost as u32 => "peer lost",
            _ => "unknown",
        };
        let text = name_str(&end.text);
        let completed = end.reason == EndReason::Completed as u32;
        let said = if text.is_empty() || text == reason {
            format!("end: {reason}")
        } else {
            format!("end: {reason}: {text}")
        };
        self.story.end(t_ns, completed, said);
        let s = &mut self.summary;
        s.end_reason = reason.into();
        s.end_text = text;
        if let Some(t) = &self.last_truth {
            let run = self.stats.summary(t, completed);
            s.final_error = [
                t.ee_error_axial_m,
                t.ee_error_normal_m,
                t.ee_error_attitude_rad,
            ];
            if !run.flex.is_empty() {
                s.peak_ee_flex_offset_m = Some(run.ee_flex_offset.peak_m);
                let tips = run.flex.iter().map(|f| f.peak_tip_deflection_m);
                s.peak_tip_deflection_m = Some(tips.fold(0.0, f64::max));
            }
            s.grasp = run.grasp.clone();
            s.integration = run.integration.clone();
            s.faults = run.faults.iter().map(|f| f.to_string()).collect();
            if let Some(c) = &run.contact {
                s.peak_contact_force_n = Some(c.peak_normal_force_n);
                s.contact_begins = c.begins;
                (s.contact_s, s.first_contact_s) = self.stats.contact_from_events(t.header.t_ns);
            }
        }
        s.settle_time_s = self.stats.settle_time_s();
        s.success = self.stats.success(completed);
        if self.timing.is_some() {
            s.timing = Some(TimingSummary {
                response: latencies(&mut self.responses_ns),
                deadline_misses: self.missed,
                wake_late: self
                    .wakes_ns
                    .iter()
                    .any(|w| *w > 0)
                    .then(|| latencies(&mut self.wakes_ns)),
            });
        }
        let summary = s.clone();
        self.story.verdict(
            t_ns,
            &Verdict {
                completed,
                success: summary.success,
                settle_time_s: summary.settle_time_s,
                grasp: summary.grasp.as_ref(),
            },
        );
        self.write_story()?;
        let m = summary_metadata(&summary);
        // The viewers' channels close with the run.
        drop(self.live.take());
        let Some(mut mcap) = self.mcap.take() else {
            return Ok(summary);
        };
        mcap.flush().map_err(RecordError::from)?;
        mcap.write_metadata(&mcap::records::Metadata {
            name: SUMMARY_METADATA.into(),
            metadata: m,
        })
        .map_err(RecordError::from)?;
        mcap.finish().map_err(RecordError::from)?;
        // Into the OS's hands (it survives the recorder; fsync would guard only against a
        // machine crash, at the cost of the run's wall time).
        let mut inner = mcap.into_inner();
        use std::io::Write;
        inner
            .flush()
            .map_err(|e| RecordError::Write(format!("flush: {e}")))?;
        Ok(summary)
    }

    /// The last tick whose Truth was written.
    pub fn last_tick(&self) -> u64 {
        self.summary.ticks
    }

    /// The live view's port, when there is one.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(|l| l.port())
    }
}

trait PopIf<T> {
    fn pop_through(&mut self, tick: u64) -> Option<T>;
}

trait Ticked {
    fn tick(&self) -> u64;
}

macro_rules! ticked {
    ($($t:ty),*) => {$(impl Ticked for $t { fn tick(&self) -> u64 { self.header.tick } })*};
}
ticked!(Measurement, Truth, Command, Telemetry, Event);

impl<T: Ticked> PopIf<T> for VecDeque<T> {
    fn pop_through(&mut self, tick: u64) -> Option<T> {
        if self.front().is_some_and(|m| m.tick() <= tick) {
            self.pop_front()
        } else {
            None
        }
    }
}

/// Received messages not yet written, per topic in arrival order.
#[derive(Default)]
struct Pending {
    measurement: VecDeque<Measurement>,
    truth: VecDeque<Truth>,
    command: VecDeque<Command>,
    telemetry: VecDeque<Telemetry>,
    event: VecDeque<Event>,
    timing: VecDeque<TickTiming>,
}

impl Pending {
    fn min_tick(&self) -> Option<u64> {
        [
            self.measurement.front().map(|m| m.tick()),
            self.truth.front().map(|m| m.tick()),
            self.command.front().map(|m| m.tick()),
            self.telemetry.front().map(|m| m.tick()),
            self.event.front().map(|m| m.tick()),
            self.timing.front().map(|t| t.tick),
        ]
        .into_iter()
        .flatten()
        .min()
    }
}
