//! The capture phase after motion synchronization (`[gnc.grasp]`): close the fingers with a
//! limited force, detect the grasp from the finger encoders and joint efforts (the flight
//! software sees no truth), then hold the arm compliantly and detumble the stack with the
//! base.
//!
//! Fingers: a position loop on a reference that holds `open_m`, then ramps down at
//! `close_speed_m_s` without end; the effort is clipped at `force_n`, so a finger stopped
//! by the handle squeezes it with `force_n` once its reference has run `force_n / kp` past
//! it; once grasped, each finger squeezes with `force_n` plus a centring term on its offset
//! from the fingers' mean position. Detumble: the base torque is `-I_stack k w` about the stack's CoM (k from the
//! bandwidth, `w` the gyro's rate: once grasped the stack turns as one), the force
//! `-m_stack k v_com`, the torque corrected for the force's lever about the stack's CoM;
//! `I_stack`, `m_stack` and the CoM are estimated once, at the grasp, from the flight
//! software's model and the target's nominal mass and inertia at its estimated pose.

use nalgebra::{Matrix3, Vector3};
use spacehil_config::{GraspSpec, Scenario, Seg};
use spacehil_interface::{Command, Measurement, MAX_JOINTS};
use spacehil_multibody as mb;

use crate::GncError;

/// At most this many fingers.
pub const MAX_FINGERS: usize = 4;

/// Where the capture phase is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// Synchronizing and approaching, fingers open.
    Sync,
    /// Fingers closing (since `t_s`).
    Closing { since_s: f64 },
    /// The grasp detected (at `t_s`): holding and detumbling.
    Grasped { at_s: f64 },
    /// A finger closed on nothing: fingers open again, synchronizing.
    Missed { at_s: f64 },
}

/// The stack's mass properties, estimated at the grasp.
#[derive(Clone, Copy, Debug)]
struct Stack {
    mass: f64,
    /// Inertia about the stack's CoM, in the base frame B [kg m^2].
    inertia_b: Matrix3<f64>,
    /// From the base CoM to the stack's CoM, in B [m].
    com_from_base_b: Vector3<f64>,
}

/// The capture phase's state and gains.
pub struct Grasp {
    spec: GraspSpec,
    fingers: [usize; MAX_FINGERS],
    n_fingers: usize,
    /// Finger position gains (kp [N/m], kd [N s/m]).
    finger_gains: [(f64, f64); MAX_FINGERS],
    target_mass: f64,
    target_inertia_t: Matrix3<f64>,
    approach_done_s: f64,
    phase: Phase,
    within_since_s: Option<f64>,
    held_since_s: Option<f64>,
    q_hold: [f64; MAX_JOINTS],
    /// The joints' rates from their encoders, low-pass filtered (see [`RATE_FILTER_S`]),
    /// and the last encoder reading.
    rate_filtered: [f64; MAX_JOINTS],
    q_last: Option<[f64; MAX_JOINTS]>,
    stack: Option<Stack>,
}

/// Time constant of the joint-rate filter of the hold [s]. A grasp leaves the wrist
/// between the arm and the stiff contact with the handle: its fast mode, sampled at the
/// control rate, would alias into the rates, and a damping gain fit for the stack's
/// inertia would drive it; the encoders' differences, filtered over 0.1 s, show the
/// stack's slow motion only.
pub const RATE_FILTER_S: f64 = 1.0;

/// What the capture phase needs of the cycle: the estimated end-effector error, the base
/// attitude B -> O and the estimated target pose.
pub struct CycleState<'a> {
    pub t_s: f64,
    pub position_error_m: f64,
    pub attitude_error_rad: f64,
    pub base_rot: &'a Matrix3<f64>,
    pub base_position_o: &'a Vector3<f64>,
    pub target_position_o: &'a Vector3<f64>,
    pub target_rot: &'a Matrix3<f64>,
}

impl Grasp {
    /// The capture phase of scenario `s` for the flight software's `model`; errors name the
    /// scenario's file, line and key.
    pub fn new(s: &Scenario, spec: &GraspSpec, model: &mb::Model) -> Result<Grasp, GncError> {
        use Seg::Key as K;
        let mut fingers = [0; MAX_FINGERS];
        let mut finger_gains = [(0.0, 0.0); MAX_FINGERS];
        let w = 2.0 * std::f64::consts::PI * spec.finger_bandwidth_hz;
        for (i, name) in spec.fingers.iter().enumerate().take(MAX_FINGERS) {
            let at = [K("gnc"), K("grasp"), K("fingers"), Seg::Index(i)];
            let id = model.joint_id(name).ok_or_else(|| {
                let names: Vec<&str> = model.joint_names().collect();
                let why = format!(
                    "no joint \"{name}\"; the GNC's robot has {}",
                    names.join(", ")
                );
                s.error_at(&at, why)
            })?;
            let j = model.joint(id);
            if j.joint_type != mb::JointType::Prismatic {
                let why = format!("\"{name}\" is not prismatic; expected a finger joint");
                return Err(s.error_at(&at, why).into());
            }
            fingers[i] = id.0;
            let m = model.link(j.child_link).mass.max(1e-3);
            finger_gains[i] = (m * w * w, 2.0 * m * w);
        }
        let capture = &s.spec.target.capture;
        let approach_done_s = capture.approach.as_ref().map_or(0.0, |a| {
            let d: f64 = (0..3)
                .map(|i| (a.standoff_m[i] - capture.standoff_m[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            a.start_s + d / a.speed_m_s
        });
        let t = &s.spec.target;
        Ok(Grasp {
            spec: spec.clone(),
            fingers,
            n_fingers: spec.fingers.len().min(MAX_FINGERS),
            finger_gains,
            target_mass: t.mass_kg,
            target_inertia_t: Matrix3::from_diagonal(&Vector3::from(t.principal_inertia_kg_m2())),
            approach_done_s,
            phase: Phase::Sync,
            within_since_s: None,
            held_since_s: None,
            q_hold: [0.0; MAX_JOINTS],
            rate_filtered: [0.0; MAX_JOINTS],
            q_last: None,
            stack: None,
        })
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    fn is_finger(&self, joint: usize) -> bool {
        self.fingers[..self.n_fingers].contains(&joint)
    }

    /// Advances the phase on this cycle's measurement and estimates (`period_s` apart).
    pub fn update(
        &mut self,
        c: &CycleState,
        m: &Measurement,
        period_s: f64,
        model: &mb::Model,
        data: &mb::Data,
    ) {
        let q_last = *self.q_last.get_or_insert(m.joint_position);
        let a = (period_s / RATE_FILTER_S).min(1.0);
        for (j, r) in self.rate_filtered.iter_mut().enumerate() {
            let rate = (m.joint_position[j] - q_last[j]) / period_s;
            *r += a * (rate - *r);
        }
        self.q_last = Some(m.joint_position);

        self.advance(c, m, model, data);
    }

    fn advance(&mut self, c: &CycleState, m: &Measurement, model: &mb::Model, data: &mb::Data) {
        let t = c.t_s;
        match self.phase {
            Phase::Sync => {
                let within = t >= self.approach_done_s
                    && c.position_error_m <= self.spec.close_within_m
                    && c.attitude_error_rad <= self.spec.close_within_deg.to_radians();
                let since = if within {
                    *self.within_since_s.get_or_insert(t)
                } else {
                    self.within_since_s = None;
                    t
                };
                if within && t - since >= self.spec.close_dwell_s {
                    self.phase = Phase::Closing { since_s: t };
                }
            }
            Phase::Closing { .. } => {
                let fingers = &self.fingers[..self.n_fingers];
                if fingers
                    .iter()
                    .any(|&j| m.joint_position[j] < self.spec.min_position_m)
                {
                    self.phase = Phase::Missed { at_s: t };
                    return;
                }
                let blocked = fingers.iter().all(|&j| {
                    m.joint_rate[j].abs() < self.spec.detect_speed_m_s
                        && -m.joint_effort[j]
                            >= self.spec.detect_effort_fraction * self.spec.force_n
                });
                let since = if blocked {
                    *self.held_since_s.get_or_insert(t)
                } else {
                    self.held_since_s = None;
                    t
                };
                if blocked && t - since >= self.spec.detect_dwell_s {
                    self.phase = Phase::Grasped { at_s: t };
                    self.q_hold = m.joint_position;
                    self.stack = Some(self.estimate_stack(c, model, data));
                }
            }
            Phase::Grasped { .. } => {
                let fingers = &self.fingers[..self.n_fingers];
                if fingers
                    .iter()
                    .any(|&j| m.joint_position[j] < self.spec.min_position_m)
                {
                    self.phase = Phase::Missed { at_s: t };
                    self.stack = None;
                }
            }
            Phase::Missed { .. } => {}
        }
    }

    /// The stack's mass, CoM and inertia: every link of the model where it is now, and the
    /// target's nominal mass and inertia at its estimated pose.
    fn estimate_stack(&self, c: &CycleState, model: &mb::Model, data: &mb::Data) -> Stack {
        let mut mass = self.target_mass;
        let mut first = *c.target_position_o * self.target_mass;
        for (i, l) in model.links().iter().enumerate() {
            let id = mb::LinkId(i);
            mass += l.mass;
            first += mb::link_com(model, data, id) * l.mass;
        }
        let com = first / mass;
        let shift = |m: f64, p: &Vector3<f64>| {
            let r = p - com;
            (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * m
        };
        let mut inertia = c.target_rot * self.target_inertia_t * c.target_rot.transpose()
            + shift(self.target_mass, c.target_position_o);
        for (i, l) in model.links().iter().enumerate() {
            let id = mb::LinkId(i);
            inertia += mb::link_inertia_inertial(model, data, id)
                + shift(l.mass, &mb::link_com(model, data, id));
        }
        Stack {
            mass,
            inertia_b: c.base_rot.transpose() * inertia * c.base_rot,
            com_from_base_b: c.base_rot.transpose() * (com - c.base_position_o),
        }
    }

    /// The finger efforts (and, once grasped, the arm's and the base's) into `cmd`.
    pub fn efforts(
        &self,
        t_s: f64,
        m: &Measurement,
        n_joints: usize,
        effort_max: &[f64; MAX_JOINTS],
        cmd: &mut Command,
    ) {
        let f_max = self.spec.force_n;
        let fingers = &self.fingers[..self.n_fingers];
        let mean = |v: &[f64; MAX_JOINTS]| {
            fingers.iter().map(|&j| v[j]).sum::<f64>() / fingers.len() as f64
        };
        let (q_mean, qd_mean) = (mean(&m.joint_position), mean(&self.rate_filtered));
        for (i, &j) in fingers.iter().enumerate() {
            let q_ref = match self.phase {
                Phase::Sync | Phase::Missed { .. } => self.spec.open_m,
                Phase::Closing { since_s } => {
                    self.spec.open_m - self.spec.close_speed_m_s * (t_s - since_s)
                }
                Phase::Grasped { .. } => {
                    // Squeeze, and keep the handle centred: the fingers alone hold it with
                    // equal forces at any offset.
                    let (kp, kd) = self.finger_gains[i];
                    let centring = kp * (m.joint_position[j] - q_mean)
                        + kd * (self.rate_filtered[j] - qd_mean);
                    cmd.joint_effort[j] = (-f_max - centring).clamp(-effort_max[j], 0.0);
                    continue;
                }
            };
            let (kp, kd) = self.finger_gains[i];
            let e = kp * (q_ref - m.joint_position[j]) - kd * m.joint_rate[j];
            cmd.joint_effort[j] = e.clamp(-f_max.min(effort_max[j]), f_max.min(effort_max[j]));
        }
        if !matches!(self.phase, Phase::Grasped { .. }) {
            return;
        }
        let (k, d) = (
            self.spec.hold_stiffness_nm_rad,
            self.spec.hold_damping_nm_s_rad,
        );
        for j in (0..n_joints).filter(|&j| !self.is_finger(j)) {
            let e = k * (self.q_hold[j] - m.joint_position[j]) - d * self.rate_filtered[j];
            let lim = self.spec.hold_torque_nm.min(effort_max[j]);
            cmd.joint_effort[j] = e.clamp(-lim, lim);
        }
    }

    /// The base wrench that detumbles the stack, in B: (force [N], torque [N m]); None
    /// before the grasp.
    pub fn detumble(
        &self,
        rate_b: &Vector3<f64>,
        base_velocity_o: &Vector3<f64>,
        base_rot: &Matrix3<f64>,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let st = self.stack?;
        let k = 2.0 * std::f64::consts::PI * self.spec.detumble_bandwidth_hz;
        let v_com_b = base_rot.transpose() * base_velocity_o + rate_b.cross(&st.com_from_base_b);
        let force = clip(-v_com_b * (st.mass * k), self.spec.detumble_force_n);
        // About the stack's CoM the force at the base adds (base - com) x F.
        let torque_des = clip(-(st.inertia_b * rate_b) * k, self.spec.detumble_torque_nm);
        let torque = torque_des + st.com_from_base_b.cross(&force);
        Some((force, torque))
    }
}

fn clip(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        v
    }
}
