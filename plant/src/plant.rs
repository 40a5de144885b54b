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

impl Deriv {
    fn zeros(n: usize) -> Self {
        Self {
            base_quat: Quaternion::new(0.0, 0.0, 0.0, 0.0),
            r0: Vector3::zeros(),
            qm: DVector::zeros(n),
            u: DVector::zeros(6 + n),
            target_quat: Quaternion::new(0.0, 0.0, 0.0, 0.0),
            target_omega: Vector3::zeros(),
            target_position: Vector3::zeros(),
            target_velocity: Vector3::zeros(),
            contact_impulse: Vector3::zeros(),
            contact_angular_impulse: Vector3::zeros(),
            orbit: OrbitState {
                r: 0.0,
                r_dot: 0.0,
                theta: 0.0,
                theta_dot: 0.0,
            },
        }
    }
}

/// `out = s + h k`, in place.
fn add_scaled(out: &mut PlantState, s: &PlantState, k: &Deriv, h: f64) {
    out.contact_impulse = s.contact_impulse + k.contact_impulse * h;
    out.contact_angular_impulse = s.contact_angular_impulse + k.contact_angular_impulse * h;
    out.base_quat = s.base_quat + k.base_quat * h;
    out.r0 = s.r0 + k.r0 * h;
    out.qm.copy_from(&s.qm);
    out.qm.axpy(h, &k.qm, 1.0);
    out.u.as_vector_mut().copy_from(s.u.as_vector());
    out.u.as_vector_mut().axpy(h, &k.u, 1.0);
    out.target_quat = s.target_quat + k.target_quat * h;
    out.target_omega = s.target_omega + k.target_omega * h;
    out.target_position = s.target_position + k.target_position * h;
    out.target_velocity = s.target_velocity + k.target_velocity * h;
    out.orbit = s.orbit.add_scaled(&k.orbit, h);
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
    trap: Workspace,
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

/// `acc += w k`, in place.
fn accumulate(acc: &mut PlantState, k: &Deriv, w: f64) {
    acc.contact_impulse += k.contact_impulse * w;
    acc.contact_angular_impulse += k.contact_angular_impulse * w;
    acc.base_quat += k.base_quat * w;
    acc.r0 += k.r0 * w;
    acc.qm.axpy(w, &k.qm, 1.0);
    acc.u.as_vector_mut().axpy(w, &k.u, 1.0);
    acc.target_quat += k.target_quat * w;
    acc.target_omega += k.target_omega * w;
    acc.target_position += k.target_position * w;
    acc.target_velocity += k.target_velocity * w;
    acc.orbit = acc.orbit.add_scaled(&k.orbit, w);
}

fn quat_xyzw(q: &Quaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// `0.5 q (0, w)`.
#[inline]
fn quat_rate(q: &Quaternion<f64>, w: &Vector3<f64>) -> Quaternion<f64> {
    q * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5
}

/// `q exp(dtheta / 2)`: a body-frame error rotation applied to `q`.
fn perturb(q: &Quaternion<f64>, dtheta: &Vector3<f64>) -> Quaternion<f64> {
    (UnitQuaternion::new_unchecked(*q) * UnitQuaternion::new(*dtheta)).into_inner()
}

impl Plant {
    /// Builds the plant from a validated scenario: loads the robot, resolves joints and
    /// links by name (errors point at the scenario key), sets the initial state.
    pub fn new(scenario: &Scenario) -> Result<Plant, PlantError> {
        use Seg::Key as K;
        let spec = &scenario.spec;
        let robot = mb::Model::from_urdf_file(&scenario.robot_path)?;
        let (model, elastic, flex_links) = if spec.flex.is_empty() {
            (robot.clone(), Vec::new(), Vec::new())
        } else {
            let fm = crate::flex::build(scenario, &robot)?;
            (fm.model, fm.elastic, fm.links)
        };
        let iface: Vec<usize> = robot
            .joint_names()
            .map(|name| model.joint_id(name).expect("robot joints are kept").0)
            .collect();
        let n = robot.n_joints();
        if n > MAX_JOINTS {
            return Err(scenario
                .error_at(
                    &[K("run"), K("robot")],
                    format!("the robot has {n} joints; the interface carries at most {MAX_JOINTS}"),
                )
                .into());
        }
        let joint = |table: &str, name: &str| -> Result<mb::JointId, PlantError> {
            robot.joint_id(name).ok_or_else(|| {
                let names: Vec<&str> = robot.joint_names().collect();
                scenario
                    .error_at(
                        &[K("servicer"), K(table), K(name)],
                        format!(
                            "no joint of that name; the robot's joints are {}",
                            names.join(", ")
                        ),
                    )
                    .into()
            })
        };
        let to_si = |id: mb::JointId, v: f64| {
            if robot.joint(id).joint_type == mb::JointType::Prismatic {
                v
            } else {
                v.to_radians()
            }
        };
        let nm = model.n_joints();
        let mut qm = DVector::zeros(nm);
        for (name, v) in &spec.servicer.joint_positions {
            let id = joint("joint_positions", name)?;
            qm[iface[id.0]] = to_si(id, *v);
        }
        let mut um = DVector::zeros(nm);
        for (name, v) in &spec.servicer.joint_rates {
            let id = joint("joint_rates", name)?;
            um[iface[id.0]] = to_si(id, *v);
        }
        let o = &spec.orbit;
        let orbit = OrbitState::from_elements(
            o.mu_m3_s2,
            o.body_radius_m + o.perigee_altitude_m,
            o.eccentricity,
            o.true_anomaly_deg.to_radians(),
        );
        // O = LVLH at t = 0: positions carry over; LVLH-relative velocity gains w x rho.
        let omega_lvlh = Vector3::new(0.0, 0.0, orbit.theta_dot);
        let sv = &spec.servicer;
        let r0 = Vector3::from(sv.position_lvlh_m);
        let v0 = Vector3::from(sv.velocity_lvlh_m_s) + omega_lvlh.cross(&r0);
        let base_rot = rpy_deg(&sv.attitude_lvlh_rpy_deg);
        let base_quat = mb::quaternion_of(&base_rot).into_inner();
        let mut u = mb::GenVelocity::zeros(&model);
        u.set_base_angular(&Vector3::from(sv.angular_velocity_body_deg_s).map(f64::to_radians));
        u.set_base_linear(&v0);
        u.joints_mut().copy_from_slice(um.as_slice());
        let t = &spec.target;
        let principal = t.principal_inertia_kg_m2();
        let target_inertia = Matrix3::from_diagonal(&Vector3::from(principal));
        let state = PlantState {
            base_quat,
            r0,
            qm: qm.clone(),
            u,
            target_quat: mb::quaternion_of(&rpy_deg(&t.attitude_lvlh_rpy_deg)).into_inner(),
            target_omega: Vector3::from(t.angular_velocity_body_deg_s).map(f64::to_radians),
            target_position: Vector3::zeros(),
            target_velocity: Vector3::zeros(),
            contact_impulse: Vector3::zeros(),
            contact_angular_impulse: Vector3::zeros(),
            orbit,
        };
        let act = &spec.actuators;
        let mut limits = Vec::with_capacity(n);
        for j in robot.joints() {
            limits.push(JointLimit {
                effort: act.joint_effort_limit(&j.name, j.limits.effort),
                lower: j.limits.lower,
                upper: j.limits.upper,
                velocity: j.limits.velocity,
            });
        }
        for name in act.joint_effort_max_by_joint.keys() {
            if robot.joint_id(name).is_none() {
                return Err(scenario
                    .error_at(
                        &[K("actuators"), K("joint_effort_max_by_joint"), K(name)],
                        "no joint of that name",
                    )
                    .into());
            }
        }
        let mut disturbances = Vec::new();
        for (i, d) in spec.disturbances.iter().enumerate() {
            let link = model.link_id(&d.link).ok_or_else(|| {
                let names: Vec<&str> = model.links().iter().map(|l| l.name.as_str()).collect();
                PlantError::from(scenario.error_at(
                    &[K("disturbances"), Seg::Index(i), K("link")],
                    format!(
                        "no link \"{}\"; the robot's links are {}",
                        d.link,
                        names.join(", ")
                    ),
                ))
            })?;
            disturbances.push(Disturbance {
                link,
                body_frame: d.frame == WrenchFrame::Body,
                force: Vector3::from(d.force_n),
                torque: Vector3::from(d.torque_nm),
                start_ns: (d.start_s * 1e9).round() as i64,
                end_ns: d
                    .end_s
                    .map(|e| (e * 1e9).round() as i64)
                    .unwrap_or(i64::MAX),
            });
        }
        let named = spec.servicer.end_effector.as_deref();
        let ee_link = model.end_effector(named).ok_or_else(|| {
            PlantError::from(scenario.error_at(
                &[K("servicer"), K("end_effector")],
                format!("no link \"{}\" in the robot", named.unwrap_or_default()),
            ))
        })?;
        let seed = spec.run.seed;
        let cp = spec.run.control_period_ns;
        let ss = &spec.sensors;
        let sensors = Sensors {
            joint_encoders: Channel::new(&ss.joint_encoders, n, cp, stream(seed, "joint_encoders")),
            joint_rates: Channel::new(&ss.joint_rates, n, cp, stream(seed, "joint_rates")),
            star_tracker: Channel::new(&ss.star_tracker, 3, cp, stream(seed, "star_tracker")),
            gyro: Channel::new(&ss.gyro, 3, cp, stream(seed, "gyro")),
            base_position: Channel::new(&ss.base_position, 3, cp, stream(seed, "base_position")),
            base_velocity: Channel::new(&ss.base_velocity, 3, cp, stream(seed, "base_velocity")),
            target_position: Channel::new(
                &ss.target_position,
                3,
                cp,
                stream(seed, "target_position"),
            ),
            target_attitude: Channel::new(
                &ss.target_attitude,
                3,
                cp,
                stream(seed, "target_attitude"),
            ),
        };
        let mut data = mb::Data::new(&model);
        check_limit_stiffness(scenario, &model, &iface, &mut data, &state)?;
        let integrator = spec.run.integrator.unwrap_or(if elastic.is_empty() {
            Integrator::Rk4
        } else {
            Integrator::GeneralizedAlpha
        });
        if integrator == Integrator::Rk4 {
            check_rk4_elastic(scenario, &model, &elastic, &mut data, &state)?;
        }
        let contact = Contact::new(scenario, &model)?;
        if contact.is_some() && integrator == Integrator::GeneralizedAlpha {
            return Err(scenario
                .error_at(
                    &[K("run"), K("integrator")],
                    "is generalized_alpha, which does not carry contact yet; expected rk4 \
                     (the default for a rigid robot) with [contact]",
                )
                .into());
        }
        let nl = model.links().len();
        let dy = Dynamics {
            cfg: mb::Configuration::neutral(&model),
            tau: mb::GenForce::zeros(&model),
            ext: vec![mb::LinkWrench::default(); nl],
            mu: o.mu_m3_s2,
            theta0: orbit.theta,
            orbit_dynamics: o.dynamics,
            target_mass: spec.target.mass_kg,
            target_inertia,
            target_inertia_inv: target_inertia
                .try_inverse()
                .filter(|i| i.iter().all(|x| x.is_finite()))
                .ok_or_else(|| {
                    PlantError::Scenario(scenario.error_at(
                        &[K("target"), K("mass_kg")],
                        format!(
                            "the target's inertia {:?} kg m^2 cannot be inverted: its mass, radius \
                             and length are too small for f64",
                            principal
                        ),
                    ))
                })?,
            contact,
            contact_near: false,
            target_contact_force_o: Vector3::zeros(),
            target_contact_torque_o: Vector3::zeros(),
            limits,
            position_limits: spec.limits.joint_position,
            velocity_limits: spec.limits.joint_velocity,
            limit_k: spec.limits.position_stiffness,
            limit_c: spec.limits.position_damping,
            brake_c: spec.limits.velocity_damping,
            disturbances,
            iface,
            elastic,
            flex_links,
            held_effort: [0.0; MAX_JOINTS],
            held_force_b: Vector3::zeros(),
            held_torque_b: Vector3::zeros(),
            data,
            model,
        };
        let mut plant = Plant {
            robot,
            integrator,
            trap: Workspace::new(
                6 + nm,
                spec.run.rho_infinity.unwrap_or(ga::DEFAULT_RHO_INFINITY),
            ),
            tmp: state.clone(),
            k: [
                Deriv::zeros(nm),
                Deriv::zeros(nm),
                Deriv::zeros(nm),
                Deriv::zeros(nm),
            ],
            state,
            dt_ns: spec.run.dt_ns,
            steps_per_control: scenario.steps_per_control(),
            base_force_max: act.base_force_max_n.unwrap_or(f64::INFINITY),
            base_torque_max: act.base_torque_max_nm.unwrap_or(f64::INFINITY),
            ee_link,
            sensors,
            step: 0,
            tick: 0,
            in_position_limit: vec![false; n],
            in_velocity_limit: vec![false; n],
            events: Vec::with_capacity(4 * MAX_JOINTS + 8),
            event_count: 0,
            truth: Truth::empty(n),
            measurement: Measurement::empty(n),
            run_id: [0; 32],
            task: CaptureTask::new(&spec.target.capture),
            contact_near: false,
            ee_error: PoseError::default(),
            dy,
        };
        plant.sample_sensors();
        plant.observe_contact(0, 0.0, true);
        plant.publish();
        Ok(plant)
    }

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
        self.trap.stats()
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
        self.trap.started = false;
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

    fn push_event(&mut self, kind: EventKind, index: usize, value: f64, limit: f64) {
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

    /// Saturates and holds a command for the next control period.
    fn hold(&mut self, cmd: &Command) {
        let n = self.robot.n_joints();
        for i in 0..n {
            let lim = self.dy.limits[i].effort;
            let c = cmd.joint_effort[i];
            let s = c.clamp(-lim, lim);
            if s != c {
                self.push_event(EventKind::JointEffortSaturated, i, c, lim);
            }
            self.dy.held_effort[i] = s;
        }
        for a in 0..3 {
            let f = cmd.base_force_b[a];
            let fs = f.clamp(-self.base_force_max, self.base_force_max);
            if fs != f {
                self.push_event(EventKind::BaseForceSaturated, a, f, self.base_force_max);
            }
            self.dy.held_force_b[a] = fs;
            let t = cmd.base_torque_b[a];
            let ts = t.clamp(-self.base_torque_max, self.base_torque_max);
            if ts != t {
                self.push_event(EventKind::BaseTorqueSaturated, a, t, self.base_torque_max);
            }
            self.dy.held_torque_b[a] = ts;
        }
    }

    /// Advances one control period under `cmd` (zero-order hold over the period's plant
    /// steps) and publishes truth and measurement for the new tick.
    pub fn step(&mut self, cmd: &Command) {
        self.events.clear();
        self.hold(cmd);
        for _ in 0..self.steps_per_control {
            self.substep();
        }
        self.tick += 1;
        self.publish();
    }

    /// Whether the published truth is finite (the state did not diverge): positions,
    /// attitudes and rates of the servicer and the target.
    pub fn is_finite(&self) -> bool {
        let t = &self.truth;
        let n = self.robot().n_joints();
        t.base_position_o
            .iter()
            .chain(&t.base_q_b_to_o)
            .chain(&t.base_rate_b)
            .chain(&t.base_velocity_o)
            .chain(&t.joint_position[..n])
            .chain(&t.joint_rate[..n])
            .chain(&t.target_q_t_to_o)
            .chain(&t.target_rate_t)
            .chain(&t.target_position_o)
            .chain(std::iter::once(&t.kinetic_energy))
            .all(|x| x.is_finite())
    }

    /// One plant step of `dt` with the held command: `substeps` RK4 steps while contact
    /// is near (see [`crate::contact`]).
    pub fn substep(&mut self) {
        match self.integrator {
            Integrator::Rk4 if self.contact_near => {
                let n = self.dy.contact.as_ref().map_or(1, |c| c.substeps()) as u64;
                let h_ns = self.dt_ns / n;
                let start = self.t_ns();
                for i in 0..n {
                    let t0 = start + (i * h_ns) as i64;
                    self.rk4_step(t0, h_ns);
                    self.observe_contact(t0 + h_ns as i64, h_ns as f64 * 1e-9, i + 1 == n);
                }
                self.step += 1;
            }
            Integrator::Rk4 => {
                let t0 = self.t_ns();
                self.rk4_step(t0, self.dt_ns);
                self.step += 1;
                self.observe_contact(self.t_ns(), self.dt_ns as f64 * 1e-9, true);
            }
            Integrator::GeneralizedAlpha => {
                self.generalized_alpha_step();
                self.step += 1;
            }
        }
        self.check_limits();
        self.sample_sensors();
    }

    /// Contact at the state just reached after a step of `step_s`: begins and ends as
    /// events, statistics, and (with `rescan`, at the end of a plant step) which pairs are
    /// near and whether the next plant step must be sub-stepped.
    fn observe_contact(&mut self, t_ns: i64, step_s: f64, rescan: bool) {
        let Some(mut c) = self.dy.contact.take() else {
            return;
        };
        let dy = &mut self.dy;
        dy.set_configuration(&self.state);
        mb::forward_kinematics(&dy.model, &mut dy.data, &dy.cfg);
        mb::velocities(&dy.model, &mut dy.data, &self.state.u);
        c.place(&dy.model, &dy.data, &target_motion(&self.state));
        if rescan {
            self.contact_near = c.evaluate(Some(self.dt_ns as f64 * 1e-9));
            self.dy.contact_near = self.contact_near;
        } else {
            c.evaluate(None);
        }
        let t = t_ns;
        let mut pending = [(false, 0usize, 0.0, 0.0); 8];
        let mut n_pending = 0;
        c.observe(t, step_s, |begin, pair, value, limit| {
            if n_pending < pending.len() {
                pending[n_pending] = (begin, pair, value, limit);
                n_pending += 1;
            }
        });
        self.dy.contact = Some(c);
        for &(begin, pair, value, limit) in &pending[..n_pending] {
            let kind = if begin {
                EventKind::ContactBegin
            } else {
                EventKind::ContactEnd
            };
            self.push_event(kind, pair, value, limit);
        }
    }

    /// Classic RK4 on the whole state, from `t0` over `h_ns`.
    fn rk4_step(&mut self, t0: i64, h_ns: u64) {
        let dt = h_ns as f64 * 1e-9;
        let half = t0 + (h_ns / 2) as i64;
        let t1 = t0 + h_ns as i64;
        let (s, tmp, k, dy) = (&mut self.state, &mut self.tmp, &mut self.k, &mut self.dy);
        dy.derivative(s, t0, &mut k[0]);
        add_scaled(tmp, s, &k[0], dt / 2.0);
        dy.derivative(tmp, half, &mut k[1]);
        add_scaled(tmp, s, &k[1], dt / 2.0);
        dy.derivative(tmp, half, &mut k[2]);
        add_scaled(tmp, s, &k[2], dt);
        dy.derivative(tmp, t1, &mut k[3]);
        add_scaled(tmp, s, &k[0], dt / 6.0);
        accumulate(tmp, &k[1], dt / 3.0);
        accumulate(tmp, &k[2], dt / 3.0);
        accumulate(tmp, &k[3], dt / 6.0);
        tmp.base_quat = tmp.base_quat.normalize();
        tmp.target_quat = tmp.target_quat.normalize();
        std::mem::swap(s, tmp);
    }

    /// Target and orbit by RK4, the servicer by generalized-alpha (see
    /// [`crate::generalized_alpha`]).
    fn generalized_alpha_step(&mut self) {
        let h = self.dt_ns as f64 * 1e-9;
        let t0 = self.t_ns();
        let t1 = t0 + self.dt_ns as i64;
        let (s, tmp, k, dy, ws) = (
            &mut self.state,
            &mut self.tmp,
            &mut self.k,
            &mut self.dy,
            &mut self.trap,
        );
        let c = ws.c;
        // The target and the orbit do not depend on the servicer: step them first, so the
        // servicer's end state sees the orbit at t1.
        dy.world_derivative(s, &mut k[0]);
        add_scaled_world(tmp, s, &k[0], h / 2.0);
        dy.world_derivative(tmp, &mut k[1]);
        add_scaled_world(tmp, s, &k[1], h / 2.0);
        dy.world_derivative(tmp, &mut k[2]);
        add_scaled_world(tmp, s, &k[2], h);
        dy.world_derivative(tmp, &mut k[3]);
        add_scaled_world(tmp, s, &k[0], h / 6.0);
        accumulate_world(tmp, &k[1], h / 3.0);
        accumulate_world(tmp, &k[2], h / 3.0);
        accumulate_world(tmp, &k[3], h / 6.0);
        tmp.target_quat = tmp.target_quat.normalize();

        // Start of the step: a0 (with the command now held), M0 and the factored W.
        dy.servicer_derivative(s, t0, &mut k[0]);
        ws.a0.copy_from(&k[0].u);
        if !ws.started {
            ws.acc_pseudo.copy_from(&ws.a0);
            ws.started = true;
        }
        dy.set_configuration(s);
        ws.m0.copy_from(mb::crba(&dy.model, &mut dy.data, &dy.cfg));
        ws.w.copy_from(&ws.m0);
        ws.w.scale_mut(1.0 - c.alpha_m);
        let (kq, kd) = (
            (1.0 - c.alpha_f) * h * h * c.beta,
            (1.0 - c.alpha_f) * h * c.gamma,
        );
        for e in &dy.elastic {
            let i = 6 + e.joint.0;
            ws.w[(i, i)] += kq * e.stiffness + kd * e.damping;
        }
        // Limit springs and brakes engaged at the start are stiff too: a robot joint next
        // to a light beam segment has a small effective inertia.
        for (i, &j) in dy.iface.iter().enumerate() {
            let (q, qd, l) = (s.qm[j], s.u.joints()[j], &dy.limits[i]);
            let d = &mut ws.w[(6 + j, 6 + j)];
            if dy.position_limits && (q > l.upper || q < l.lower) {
                *d += kq * dy.limit_k + kd * dy.limit_c;
            }
            if dy.velocity_limits && qd.abs() > l.velocity {
                *d += kd * dy.brake_c;
            }
        }
        if !ga::cholesky_in_place(&mut ws.w) {
            // Only a state gone non-finite gets here: carry NaN on, and the plant's
            // finiteness check ends the run with a clear error.
            ws.w.fill(f64::NAN);
        }

        ws.acc_pseudo_next.copy_from(&ws.acc_pseudo);
        ws.steps += 1;
        let mut converged = false;
        for _ in 0..ga::MAX_ITERATIONS {
            alpha_state(tmp, s, &ws.acc_pseudo, &ws.acc_pseudo_next, h, &c);
            dy.servicer_derivative(tmp, t1, &mut k[1]);
            ws.iterations += 1;
            // r = (1 - am) A1 + am A0 - (1 - af) a1 - af a0;  W dA = -M0 r.
            ws.r.copy_from(&ws.acc_pseudo_next);
            ws.r.scale_mut(1.0 - c.alpha_m);
            ws.r.axpy(c.alpha_m, &ws.acc_pseudo, 1.0);
            ws.r.axpy(-(1.0 - c.alpha_f), &k[1].u, 1.0);
            ws.r.axpy(-c.alpha_f, &ws.a0, 1.0);
            ws.rhs.gemv(-1.0, &ws.m0, &ws.r, 0.0);
            ga::cholesky_solve_in_place(&ws.w, &mut ws.rhs);
            ws.acc_pseudo_next.axpy(1.0, &ws.rhs, 1.0);
            let scale = tmp.u.as_vector().amax().max(1.0);
            if h * c.gamma * ws.rhs.amax() <= ga::TOLERANCE * scale {
                converged = true;
                break;
            }
        }
        if !converged {
            ws.unconverged += 1;
        }
        alpha_state(tmp, s, &ws.acc_pseudo, &ws.acc_pseudo_next, h, &c);
        ws.acc_pseudo.copy_from(&ws.acc_pseudo_next);
        std::mem::swap(s, tmp);
    }
}

/// The servicer's state at the step's end from the pseudo-accelerations `a0` (start) and
/// `a1` (end): velocities and positions by the generalized-alpha update, the base attitude
/// by the rotation vector in B.
fn alpha_state(
    out: &mut PlantState,
    s: &PlantState,
    a0: &DVector<f64>,
    a1: &DVector<f64>,
    h: f64,
    c: &ga::Coefficients,
) {
    let (wu0, wu1) = (h * (1.0 - c.gamma), h * c.gamma);
    let (wq0, wq1) = (h * h * (0.5 - c.beta), h * h * c.beta);
    let u0 = s.u.as_slice();
    let u1 = out.u.as_mut_slice();
    for i in 0..u0.len() {
        u1[i] = u0[i] + wu0 * a0[i] + wu1 * a1[i];
    }
    let n = s.qm.len();
    for i in 0..n {
        out.qm[i] = s.qm[i] + h * u0[6 + i] + wq0 * a0[6 + i] + wq1 * a1[6 + i];
    }
    let v3_at = |v: &DVector<f64>, at: usize| Vector3::new(v[at], v[at + 1], v[at + 2]);
    out.r0 = s.r0 + s.u.base_linear() * h + v3_at(a0, 3) * wq0 + v3_at(a1, 3) * wq1;
    let dtheta_b = s.u.base_angular() * h + v3_at(a0, 0) * wq0 + v3_at(a1, 0) * wq1;
    out.base_quat = perturb(&s.base_quat, &dtheta_b);
}

/// The target's pose and motion in O.
fn target_motion(s: &PlantState) -> TargetMotion {
    let rot = UnitQuaternion::new_unchecked(s.target_quat)
        .to_rotation_matrix()
        .into_inner();
    TargetMotion {
        position: s.target_position,
        rot,
        velocity: s.target_velocity,
        omega_o: rot * s.target_omega,
    }
}

/// `out = s + h k` for the target and the orbit only.
fn add_scaled_world(out: &mut PlantState, s: &PlantState, k: &Deriv, h: f64) {
    out.target_quat = s.target_quat + k.target_quat * h;
    out.target_omega = s.target_omega + k.target_omega * h;
    out.target_position = s.target_position + k.target_position * h;
    out.target_velocity = s.target_velocity + k.target_velocity * h;
    out.orbit = s.orbit.add_scaled(&k.orbit, h);
}

/// `acc += w k` for the target and the orbit only.
fn accumulate_world(acc: &mut PlantState, k: &Deriv, w: f64) {
    acc.target_quat += k.target_quat * w;
    acc.target_omega += k.target_omega * w;
    acc.target_position += k.target_position * w;
    acc.target_velocity += k.target_velocity * w;
    acc.orbit = acc.orbit.add_scaled(&k.orbit, w);
}

impl Dynamics {
    /// Effort on robot joint `i` at position `q` and rate `qd`: the held command plus the
    /// limit reactions.
    fn robot_joint_effort(&self, i: usize, q: f64, qd: f64) -> f64 {
        let l = &self.limits[i];
        let mut e = self.held_effort[i];
        if self.position_limits {
            if q > l.upper {
                e += -self.limit_k * (q - l.upper) - self.limit_c * qd.max(0.0);
            } else if q < l.lower {
                e += -self.limit_k * (q - l.lower) - self.limit_c * qd.min(0.0);
            }
        }
        if self.velocity_limits && qd.abs() > l.velocity {
            e -= self.brake_c * (qd - l.velocity.copysign(qd));
        }
        e
    }

    /// Every joint's effort into `tau`: robot joints from the command and the limits,
    /// elastic joints from their springs and dampers.
    fn joint_torques(&mut self, qm: &DVector<f64>, um: &[f64]) {
        for i in 0..self.iface.len() {
            let j = self.iface[i];
            let e = self.robot_joint_effort(i, qm[j], um[j]);
            self.tau.joints_mut()[j] = e;
        }
        for i in 0..self.elastic.len() {
            let e = self.elastic[i];
            let j = e.joint.0;
            self.tau.joints_mut()[j] = -e.stiffness * qm[j] - e.damping * um[j];
        }
    }

    fn set_configuration(&mut self, s: &PlantState) {
        self.cfg.base_com_inertial = s.r0;
        self.cfg.rot_base_to_inertial = UnitQuaternion::new_unchecked(s.base_quat)
            .to_rotation_matrix()
            .into_inner();
        self.cfg.joint_positions.copy_from(&s.qm);
    }

    fn derivative(&mut self, s: &PlantState, t_ns: i64, k: &mut Deriv) {
        self.servicer_derivative(s, t_ns, k);
        self.world_derivative(s, k);
    }

    /// The servicer's part of the state derivative.
    fn servicer_derivative(&mut self, s: &PlantState, t_ns: i64, k: &mut Deriv) {
        self.set_configuration(s);
        let rot0 = self.cfg.rot_base_to_inertial;
        // External wrenches: tidal forces, gravity gradient, disturbances.
        mb::forward_kinematics(&self.model, &mut self.data, &self.cfg);
        let big_r = s.orbit.position_o(self.theta0);
        for (li, w) in self.ext.iter_mut().enumerate() {
            let id = mb::LinkId(li);
            let mass = self.model.link(id).mass;
            *w = mb::LinkWrench::default();
            if self.orbit_dynamics && mass > 0.0 {
                let c = mb::link_com(&self.model, &self.data, id);
                w.force_inertial = tidal_acceleration(self.mu, &big_r, &c) * mass;
                let i = mb::link_inertia_inertial(&self.model, &self.data, id);
                w.torque_inertial = gravity_gradient_torque(self.mu, &(big_r + c), &i);
            }
        }
        for d in &self.disturbances {
            if t_ns >= d.start_ns && t_ns < d.end_ns {
                let (f, t) = if d.body_frame {
                    let (r, _) = mb::link_pose(&self.model, &self.data, d.link);
                    (r * d.force, r * d.torque)
                } else {
                    (d.force, d.torque)
                };
                self.ext[d.link.0].force_inertial += f;
                self.ext[d.link.0].torque_inertial += t;
            }
        }
        let mut on_target = TargetWrench::default();
        if let Some(c) = self.contact.as_mut().filter(|_| self.contact_near) {
            mb::velocities(&self.model, &mut self.data, &s.u);
            c.place(&self.model, &self.data, &target_motion(s));
            c.evaluate(None);
            on_target = c.apply(
                &self.model,
                &self.data,
                &mut self.ext,
                &s.target_position,
                &s.r0,
            );
        }
        self.target_contact_force_o = on_target.force_o;
        self.target_contact_torque_o = on_target.torque_o;
        k.contact_impulse = -on_target.force_o;
        k.contact_angular_impulse = -on_target.torque_about_base_o;
        self.joint_torques(&s.qm, s.u.joints());
        self.tau.set_base_angular(&self.held_torque_b);
        self.tau.set_base_linear(&(rot0 * self.held_force_b));
        // Kinematics were computed above for the external wrenches.
        let udot = mb::aba_from_kinematics(
            &self.model,
            &mut self.data,
            &s.u,
            &self.tau,
            Some(&self.ext),
        );
        k.u.copy_from(udot.as_vector());
        k.base_quat = quat_rate(&s.base_quat, &s.u.base_angular());
        k.r0 = s.u.base_linear();
        k.qm.copy_from_slice(s.u.joints());
    }

    /// The target's and the orbit's part: Euler's equations with the gravity-gradient
    /// torque, the target CoM's motion in O (tidal acceleration), both with the contact
    /// wrench of the last servicer derivative, and the two-body orbit.
    fn world_derivative(&self, s: &PlantState, k: &mut Deriv) {
        let w = s.target_omega;
        let iw = self.target_inertia * w;
        let rt = UnitQuaternion::new_unchecked(s.target_quat).to_rotation_matrix();
        let mut torque = rt.inverse() * self.target_contact_torque_o;
        let mut acc = self.target_contact_force_o / self.target_mass;
        if self.orbit_dynamics {
            let big_r = s.orbit.position_o(self.theta0);
            let r_body = rt.inverse() * (big_r + s.target_position);
            torque += gravity_gradient_torque(self.mu, &r_body, &self.target_inertia);
            acc += tidal_acceleration(self.mu, &big_r, &s.target_position);
        }
        k.target_omega = self.target_inertia_inv * (torque - w.cross(&iw));
        k.target_quat = quat_rate(&s.target_quat, &w);
        k.target_position = s.target_velocity;
        k.target_velocity = acc;
        k.orbit = s.orbit.derivative(self.mu);
    }
}

impl Plant {
    /// Counts entries into position and velocity limits.
    fn check_limits(&mut self) {
        for i in 0..self.robot.n_joints() {
            let l = self.dy.limits[i];
            let j = self.dy.iface[i];
            let q = self.state.qm[j];
            let qd = self.state.u.joints()[j];
            let beyond = self.dy.position_limits && (q > l.upper || q < l.lower);
            if beyond && !self.in_position_limit[i] {
                let lim = if q > l.upper { l.upper } else { l.lower };
                self.push_event(EventKind::JointPositionLimit, i, q, lim);
            }
            self.in_position_limit[i] = beyond;
            let fast = self.dy.velocity_limits && qd.abs() > l.velocity;
            if fast && !self.in_velocity_limit[i] {
                self.push_event(EventKind::JointVelocityLimit, i, qd, l.velocity);
            }
            self.in_velocity_limit[i] = fast;
        }
    }

    /// The robot joints' positions and rates, gathered from the model's.
    fn robot_joints(&self) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let (mut q, mut qd) = ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
        for (i, &j) in self.dy.iface.iter().enumerate() {
            q[i] = self.state.qm[j];
            qd[i] = self.state.u.joints()[j];
        }
        (q, qd)
    }

    fn sample_sensors(&mut self) {
        let t = self.t_ns();
        let n = self.robot.n_joints();
        let (q, qd) = self.robot_joints();
        let s = &self.state;
        let ss = &mut self.sensors;
        let none = [0.0; 4];
        if ss.joint_encoders.due(t) {
            ss.joint_encoders.record(t, &q[..n], none);
        }
        if ss.joint_rates.due(t) {
            ss.joint_rates.record(t, &qd[..n], none);
        }
        if ss.star_tracker.due(t) {
            ss.star_tracker
                .record(t, &[0.0; 3], quat_xyzw(&s.base_quat));
        }
        if ss.gyro.due(t) {
            ss.gyro.record(t, s.u.base_angular().as_slice(), none);
        }
        if ss.base_position.due(t) {
            ss.base_position.record(t, s.r0.as_slice(), none);
        }
        if ss.base_velocity.due(t) {
            ss.base_velocity
                .record(t, s.u.base_linear().as_slice(), none);
        }
        let qb = UnitQuaternion::new_unchecked(s.base_quat);
        if ss.target_position.due(t) {
            let p = qb.inverse() * (s.target_position - s.r0);
            ss.target_position.record(t, p.as_slice(), none);
        }
        if ss.target_attitude.due(t) {
            let q = qb.inverse() * UnitQuaternion::new_unchecked(s.target_quat);
            ss.target_attitude
                .record(t, &[0.0; 3], quat_xyzw(q.quaternion()));
        }
    }

    /// Fills truth and measurement for the current tick.
    fn publish(&mut self) {
        let t = self.t_ns();
        let n = self.robot.n_joints();
        let (q, qd) = self.robot_joints();
        let s = &self.state;
        let tr = &mut self.truth;
        tr.header.tick = self.tick;
        tr.header.t_ns = t;
        tr.base_q_b_to_o = quat_xyzw(&s.base_quat);
        tr.base_position_o = v3(&s.r0);
        tr.base_rate_b = v3(&s.u.base_angular());
        tr.base_velocity_o = v3(&s.u.base_linear());
        tr.joint_position[..n].copy_from_slice(&q[..n]);
        tr.joint_rate[..n].copy_from_slice(&qd[..n]);
        for i in 0..n {
            tr.joint_effort_applied[i] = self.dy.robot_joint_effort(i, q[i], qd[i]);
        }
        tr.base_force_applied_b = v3(&self.dy.held_force_b);
        tr.base_torque_applied_b = v3(&self.dy.held_torque_b);
        tr.target_q_t_to_o = quat_xyzw(&s.target_quat);
        tr.target_rate_t = v3(&s.target_omega);
        tr.orbit_radius_m = s.orbit.r;
        tr.orbit_radius_rate_m_s = s.orbit.r_dot;
        tr.orbit_theta_rad = s.orbit.theta;
        tr.orbit_theta_rate_rad_s = s.orbit.theta_dot;
        let dy = &mut self.dy;
        dy.set_configuration(s);
        let mom = mb::system_momentum(&dy.model, &mut dy.data, &dy.cfg, &s.u);
        tr.kinetic_energy = mom.kinetic_energy;
        tr.linear_momentum_o = v3(&mom.linear);
        tr.angular_momentum_o = v3(&mom.angular_about_origin);
        let (r_ee, p_ee) = mb::link_pose(&dy.model, &dy.data, self.ee_link);
        tr.ee_position_o = v3(&p_ee);
        tr.ee_q_to_o = quat_xyzw(mb::quaternion_of(&r_ee).quaternion());
        tr.limit_events = self.event_count;
        let r_t = UnitQuaternion::new_unchecked(s.target_quat)
            .to_rotation_matrix()
            .into_inner();
        let (r_des, p_des) = self
            .task
            .desired_pose_o(&r_t, &s.target_position, t as f64 * 1e-9);
        self.ee_error = PoseError::new(&r_ee, &p_ee, &r_des, &p_des);
        tr.ee_error_axial_m = self.ee_error.axial;
        tr.ee_error_normal_m = self.ee_error.normal;
        tr.ee_error_attitude_rad = self.ee_error.angle;
        tr.ee_desired_position_o = v3(&p_des);
        tr.ee_desired_q_to_o = quat_xyzw(mb::quaternion_of(&r_des).quaternion());
        if !dy.flex_links.is_empty() {
            publish_flex(tr, dy, s, self.ee_link, &r_ee, &p_ee);
        }
        tr.target_position_o = v3(&s.target_position);
        tr.target_velocity_o = v3(&s.target_velocity);
        if let Some(c) = &mut dy.contact {
            publish_contacts(tr, c);
        }

        let m = &mut self.measurement;
        m.header.tick = self.tick;
        m.header.t_ns = t;
        let ss = &mut self.sensors;
        if let Some(x) = ss.joint_encoders.available(t) {
            m.joint_position[..n].copy_from_slice(&x.v[..n]);
            m.joint_position_t_ns = x.t_ns;
        }
        if let Some(x) = ss.joint_rates.available(t) {
            m.joint_rate[..n].copy_from_slice(&x.v[..n]);
            m.joint_rate_t_ns = x.t_ns;
        }
        if let Some(x) = ss.star_tracker.available(t) {
            let q = Quaternion::new(x.exact[3], x.exact[0], x.exact[1], x.exact[2]);
            m.base_q_b_to_o = quat_xyzw(&perturb(&q, &Vector3::new(x.v[0], x.v[1], x.v[2])));
            m.base_q_t_ns = x.t_ns;
        }
        if let Some(x) = ss.gyro.available(t) {
            m.base_rate_b = [x.v[0], x.v[1], x.v[2]];
            m.base_rate_t_ns = x.t_ns;
        }
        if let Some(x) = ss.base_position.available(t) {
            m.base_position_o = [x.v[0], x.v[1], x.v[2]];
            m.base_position_t_ns = x.t_ns;
        }
        if let Some(x) = ss.base_velocity.available(t) {
            m.base_velocity_o = [x.v[0], x.v[1], x.v[2]];
            m.base_velocity_t_ns = x.t_ns;
        }
        if let Some(x) = ss.target_position.available(t) {
            m.target_position_b = [x.v[0], x.v[1], x.v[2]];
            m.target_position_t_ns = x.t_ns;
        }
        if let Some(x) = ss.target_attitude.available(t) {
            let q = Quaternion::new(x.exact[3], x.exact[0], x.exact[1], x.exact[2]);
            m.target_q_t_to_b = quat_xyzw(&perturb(&q, &Vector3::new(x.v[0], x.v[1], x.v[2])));
            m.target_q_t_ns = x.t_ns;
        }
    }
}

/// The contacts of the last observation, into the truth.
fn publish_contacts(tr: &mut Truth, c: &mut Contact) {
    let link = |l: Option<mb::LinkId>| l.map_or(CONTACT_BODY_TARGET, |l| l.0 as u32);
    let points = c.points();
    let n = points.len().min(MAX_CONTACTS);
    tr.n_contacts = n as u32;
    for (i, p) in points.iter().take(n).enumerate() {
        tr.contact_body_a[i] = link(p.body_a);
        tr.contact_body_b[i] = link(p.body_b);
        tr.contact_point_o[3 * i..3 * i + 3].copy_from_slice(p.point_o.as_slice());
        tr.contact_normal_o[3 * i..3 * i + 3].copy_from_slice(p.normal_o.as_slice());
        tr.contact_penetration_m[i] = p.penetration;
        tr.contact_force_o[3 * i..3 * i + 3].copy_from_slice(p.force_on_b_o.as_slice());
    }
    for i in n..MAX_CONTACTS {
        tr.contact_body_a[i] = 0;
        tr.contact_body_b[i] = 0;
        tr.contact_point_o[3 * i..3 * i + 3].fill(0.0);
        tr.contact_normal_o[3 * i..3 * i + 3].fill(0.0);
        tr.contact_penetration_m[i] = 0.0;
        tr.contact_force_o[3 * i..3 * i + 3].fill(0.0);
    }
    tr.contact_begins = c.begins();
    tr.contact_peak_normal_force_n = c.take_peak();
}

/// The flexible links' part of the truth: tip deflections, elastic energies, elastic
/// coordinates, and the end-effector's offset from the rigid arm at the same robot joint
/// positions. Needs forward kinematics at `s` in `dy.data`; leaves the rigid arm's there.
fn publish_flex(
    tr: &mut Truth,
    dy: &mut Dynamics,
    s: &PlantState,
    ee_link: mb::LinkId,
    r_ee: &Matrix3<f64>,
    p_ee: &Vector3<f64>,
) {
    tr.n_flex_links = dy.flex_links.len() as u32;
    tr.n_elastic = dy.elastic.len() as u32;
    for (f, link) in dy.flex_links.iter().enumerate() {
        let d = mb::tip_deflection(&dy.model, &dy.data, link);
        tr.flex_tip_deflection_m[3 * f..3 * f + 3].copy_from_slice(d.position_m.as_slice());
        tr.flex_tip_rotation_rad[3 * f..3 * f + 3].copy_from_slice(d.rotation_rad.as_slice());
        tr.flex_elastic_energy_j[f] = mb::elastic_energy(&dy.elastic, link, s.qm.as_slice());
    }
    for (i, e) in dy.elastic.iter().enumerate() {
        tr.elastic_position[i] = s.qm[e.joint.0];
        tr.elastic_rate[i] = s.u.joints()[e.joint.0];
        dy.cfg.joint_positions[e.joint.0] = 0.0;
    }
    mb::forward_kinematics(&dy.model, &mut dy.data, &dy.cfg);
    let (r_rigid, p_rigid) = mb::link_pose(&dy.model, &dy.data, ee_link);
    tr.ee_flex_offset_m = (p_ee - p_rigid).norm();
    tr.ee_flex_offset_rad = Rotation3::from_matrix_unchecked(r_rigid.transpose() * r_ee).angle();
}

/// Refuses RK4 for flexible links it cannot integrate at this `dt`: the stiffest elastic
/// mode (the robot's joints held) must keep `omega dt` below 2.5 (RK4 is stable to 2.83).
fn check_rk4_elastic(
    scenario: &Scenario,
    model: &mb::Model,
    elastic: &[mb::ElasticJoint],
    data: &mut mb::Data,
    state: &PlantState,
) -> Result<(), PlantError> {
    use Seg::Key as K;
    if elastic.is_empty() {
        return Ok(());
    }
    let q = mb::Configuration {
        base_com_inertial: state.r0,
        rot_base_to_inertial: UnitQuaternion::new_unchecked(state.base_quat)
            .to_rotation_matrix()
            .into_inner(),
        joint_positions: state.qm.clone(),
    };
    let h = mb::crba(model, data, &q).clone();
    let ne = elastic.len();
    let m = nalgebra::DMatrix::from_fn(ne, ne, |r, c| {
        h[(6 + elastic[r].joint.0, 6 + elastic[c].joint.0)]
    });
    let l_inv = m
        .cholesky()
        .and_then(|c| c.l().try_inverse())
        .ok_or_else(|| not_positive_definite(scenario))?;
    let k = nalgebra::DMatrix::from_fn(
        ne,
        ne,
        |r, c| {
            if r == c {
                elastic[r].stiffness
            } else {
                0.0
            }
        },
    );
    let omega_max = (&l_inv * k * l_inv.transpose())
        .symmetric_eigenvalues()
        .max()
        .sqrt();
    let dt = scenario.spec.run.dt_ns as f64 * 1e-9;
    if omega_max * dt > 2.5 {
        return Err(scenario
            .error_at(
                &[K("run"), K("integrator")],
                format!(
                    "rk4 cannot carry the flexible links at this dt: their stiffest mode is \
                     {omega_max:.4e} rad/s (omega dt = {:.1}; RK4 needs < 2.8); expected \
                     integrator = \"generalized_alpha\" or run.dt_ns <= {}",
                    omega_max * dt,
                    (2.5 / omega_max * 1e9).floor()
                ),
            )
            .into());
    }
    Ok(())
}

/// The error for a mass matrix that is not positive definite at the initial state: the
/// numbers of the robot or of the initial state are beyond what f64 resolves.
fn not_positive_definite(scenario: &Scenario) -> PlantError {
    PlantError::Scenario(scenario.error_at(
        &[Seg::Key("servicer")],
        format!(
            "the robot's mass matrix ({}) is not positive definite at the initial state: its \
             masses, inertias or link offsets, or the initial joint angles, are out of any \
             physical range",
            scenario.robot_path.display()
        ),
    ))
}

/// Refuses limit springs and dampers that explicit RK4 cannot integrate at this `dt`:
/// `sqrt(k / I) dt` and `c dt / I` must stay below 1 for the smallest effective joint
/// inertia `I = 1 / (H^-1)_ii` of the robot's joints at the initial configuration (elastic
/// joints held).
fn check_limit_stiffness(
    scenario: &Scenario,
    model: &mb::Model,
    iface: &[usize],
    data: &mut mb::Data,
    state: &PlantState,
) -> Result<(), PlantError> {
    use Seg::Key as K;
    let l = &scenario.spec.limits;
    if model.n_joints() == 0 || !(l.joint_position || l.joint_velocity) {
        return Ok(());
    }
    let q = mb::Configuration {
        base_com_inertial: state.r0,
        rot_base_to_inertial: UnitQuaternion::new_unchecked(state.base_quat)
            .to_rotation_matrix()
            .into_inner(),
        joint_positions: state.qm.clone(),
    };
    // With the elastic joints held (they are far stiffer than any limit spring).
    let h = mb::crba(model, data, &q);
    let rows: Vec<usize> = (0..6).chain(iface.iter().map(|&j| 6 + j)).collect();
    let h_robot = nalgebra::DMatrix::from_fn(rows.len(), rows.len(), |r, c| h[(rows[r], rows[c])]);
    let h_inv = h_robot
        .cholesky()
        .ok_or_else(|| not_positive_definite(scenario))?
        .inverse();
    let i_min = (0..iface.len())
        .map(|i| 1.0 / h_inv[(6 + i, 6 + i)])
        .fold(f64::INFINITY, f64::min);
    let dt = scenario.spec.run.dt_ns as f64 * 1e-9;
    let checks = [
        (
            l.joint_position,
            "position_stiffness",
            (l.position_stiffness / i_min).sqrt() * dt,
            i_min / (dt * dt),
        ),
        (
            l.joint_position,
            "position_damping",
            l.position_damping * dt / i_min,
            i_min / dt,
        ),
        (
            l.joint_velocity,
            "velocity_damping",
            l.velocity_damping * dt / i_min,
            i_min / dt,
        ),
    ];
    for (on, key, ratio, max) in checks {
        if on && ratio > 1.0 {
            return Err(scenario
                .error_at(
                    &[K("limits"), K(key)],
                    format!(
                        "too stiff for run.dt_ns: the lightest joint (effective inertia {i_min:.3e}) \
                         would make RK4 unstable; expected at most {max:.3e}, or a smaller dt"
                    ),
                )
                .into());
        }
    }
    Ok(())
}
