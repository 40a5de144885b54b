//! The plant: servicer multibody (rigid or with flexible links) + tumbling target +
//! reference orbit, integrated in frame O (adaptive steps that end on every tick, sensor
//! sample and disturbance edge, or a fixed step); actuator saturation, joint limits,
//! disturbances, sensors.
//!
//! A plant step is a pipeline of stages, one file each: [`crate::dynamics`] (the state
//! derivative), [`crate::integrator`] (Dormand-Prince or Bogacki-Shampine with step control, RK4,
//! or generalized-alpha, chosen by the scenario),
//! [`crate::step`] (command hold, contact sub-steps, limit and contact events),
//! [`crate::sensors`] and [`crate::truth`]; [`crate::from_scenario`] makes the plant of a scenario.
//!
//! Joints: the model integrated has the robot's joints (the interface's, in URDF order)
//! and, for flexible links, the elastic joints between beam segments. Commands,
//! measurements and the truth's joint arrays cover the robot's joints only.
//!
//! State: see [`crate::state`]. Time is integer nanoseconds.

use nalgebra::Vector3;
use spacehil_config::Integrator as Method;
use spacehil_interface::{write_text, Event, EventKind, Header, Kind, Measurement, Truth};
use spacehil_mission::PoseError;
use spacehil_multibody as mb;

use crate::contact::Contact;
use crate::dynamics::Dynamics;
use crate::error_estimate::ErrorEstimate;
use crate::integrator::{AdaptiveStats, Integrator, Stats};
use crate::model::PlantModel;
use crate::sensors::Suite;
use crate::state::PlantState;

/// The simulated world: its fixed description ([`PlantModel`]) and what changes as it
/// runs.
pub struct Plant {
    pub(crate) dy: Dynamics,
    /// What the plant is, fixed once built.
    pub(crate) plant_model: PlantModel,
    /// The integrator carrying out the model's method.
    pub(crate) integrator: Box<dyn Integrator>,
    /// The end-effector's estimated global error (with an adaptive integrator).
    pub(crate) error_estimate: Option<ErrorEstimate>,
    /// Control periods the adaptive integrator left to the fixed step (contact near).
    pub(crate) fixed_periods: u64,
    /// With `run.error_reference`: the same plant at a tenth of the tolerance, stepped
    /// under the same commands, and the end-effector's distance to it.
    pub(crate) reference: Option<Box<Plant>>,
    pub(crate) reference_error: spacehil_mission::ReferenceError,
    pub(crate) state: PlantState,
    pub(crate) sensors: Suite,
    /// The faults active at the last published tick (bit i: `[[faults]]` entry i).
    pub(crate) faults_active: u64,
    /// When each `[[faults]]` entry is active, and the actuator faults among them.
    pub(crate) fault_schedule: crate::faults::FaultSchedule,
    pub(crate) actuator_faults: Vec<crate::faults::ActuatorFault>,
    /// Simulation time [ns].
    pub(crate) t_ns: i64,
    pub(crate) tick: u64,
    pub(crate) in_position_limit: Vec<bool>,
    pub(crate) in_velocity_limit: Vec<bool>,
    pub(crate) events: Vec<Event>,
    pub(crate) limit_count: u64,
    pub(crate) truth: Truth,
    pub(crate) measurement: Measurement,
    pub(crate) run_id: [u8; 32],
    /// A contact pair touches or could touch within the next plant step: sub-step it.
    pub(crate) contact_near: bool,
    /// The true end-effector pose error of the last published tick.
    pub(crate) ee_error: PoseError,
    /// Ticks published with more contacts than the truth carries.
    pub(crate) contact_ticks_cut: u64,
}

impl Plant {
    /// Stamps every message the plant produces with `run_id`.
    pub fn set_run_id(&mut self, run_id: &str) {
        self.run_id = spacehil_interface::name_bytes(run_id);
        self.truth.header.run_id = self.run_id;
        self.measurement.header.run_id = self.run_id;
    }

    /// The model the plant integrates: the robot plus, for flexible links, the elastic
    /// joints between beam segments.
    pub fn model(&self) -> &mb::Model {
        &self.dy.model
    }

    /// What the plant is, fixed once built.
    pub fn plant_model(&self) -> &PlantModel {
        &self.plant_model
    }

    /// The robot as the interface sees it: its joints are the commanded and measured ones.
    pub fn robot(&self) -> &mb::Model {
        &self.plant_model.robot
    }

    /// Model joint index of each robot joint.
    pub fn robot_joint_indices(&self) -> &[usize] {
        &self.dy.iface
    }

    /// The elastic joints of the flexible links (empty when every link is rigid).
    pub fn elastic_joints(&self) -> &[mb::ElasticJoint] {
        &self.dy.elastic
    }

    pub fn flex_links(&self) -> &[mb::FlexLink] {
        &self.dy.flex_links
    }

    /// What contact with the target has given the servicer so far: impulse [N s] and
    /// angular impulse about the base CoM [N m s], in O.
    pub fn contact_impulse(&self) -> (Vector3<f64>, Vector3<f64>) {
        (
            self.state.contact_impulse,
            self.state.contact_angular_impulse,
        )
    }

    /// Whether the next plant step will be sub-stepped for contact.
    pub fn contact_near(&self) -> bool {
        self.contact_near
    }

    /// The contact model, with its statistics so far (None without `[contact]`).
    pub fn contact(&self) -> Option<&Contact> {
        self.dy.contact.as_ref()
    }

    /// The scenario's integration method (its default resolved).
    pub fn integrator(&self) -> Method {
        self.plant_model.method
    }

    /// Iteration counts of the integrator (the generalized-alpha steps' Newton loops).
    pub fn integrator_stats(&self) -> Stats {
        self.integrator.stats()
    }

    /// The adaptive integrator's name, for people (None for a fixed-step method).
    pub fn adaptive_name(&self) -> Option<&'static str> {
        self.integrator.adaptive_stats().map(|(name, _)| name)
    }

    /// What the adaptive integrator did so far (None for a fixed-step method).
    pub fn adaptive_stats(&self) -> Option<AdaptiveStats> {
        self.integrator.adaptive_stats().map(|(_, st)| st)
    }

    /// The adaptive integrator's statistics so far, for the run summary (None for a
    /// fixed-step method).
    pub fn integration_summary(&self) -> Option<spacehil_mission::IntegrationSummary> {
        let (name, st) = self.integrator.adaptive_stats()?;
        Some(spacehil_mission::IntegrationSummary {
            method: name.to_string(),
            steps: st.steps,
            rejected: st.rejected,
            evaluations: st.evaluations,
            smallest_step_s: st.smallest_step_ns as f64 * 1e-9,
            smallest_step_at_s: st.smallest_step_at_ns as f64 * 1e-9,
            largest_step_s: st.largest_step_ns as f64 * 1e-9,
            fixed_periods: self.fixed_periods,
            forced: st.forced,
            reference: self.reference.as_ref().map(|_| self.reference_error),
            ee_error_estimate_m: self.ee_error_estimate().map_or(0.0, |e| e.0),
            ee_error_estimate_rad: self.ee_error_estimate().map_or(0.0, |e| e.1),
        })
    }

    /// The end-effector's estimated global error so far, position [m] and angle [rad]
    /// (see [`crate::error_estimate`]; None for a fixed-step method).
    pub fn ee_error_estimate(&self) -> Option<(f64, f64)> {
        self.error_estimate
            .as_ref()
            .map(|e| (e.position_m, e.angle_rad))
    }

    /// Kinetic plus elastic energy of the servicer at the current state [J] (without the
    /// orbit's potential).
    pub fn state_energy(&mut self) -> f64 {
        let dy = &mut self.dy;
        dy.set_configuration(&self.state);
        let mom = mb::system_momentum(&dy.model, &mut dy.data, &dy.cfg, &self.state.u);
        mom.kinetic_energy + self.elastic_energy()
    }

    /// Elastic energy of all flexible links [J].
    pub fn elastic_energy(&self) -> f64 {
        let qm = self.state.qm.as_slice();
        self.dy
            .flex_links
            .iter()
            .map(|l| mb::elastic_energy(&self.dy.elastic, l, qm))
            .sum()
    }

    /// Ticks published with more contact points touching than the truth carries
    /// (`MAX_CONTACTS`; the first ones, in pair order, are kept).
    pub fn contact_ticks_cut(&self) -> u64 {
        self.contact_ticks_cut
    }

    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Replaces the state (tests, replay); generalized-alpha restarts from it.
    pub fn set_state(&mut self, s: &PlantState) {
        self.state.clone_from(s);
        self.integrator.restart();
        if let Some(r) = &mut self.reference {
            r.set_state(s);
        }
    }

    /// Current control tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulation time [ns].
    pub fn t_ns(&self) -> i64 {
        self.t_ns
    }

    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    pub fn measurement(&self) -> &Measurement {
        &self.measurement
    }

    /// The true end-effector pose error at the current tick.
    pub fn ee_error(&self) -> &PoseError {
        &self.ee_error
    }

    /// Limit events of the last control period.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Limit events (saturations, joint limits) since the start; contacts not counted.
    pub fn limit_count(&self) -> u64 {
        self.limit_count
    }

    pub fn steps_per_control(&self) -> u64 {
        self.plant_model.steps_per_control
    }

    /// Records an event at `t_ns` with a sentence for people (allocation-free). Limit
    /// events are counted in the truth's `limit_events`; contact and fault events are not.
    pub(crate) fn push_event(
        &mut self,
        kind: EventKind,
        index: usize,
        value: f64,
        limit: f64,
        t_ns: i64,
    ) {
        if !matches!(
            kind,
            EventKind::ContactBegin
                | EventKind::ContactEnd
                | EventKind::FaultBegin
                | EventKind::FaultEnd
        ) {
            self.limit_count += 1;
        }
        if self.events.len() < self.events.capacity() {
            let mut event = Event {
                header: Header {
                    run_id: self.run_id,
                    ..Header::new(
                        Kind::Event,
                        "",
                        self.plant_model.robot.n_joints(),
                        self.tick,
                        t_ns,
                    )
                },
                kind: kind as u32,
                index: index as u32,
                value,
                limit,
                text: [0; 96],
            };
            self.describe(&mut event.text, kind, index, value, limit);
            self.events.push(event);
        }
    }

    /// An event as a sentence, with names and units.
    fn describe(&self, out: &mut [u8], kind: EventKind, index: usize, value: f64, limit: f64) {
        const AXES: [&str; 3] = ["x", "y", "z"];
        let joint = self.plant_model.robot.joints().get(index);
        let name = joint.map_or("?", |j| j.name.as_str());
        let prismatic = joint.is_some_and(|j| j.joint_type == mb::JointType::Prismatic);
        let (effort, position) = if prismatic {
            ("N", "m")
        } else {
            ("N m", "rad")
        };
        let axis = AXES.get(index).copied().unwrap_or("?");
        let pair = self
            .dy
            .contact
            .as_ref()
            .and_then(|c| c.pair_names().get(index))
            .map_or(("?", "?"), |(a, b)| (a.as_str(), b.as_str()));
        match kind {
            EventKind::JointEffortSaturated => write_text(
                out,
                format_args!("{name}: effort {value:.3} {effort} saturated at {limit:.3} {effort}"),
            ),
            EventKind::BaseForceSaturated => write_text(
                out,
                format_args!("base force {axis}: {value:.3} N saturated at {limit:.3} N"),
            ),
            EventKind::BaseTorqueSaturated => write_text(
                out,
                format_args!("base torque {axis}: {value:.3} N m saturated at {limit:.3} N m"),
            ),
            EventKind::JointPositionLimit => write_text(
                out,
                format_args!("{name}: position {value:.4} {position} beyond its limit {limit:.4}"),
            ),
            EventKind::JointVelocityLimit => write_text(
                out,
                format_args!("{name}: rate {value:.4} {position}/s beyond its limit {limit:.4}"),
            ),
            EventKind::ContactBegin => write_text(
                out,
                format_args!(
                    "contact began: {} / {}, approaching at {:.2} mm/s",
                    pair.0,
                    pair.1,
                    value * 1e3
                ),
            ),
            EventKind::ContactEnd => write_text(
                out,
                format_args!(
                    "contact ended: {} / {} after {limit:.3} s, peak normal force {value:.2} N",
                    pair.0, pair.1
                ),
            ),
            EventKind::FaultBegin => {
                let label = self.fault_schedule.get(index).map_or("?", |f| f.0);
                if limit < 0.0 {
                    write_text(
                        out,
                        format_args!("fault {index} began: {label}, to the end"),
                    )
                } else {
                    write_text(
                        out,
                        format_args!("fault {index} began: {label}, until {limit:.3} s"),
                    )
                }
            }
            EventKind::FaultEnd => {
                let label = self.fault_schedule.get(index).map_or("?", |f| f.0);
                write_text(out, format_args!("fault {index} ended: {label}"))
            }
            EventKind::CommandRejected
            | EventKind::DeadlineMiss
            | EventKind::IntegrationStats
            | EventKind::Intruder => {}
        }
    }
}
