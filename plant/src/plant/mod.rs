//! The plant: servicer multibody (rigid or with flexible links) + tumbling target +
//! reference orbit, integrated with a fixed step in frame O; actuator saturation, joint
//! limits, disturbances, sensors.
//!
//! Integration: target and orbit always by RK4. The servicer by RK4 when every link is
//! rigid, and by implicit generalized-alpha ([`crate::generalized_alpha`]) when a link is
//! flexible: the beam modes reach kHz, which explicit RK4 could carry only with a step
//! ~20x smaller for the whole run, and a trapezoidal rule would keep forever (it damps
//! nothing above 1/dt, so the unresolved modes would ring into the joint sensors).
//!
//! Joints: the model integrated has the robot's joints (the interface's, in URDF order)
//! and, for flexible links, the elastic joints between beam segments. Commands,
//! measurements and the truth's joint arrays cover the robot's joints only.
//!
//! State: servicer `(q_B->O, r0, qm, u)` in SPART coordinates relative to O, target
//! `(q_T->O, omega_T)` (its CoM is O's origin by definition), reference orbit `(r, r', th,
//! th')`. Time is integer nanoseconds, `t_ns = step * dt_ns`.

use nalgebra::{DVector, Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use spacehil_config::{Integrator, Scenario, Seg, WrenchFrame};
use spacehil_interface::{
    Command, Event, EventKind, Header, Kind, Measurement, Truth, CONTACT_BODY_TARGET, MAX_CONTACTS,
    MAX_JOINTS,
};
use spacehil_multibody as mb;

use crate::contact::{Contact, TargetMotion, TargetWrench};
use crate::generalized_alpha::{self as ga, Workspace};
use crate::orbit::{gravity_gradient_torque, tidal_acceleration, OrbitState};
use crate::rng::stream;
use crate::sensors::Channel;
use crate::PlantError;
use mb::rpy_deg;
use spacehil_mission::{CaptureTask, PoseError};

mod build;
mod dynamics;
mod state;
mod step;
mod truth;

use state::*;

/// The integrated state.
#[derive(Clone, Debug)]
pub struct PlantState {
    /// Base attitude B -> O (unit quaternion; renormalised after each step).
    pub base_quat: Quaternion<f64>,
    /// Base CoM in O [m].
    pub r0: Vector3<f64>,
    pub qm: DVector<f64>,
    /// `u = [omega_B; r0_dot_O; um]`.
    pub u: mb::GenVelocity,
    /// Target attitude T -> O.
    pub target_quat: Quaternion<f64>,
    /// Target angular velocity (inertial), in T [rad/s].
    pub target_omega: Vector3<f64>,
    /// Target CoM position and velocity in O [m], [m/s]: zero unless contact pushes it.
    pub target_position: Vector3<f64>,
    pub target_velocity: Vector3<f64>,
    /// What contact with the target has given the servicer so far, integrated with the
    /// state (so it is the momentum the integrator exchanged): impulse [N s] and angular
    /// impulse about the base CoM [N m s], in O.
    pub contact_impulse: Vector3<f64>,
    pub contact_angular_impulse: Vector3<f64>,
    pub orbit: OrbitState,
}

#[derive(Clone, Debug)]
struct Deriv {
    base_quat: Quaternion<f64>,
    r0: Vector3<f64>,
    qm: DVector<f64>,
    u: DVector<f64>,
    target_quat: Quaternion<f64>,
    target_omega: Vector3<f64>,
    target_position: Vector3<f64>,
    target_velocity: Vector3<f64>,
    contact_impulse: Vector3<f64>,
    contact_angular_impulse: Vector3<f64>,
    orbit: OrbitState,
}

/// A disturbance wrench, resolved.
#[derive(Clone, Debug)]
struct Disturbance {
    link: mb::LinkId,
    body_frame: bool,
    force: Vector3<f64>,
    torque: Vector3<f64>,
    start_ns: i64,
    end_ns: i64,
}

/// Per-joint limits in force.
#[derive(Clone, Copy, Debug)]
struct JointLimit {
    effort: f64,
    lower: f64,
    upper: f64,
    velocity: f64,
}

/// The sensor suite.
#[derive(Clone, Debug)]
struct Sensors {
    joint_encoders: Channel,
    joint_rates: Channel,
    star_tracker: Channel,
    gyro: Channel,
    base_position: Channel,
    base_velocity: Channel,
    target_position: Channel,
    target_attitude: Channel,
}

/// Everything the derivative needs: the model, its workspace, parameters, held command.
struct Dynamics {
    model: mb::Model,
    data: mb::Data,
    cfg: mb::Configuration,
    tau: mb::GenForce,
    ext: Vec<mb::LinkWrench>,
    mu: f64,
    theta0: f64,
    orbit_dynamics: bool,
    target_mass: f64,
    target_inertia: Matrix3<f64>,
    target_inertia_inv: Matrix3<f64>,
    contact: Option<Contact>,
    /// Some pair touches or could within the step: evaluate contact forces.
    contact_near: bool,
    /// Contact force and torque (about its CoM) on the target, in O, of the last
    /// servicer derivative.
    target_contact_force_o: Vector3<f64>,
    target_contact_torque_o: Vector3<f64>,
    limits: Vec<JointLimit>,
    position_limits: bool,
    velocity_limits: bool,
    limit_k: f64,
    limit_c: f64,
    brake_c: f64,
    disturbances: Vec<Disturbance>,
    /// Model joint index of each robot (interface) joint.
    iface: Vec<usize>,
    elastic: Vec<mb::ElasticJoint>,
    flex_links: Vec<mb::FlexLink>,
    held_effort: [f64; MAX_JOINTS],
    held_force_b: Vector3<f64>,
    held_torque_b: Vector3<f64>,
}

/// The simulated world.
pub struct Plant {
    dy: Dynamics,
    /// The robot as the interface and the flight software see it (rigid).
    robot: mb::Model,
    integrator: Integrator,
    /// The generalized-alpha integrator's workspace (coefficients, pseudo-accelerations,
    /// the factored iteration matrix, counts).
    alpha: Workspace,
    state: PlantState,
    tmp: PlantState,
    k: [Deriv; 4],
    dt_ns: u64,
    steps_per_control: u64,
    base_force_max: f64,
    base_torque_max: f64,
    ee_link: mb::LinkId,
    sensors: Sensors,
    step: u64,
    tick: u64,
    in_position_limit: Vec<bool>,
    in_velocity_limit: Vec<bool>,
    events: Vec<Event>,
    event_count: u64,
    truth: Truth,
    measurement: Measurement,
    run_id: [u8; 32],
    /// The desired end-effector pose relative to the target.
    task: CaptureTask,
    /// A contact pair touches or could touch within the next plant step: sub-step it.
    contact_near: bool,
    /// The true end-effector pose error of the last published tick.
    ee_error: PoseError,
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

    /// The robot as the interface sees it: its joints are the commanded and measured ones.
    pub fn robot(&self) -> &mb::Model {
        &self.robot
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

    /// The servicer's integrator.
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

    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Newton iteration counts of the generalized-alpha steps.
    pub fn integrator_stats(&self) -> ga::Stats {
        self.alpha.stats()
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

    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Replaces the state (tests, replay); generalized-alpha restarts from it.
    pub fn set_state(&mut self, s: &PlantState) {
        self.state.clone_from(s);
        self.alpha.started = false;
    }

    /// Current control tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulation time [ns].
    pub fn t_ns(&self) -> i64 {
        (self.step * self.dt_ns) as i64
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

    /// Limit events since the start.
    pub fn event_count(&self) -> u64 {
        self.event_count
    }

    pub fn steps_per_control(&self) -> u64 {
        self.steps_per_control
    }

    pub(super) fn push_event(&mut self, kind: EventKind, index: usize, value: f64, limit: f64) {
        self.event_count += 1;
        if self.events.len() < self.events.capacity() {
            self.events.push(Event {
                header: Header {
                    run_id: self.run_id,
                    ..Header::new(
                        Kind::Event,
                        "",
                        self.robot.n_joints(),
                        self.tick,
                        self.t_ns(),
                    )
                },
                kind: kind as u32,
                index: index as u32,
                value,
                limit,
                text: [0; 96],
            });
        }
    }
}

pub(super) fn quat_xyzw(q: &Quaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

pub(super) fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}
