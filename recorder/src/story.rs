//! The run's story on `/log`: what a reviewer reads beside the plots while a log plays, each
//! line at its own tick.
//!
//! - the flight software's phase changes (its Telemetry), the grasp it detected among them;
//! - Eq. 7 of *Design of a versatile space manipulator functional engineering simulator for
//!   IOS* met and lost (the truth's errors against `[success]`), and its deadline passed;
//! - the plant's limits, contacts and faults (its Events): one subject's repeats (a contact
//!   pair, a joint's limit) within [`FOLD_NS`] of each other are folded into one line with a
//!   count, written when the subject has been quiet for that long, or every
//!   [`FOLD_REPORT_NS`] while it keeps on;
//! - progress every [`PROGRESS_EVERY_NS`]; the end and the verdict.
//!
//! Levels (`foxglove.Log`): INFO for progress, phases and statistics; WARN for limits,
//! contact onsets and deadline misses; ERROR for faults and a failed run. Names say who
//! speaks: `plant`, `gnc`, `mission`, `recorder`.

use std::collections::BTreeMap;

use spacehil_config::Scenario;
use spacehil_interface::{name_str, Event, EventKind, GncPhase, Telemetry, Truth};
use spacehil_mission::PoseError;

/// One subject's events closer than this are folded into one line [ns].
pub const FOLD_NS: i64 = 500_000_000;
/// A subject that keeps on is reported at least this often [ns].
pub const FOLD_REPORT_NS: i64 = 5_000_000_000;
/// A progress line this often [ns].
pub const PROGRESS_EVERY_NS: i64 = 10_000_000_000;

/// A `foxglove.Log` level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Info = 2,
    Warn = 3,
    Error = 4,
}

/// One line of the story.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Simulation time [ns] (the writer adds the log's epoch).
    pub t_ns: i64,
    pub level: Level,
    /// Who speaks: `plant`, `gnc`, `mission` or `recorder`.
    pub name: &'static str,
    pub text: String,
}

/// What the verdict line tells.
pub struct Verdict<'a> {
    pub completed: bool,
    pub success: bool,
    pub settle_time_s: Option<f64>,
    pub grasp: Option<&'a spacehil_mission::GraspSummary>,
}

/// A subject's repeats being folded.
#[derive(Clone, Debug)]
struct Fold {
    /// What the events are about (`finger_left / target`, `joint3`).
    subject: String,
    /// The last event of the subject [ns].
    last_ns: i64,
    /// Events folded since the last line about the subject, and when the first was [ns].
    count: u64,
    since_ns: i64,
    /// Of those, the contacts begun; whether the last event was a begin.
    begins: u64,
    last_began: bool,
}

/// Builds the story from the messages the writer sees, in its canonical order.
pub struct Story {
    position_tol_m: f64,
    angle_tol_rad: f64,
    settle_by_ns: i64,
    /// Whether the last truth was within Eq. 7 (None before the first).
    within: Option<bool>,
    deadline_told: bool,
    next_progress_ns: i64,
    phase: Option<GncPhase>,
    /// Per event group and index: the subject's repeats.
    folds: BTreeMap<(u32, u32), Fold>,
    lines: Vec<Line>,
}

/// The folding group of an event kind: a contact's begin and end are one subject.
fn group(kind: u32) -> u32 {
    if kind == EventKind::ContactEnd as u32 {
        EventKind::ContactBegin as u32
    } else {
        kind
    }
}

fn level_of(kind: u32) -> Level {
    match EventKind::from_u32(kind) {
        Some(EventKind::CommandRejected | EventKind::Intruder) => Level::Error,
        Some(EventKind::ContactEnd | EventKind::IntegrationStats | EventKind::FaultEnd) => {
            Level::Info
        }
        _ => Level::Warn,
    }
}

/// What an event is about, from its sentence: the pair of a contact (`a / b`), else what
/// comes before the first colon (a joint, a base axis).
fn subject(kind: u32, text: &str) -> String {
    let contact = [EventKind::ContactBegin as u32, EventKind::ContactEnd as u32];
    let s = if contact.contains(&kind) {
        let rest = text.split_once(": ").map_or(text, |(_, r)| r);
        let rest = rest.split(',').next().unwrap_or(rest);
        rest.split(" after ").next().unwrap_or(rest)
    } else {
        text.split(':').next().unwrap_or(text)
    };
    s.trim().to_string()
}

/// What events of a kind are, in the plural.
fn plural(kind: u32) -> &'static str {
    match EventKind::from_u32(kind) {
        Some(EventKind::JointEffortSaturated) => "effort saturations",
        Some(EventKind::BaseForceSaturated) => "base force saturations",
        Some(EventKind::BaseTorqueSaturated) => "base torque saturations",
        Some(EventKind::JointPositionLimit) => "position limit hits",
        Some(EventKind::JointVelocityLimit) => "rate limit hits",
        Some(EventKind::CommandRejected) => "rejected commands",
        Some(EventKind::DeadlineMiss) => "deadline misses",
        Some(EventKind::Intruder) => "intruders",
        _ => "events",
    }
}

fn cm(m: f64) -> String {
    format!("{:.3} cm", m * 100.0)
}

impl Story {
    /// The story of a run of `scenario`.
    pub fn new(scenario: &Scenario) -> Story {
        let sp = &scenario.spec.success;
        Story::with_criteria(sp.position_m, sp.attitude_deg.to_radians(), sp.settle_by_s)
    }

    /// The story of a run judged by Eq. 7 with these tolerances [m], [rad] and deadline [s].
    pub fn with_criteria(position_tol_m: f64, angle_tol_rad: f64, settle_by_s: f64) -> Story {
        Story {
            position_tol_m,
            angle_tol_rad,
            settle_by_ns: (settle_by_s * 1e9).round() as i64,
            within: None,
            deadline_told: false,
            next_progress_ns: PROGRESS_EVERY_NS,
            phase: None,
            folds: BTreeMap::new(),
            lines: Vec::new(),
        }
    }

    fn say(&mut self, t_ns: i64, level: Level, name: &'static str, text: String) {
        self.lines.push(Line {
            t_ns,
            level,
            name,
            text,
        });
    }

    /// One tick's truth: Eq. 7 met or lost, its deadline, progress.
    pub fn truth(&mut self, t: &Truth) {
        let t_ns = t.header.t_ns;
        let e = PoseError {
            axial: t.ee_error_axial_m,
            normal: t.ee_error_normal_m,
            angle: t.ee_error_attitude_rad,
        };
        let (p, a) = (e.position(), e.angle);
        let within = p < self.position_tol_m && a < self.angle_tol_rad;
        let (pt, at) = (self.position_tol_m, self.angle_tol_rad);
        // Made only for a line: most ticks tell nothing.
        let errors = || {
            format!(
                "position error {} ({} {}), attitude error {:.2} deg ({} {:.2} deg)",
                cm(p),
                if p < pt { "<" } else { ">=" },
                cm(pt),
                a.to_degrees(),
                if a < at { "<" } else { ">=" },
                at.to_degrees()
            )
        };
        let late = t_ns > self.settle_by_ns;
        match (self.within, within) {
            (Some(false) | None, true) => self.say(
                t_ns,
                Level::Info,
                "mission",
                format!("Eq. 7 met: {}", errors()),
            ),
            (Some(true), false) => {
                let (level, then) = if late {
                    (Level::Error, "; past its deadline, the run fails it")
                } else {
                    (Level::Warn, "")
                };
                self.say(
                    t_ns,
                    level,
                    "mission",
                    format!("Eq. 7 lost: {}{then}", errors()),
                );
            }
            _ => {}
        }
        self.within = Some(within);
        if late && !self.deadline_told {
            self.deadline_told = true;
            let by = self.settle_by_ns as f64 * 1e-9;
            if within {
                self.say(
                    t_ns,
                    Level::Info,
                    "mission",
                    format!("Eq. 7's deadline ({by:.2} s) passed within it: it must now hold to the end"),
                );
            } else {
                self.say(
                    t_ns,
                    Level::Error,
                    "mission",
                    format!("Eq. 7 not met by its deadline {by:.2} s: {}", errors()),
                );
            }
        }
        if t_ns >= self.next_progress_ns {
            while self.next_progress_ns <= t_ns {
                self.next_progress_ns += PROGRESS_EVERY_NS;
            }
            let s = t_ns as f64 * 1e-9;
            let text = format!("t = {s:.0} s: {}", errors());
            self.say(t_ns, Level::Info, "mission", text);
        }
    }

    /// The flight software's telemetry: a phase change. `grasp_s`: when every finger
    /// touched the target, from the truth (None: not yet, or no capture phase).
    pub fn telemetry(&mut self, t: &Telemetry, grasp_s: Option<f64>) {
        let phase = GncPhase::from_u32(t.phase).unwrap_or(GncPhase::Unknown);
        if self.phase == Some(phase) || (self.phase.is_none() && phase == GncPhase::Unknown) {
            self.phase = Some(phase);
            return;
        }
        self.phase = Some(phase);
        let mut text = format!("phase: {}", phase.describe());
        if phase == GncPhase::Grasped {
            if let Some(g) = grasp_s {
                text += &format!(" (every finger on the target since {g:.2} s)");
            }
        }
        self.say(t.header.t_ns, Level::Info, "gnc", text);
    }

    /// An event of the plant or of the lockstep loop, at `t_ns` (its tick's time).
    pub fn event(&mut self, e: &Event, t_ns: i64) {
        let text = name_str(&e.text);
        let key = (group(e.kind), e.index);
        if e.kind == EventKind::IntegrationStats as u32 {
            self.say(t_ns, Level::Info, "plant", format!("integrator: {text}"));
            return;
        }
        let begin = e.kind == EventKind::ContactBegin as u32;
        match self.folds.get_mut(&key) {
            Some(f) if t_ns - f.last_ns <= FOLD_NS => {
                if f.count == 0 {
                    f.since_ns = t_ns;
                }
                f.count += 1;
                f.begins += begin as u64;
                f.last_began = begin;
                f.last_ns = t_ns;
            }
            _ => {
                self.folds.insert(
                    key,
                    Fold {
                        subject: subject(e.kind, &text),
                        last_ns: t_ns,
                        count: 0,
                        since_ns: t_ns,
                        begins: 0,
                        last_began: begin,
                    },
                );
                self.say(t_ns, level_of(e.kind), "plant", text);
            }
        }
    }

    /// The end of tick `t_ns`: the folds quiet for [`FOLD_NS`], or kept on for
    /// [`FOLD_REPORT_NS`], are told.
    pub fn tick_done(&mut self, t_ns: i64) {
        self.tell_folds(t_ns, false);
    }

    fn tell_folds(&mut self, t_ns: i64, all: bool) {
        let mut told = Vec::new();
        for (&(kind, _), f) in self.folds.iter_mut() {
            let quiet = t_ns - f.last_ns > FOLD_NS;
            let long = t_ns - f.since_ns >= FOLD_REPORT_NS;
            if f.count == 0 || !(all || quiet || long) {
                continue;
            }
            let (from, to) = (f.since_ns as f64 * 1e-9, f.last_ns as f64 * 1e-9);
            let span = format!(
                "from {from:.2} s to {to:.2} s, each within {:.1} s of the one before",
                FOLD_NS as f64 * 1e-9
            );
            let text = if kind == EventKind::ContactBegin as u32 {
                let now = match (quiet, f.last_began) {
                    (false, _) => "still chattering".to_string(),
                    (true, true) => format!("touching since {to:.2} s"),
                    (true, false) => format!("apart since {to:.2} s"),
                };
                format!(
                    "{}: contact chatter: {} more begins and {} more ends {span}; {now}",
                    f.subject,
                    f.begins,
                    f.count - f.begins
                )
            } else {
                let going = if quiet { "" } else { "; still going" };
                format!(
                    "{}: {} more {} {span}{going}",
                    f.subject,
                    f.count,
                    plural(kind)
                )
            };
            told.push((level_of(kind), text));
            f.count = 0;
            f.begins = 0;
            f.since_ns = t_ns;
        }
        for (level, text) in told {
            self.say(t_ns, level, "plant", text);
        }
    }

    /// The End at `t_ns` (`text` its reason): what is still folded, then the end.
    pub fn end(&mut self, t_ns: i64, completed: bool, text: String) {
        self.tell_folds(t_ns, true);
        let level = if completed { Level::Info } else { Level::Error };
        self.say(t_ns, level, "plant", text);
    }

    /// The verdict at `t_ns`, from the run's summary: PASS at INFO, FAIL at ERROR with
    /// what failed.
    pub fn verdict(&mut self, t_ns: i64, v: &Verdict) {
        let by = self.settle_by_ns as f64 * 1e-9;
        let mut why = Vec::new();
        if !v.completed {
            why.push("the run did not complete".to_string());
        }
        match v.settle_time_s {
            Some(t) if t <= by => {
                why.push(format!("Eq. 7 met from {t:.2} s (by {by:.2} s) to the end"))
            }
            Some(t) => why.push(format!(
                "Eq. 7 met only from {t:.2} s, after its deadline {by:.2} s"
            )),
            None => why.push("Eq. 7 not met at the end".to_string()),
        }
        if let Some(g) = v.grasp {
            let detected = g.detected_s.map_or(String::new(), |d| {
                format!(", detected by the flight software at {d:.2} s")
            });
            why.push(match g.grasp_s {
                Some(t) if g.held => format!("grasped at {t:.2} s{detected} and held"),
                Some(t) => format!("grasped at {t:.2} s{detected}, then lost"),
                None => "no grasp".to_string(),
            });
            why.push(format!(
                "stack rate {:.3} deg/s at the end",
                g.stack_rate_deg_s
            ));
        }
        let (level, word) = if v.success {
            (Level::Info, "PASS")
        } else {
            (Level::Error, "FAIL")
        };
        self.say(
            t_ns,
            level,
            "mission",
            format!("verdict: {word}: {}", why.join("; ")),
        );
    }

    /// A line of the recorder's own (a mesh it could not show).
    pub fn recorder(&mut self, t_ns: i64, level: Level, text: String) {
        self.say(t_ns, level, "recorder", text);
    }

    /// A line told by `name` (the launcher, say).
    pub fn say_as(&mut self, t_ns: i64, level: Level, name: &'static str, text: String) {
        self.say(t_ns, level, name, text);
    }

    /// The lines told since the last call, in order.
    pub fn drain(&mut self) -> std::vec::Drain<'_, Line> {
        self.lines.drain(..)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacehil_interface::{Header, Kind};

    fn event(kind: EventKind, index: u32, t_ns: i64, text: &str) -> Event {
        let mut e = Event {
            header: Header::new(Kind::Event, "", 7, 0, t_ns),
            kind: kind as u32,
            index,
            value: 0.0,
            limit: 0.0,
            text: [0; 96],
        };
        e.text[..text.len()].copy_from_slice(text.as_bytes());
        e
    }

    const MS: i64 = 1_000_000;

    #[test]
    fn a_pair_s_chatter_is_one_line_then_one_count_and_other_subjects_keep_theirs() {
        let mut s = Story::with_criteria(0.05, 0.087, 45.0);
        let pair = "contact began: finger_left / target/post, approaching at 1.00 mm/s";
        let end =
            "contact ended: finger_left / target/post after 0.010 s, peak normal force 2.00 N";
        // Begin, end, begin, ... every 20 ms for 1 s: 50 events, the last an end.
        for k in 0..50 {
            let (kind, text) = if k % 2 == 0 {
                (EventKind::ContactBegin, pair)
            } else {
                (EventKind::ContactEnd, end)
            };
            let t = 46_000 * MS + k * 20 * MS;
            s.event(&event(kind, 0, t, text), t);
            // Another pair and a joint limit in between: subjects of their own.
            if k == 10 {
                let other = "contact began: finger_right / target/post, approaching at 2.00 mm/s";
                s.event(&event(EventKind::ContactBegin, 1, t, other), t);
                let limit = "joint3: position 1.2000 rad beyond its limit 1.1000";
                s.event(&event(EventKind::JointPositionLimit, 2, t, limit), t);
            }
            s.tick_done(t);
        }
        let told: Vec<Line> = s.drain().collect();
        assert_eq!(told.len(), 3, "{told:?}");
        assert!(told[0].text.starts_with("contact began: finger_left"));
        assert_eq!(told[0].level, Level::Warn);
        assert!(told[1].text.starts_with("contact began: finger_right"));
        assert!(told[2].text.starts_with("joint3: position"));
        // Quiet for more than 0.5 s: the fold is told once, with its counts.
        let last = 46_000 * MS + 49 * 20 * MS;
        s.tick_done(last + 500 * MS);
        assert_eq!(s.drain().count(), 0, "not quiet for more than 0.5 s yet");
        s.tick_done(last + 510 * MS);
        let told: Vec<Line> = s.drain().collect();
        assert_eq!(told.len(), 1, "{told:?}");
        let t = &told[0].text;
        assert!(
            t.starts_with("finger_left / target/post: contact chatter: 24 more begins and 25 more ends from 46.02 s to 46.98 s"),
            "{t}"
        );
        assert!(t.ends_with("apart since 46.98 s"), "{t}");
        // A new onset after the quiet has its own line again.
        let t2 = last + 2_000 * MS;
        s.event(&event(EventKind::ContactBegin, 0, t2, pair), t2);
        assert_eq!(s.drain().count(), 1);
    }

    #[test]
    fn eq7_is_told_when_met_and_lost_and_its_deadline_when_passed() {
        let mut s = Story::with_criteria(0.05, 0.087, 2.0);
        let mut truth = Truth::empty(7);
        for (k, e) in [0.2, 0.04, 0.03, 0.06, 0.04, 0.04, 0.07]
            .into_iter()
            .enumerate()
        {
            truth.header.t_ns = k as i64 * 500 * MS;
            truth.ee_error_axial_m = e;
            s.truth(&truth);
        }
        let told: Vec<(Level, String)> = s.drain().map(|l| (l.level, l.text)).collect();
        let heads: Vec<&str> = told
            .iter()
            .map(|(_, t)| &t[..t.find(':').unwrap()])
            .collect();
        assert_eq!(
            heads,
            [
                "Eq. 7 met",
                "Eq. 7 lost",
                "Eq. 7 met",
                "Eq. 7's deadline (2.00 s) passed within it",
                "Eq. 7 lost"
            ],
            "{told:?}"
        );
        assert_eq!(told[1].0, Level::Warn);
        assert_eq!(
            told[4].0,
            Level::Error,
            "lost past the deadline: the run fails"
        );
    }

    #[test]
    fn subjects_name_the_pair_or_the_joint() {
        let b = EventKind::ContactBegin as u32;
        let e = EventKind::ContactEnd as u32;
        let s = "contact began: finger_left / target, approaching at 1.20 mm/s";
        assert_eq!(subject(b, s), "finger_left / target");
        let s = "contact ended: finger_left / target after 0.020 s, peak normal force 2.00 N";
        assert_eq!(subject(e, s), "finger_left / target");
        let l = EventKind::JointPositionLimit as u32;
        assert_eq!(
            subject(l, "joint3: position 1.2 rad beyond its limit 1.1"),
            "joint3"
        );
    }
}
