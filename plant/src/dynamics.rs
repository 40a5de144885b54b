//! The state derivative: joint efforts with limit reactions, disturbances, the tidal
//! field and gravity gradient, contact, and the target's and orbit's motion.

use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3};
use spacehil_interface::MAX_JOINTS;
use spacehil_multibody as mb;

use crate::contact::{Contact, TargetWrench};
use crate::orbit::{gravity_gradient_torque, tidal_acceleration};
use crate::state::{quat_rate, target_motion, Deriv, PlantState};

/// A disturbance wrench, resolved.
#[derive(Clone, Debug)]
pub(crate) struct Disturbance {
    pub link: mb::LinkId,
    pub body_frame: bool,
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    pub start_ns: i64,
    pub end_ns: i64,
}

/// Per-joint limits in force.
#[derive(Clone, Copy, Debug)]
pub(crate) struct JointLimit {
    pub effort: f64,
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
}

/// Everything the derivative needs: the model, its workspace, parameters, held command.
pub(crate) struct Dynamics {
    pub model: mb::Model,
    pub data: mb::Data,
    pub cfg: mb::Configuration,
    pub tau: mb::GenForce,
    pub ext: Vec<mb::LinkWrench>,
    pub mu: f64,
    pub theta0: f64,
    pub orbit_dynamics: bool,
    pub target_mass: f64,
    pub target_inertia: Matrix3<f64>,
    pub target_inertia_inv: Matrix3<f64>,
    pub contact: Option<Contact>,
    /// Some pair touches or could within the step: evaluate contact forces.
    pub contact_near: bool,
    /// Contact force and torque (about its CoM) on the target, in O, of the last
    /// servicer derivative.
    pub target_contact_force_o: Vector3<f64>,
    pub target_contact_torque_o: Vector3<f64>,
    pub limits: Vec<JointLimit>,
    pub position_limits: bool,
    pub velocity_limits: bool,
    pub limit_k: f64,
    pub limit_c: f64,
    pub brake_c: f64,
    pub disturbances: Vec<Disturbance>,
    /// Model joint index of each robot (interface) joint.
    pub iface: Vec<usize>,
    pub elastic: Vec<mb::ElasticJoint>,
    pub flex_links: Vec<mb::FlexLink>,
    pub held_effort: [f64; MAX_JOINTS],
    pub held_force_b: Vector3<f64>,
    pub held_torque_b: Vector3<f64>,
}

impl Dynamics {
    /// Effort on robot joint `i` at position `q` and rate `qd`: the held command plus the
    /// limit reactions.
    pub(crate) fn robot_joint_effort(&self, i: usize, q: f64, qd: f64) -> f64 {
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
    pub(crate) fn joint_torques(&mut self, qm: &DVector<f64>, um: &[f64]) {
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

    /// The first disturbance start or end after `t_ns`.
    pub(crate) fn next_edge_after(&self, t_ns: i64) -> Option<i64> {
        self.disturbances
            .iter()
            .flat_map(|d| [d.start_ns, d.end_ns])
            .filter(|&e| e > t_ns)
            .min()
    }

    pub(crate) fn set_configuration(&mut self, s: &PlantState) {
        self.cfg.base_com_inertial = s.r0;
        self.cfg.rot_base_to_inertial = UnitQuaternion::new_unchecked(s.base_quat)
            .to_rotation_matrix()
            .into_inner();
        self.cfg.joint_positions.copy_from(&s.qm);
    }

    pub(crate) fn derivative(&mut self, s: &PlantState, t_ns: i64, k: &mut Deriv) {
        self.servicer_derivative(s, t_ns, k);
        self.world_derivative(s, k);
    }

    /// The servicer's part of the state derivative.
    pub(crate) fn servicer_derivative(&mut self, s: &PlantState, t_ns: i64, k: &mut Deriv) {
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
    pub(crate) fn world_derivative(&self, s: &PlantState, k: &mut Deriv) {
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

    /// The reference orbit's part alone.
    pub(crate) fn orbit_derivative(&self, s: &PlantState, k: &mut Deriv) {
        k.orbit = s.orbit.derivative(self.mu);
    }
}
