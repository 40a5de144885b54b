//! What a tick publishes: the sensors' samples (the Measurement) and the true state with
//! its metrics (the Truth).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use spacehil_interface::{EventKind, Truth, CONTACT_BODY_TARGET, MAX_CONTACTS, MAX_JOINTS};
use spacehil_mission::PoseError;
use spacehil_multibody as mb;

use crate::contact::Contact;
use crate::dynamics::Dynamics;
use crate::sensors::SensedState;
use crate::state::{quat_xyzw, v3, PlantState};
use crate::Plant;

impl Plant {
    /// The robot joints' positions, rates (gathered from the model's) and applied efforts.
    pub(crate) fn robot_joints(&self) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let (mut q, mut qd, mut effort) = ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
        for (i, &j) in self.dy.iface.iter().enumerate() {
            q[i] = self.state.qm[j];
            qd[i] = self.state.u.joints()[j];
            effort[i] = self.dy.robot_joint_effort(i, q[i], qd[i]);
        }
        (q, qd, effort)
    }

    /// Samples every sensor due now.
    pub(crate) fn sample_sensors(&mut self) {
        let t = self.t_ns();
        if !self.sensors.any_due(t) {
            return;
        }
        let n = self.plant_model.robot.n_joints();
        let (q, qd, effort) = self.robot_joints();
        let scene = SensedState {
            state: &self.state,
            joint_position: &q[..n],
            joint_rate: &qd[..n],
            joint_effort: &effort[..n],
        };
        self.sensors.sample(t, &scene);
    }

    /// Fills truth and measurement for the current tick.
    pub(crate) fn publish(&mut self) {
        let t = self.t_ns();
        let n = self.plant_model.robot.n_joints();
        let (q, qd, effort) = self.robot_joints();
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
        tr.joint_effort_applied[..n].copy_from_slice(&effort[..n]);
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
        let (r_ee, p_ee) = mb::link_pose(&dy.model, &dy.data, self.plant_model.ee_link);
        tr.ee_position_o = v3(&p_ee);
        tr.ee_q_to_o = quat_xyzw(mb::quaternion_of(&r_ee).quaternion());
        tr.limit_events = self.limit_count;
        tr.faults_active = self.fault_schedule.active(self.tick);
        let r_t = UnitQuaternion::new_unchecked(s.target_quat)
            .to_rotation_matrix()
            .into_inner();
        let (r_des, p_des) =
            self.plant_model
                .task
                .desired_pose_o(&r_t, &s.target_position, t as f64 * 1e-9);
        self.ee_error = PoseError::new(&r_ee, &p_ee, &r_des, &p_des);
        tr.ee_error_axial_m = self.ee_error.axial;
        tr.ee_error_normal_m = self.ee_error.normal;
        tr.ee_error_attitude_rad = self.ee_error.angle;
        tr.ee_desired_position_o = v3(&p_des);
        tr.ee_desired_q_to_o = quat_xyzw(mb::quaternion_of(&r_des).quaternion());
        if !dy.flex_links.is_empty() {
            publish_flex(tr, dy, s, self.plant_model.ee_link, &r_ee, &p_ee);
        }
        tr.target_position_o = v3(&s.target_position);
        tr.target_velocity_o = v3(&s.target_velocity);
        if let Some(c) = &mut dy.contact {
            if publish_contacts(tr, c, &self.plant_model.robot_link_of) {
                self.contact_ticks_cut += 1;
            }
        }

        let m = &mut self.measurement;
        m.header.tick = self.tick;
        m.header.t_ns = t;
        self.sensors.write(t, m);
        self.fault_events(t);
    }

    /// A FaultBegin or FaultEnd event for each fault that began or ended at this tick.
    fn fault_events(&mut self, t_ns: i64) {
        let now = self.truth.faults_active;
        let changed = now ^ self.faults_active;
        self.faults_active = now;
        if changed == 0 {
            return;
        }
        let cp_s = (self.plant_model.dt_ns * self.plant_model.steps_per_control) as f64 * 1e-9;
        for i in (0..64).filter(|i| changed & (1u64 << i) != 0) {
            let Some((_, start, end)) = self.fault_schedule.get(i) else {
                continue;
            };
            let t_s = t_ns as f64 * 1e-9;
            let end_s = if end == u64::MAX {
                -1.0
            } else {
                end as f64 * cp_s
            };
            if now & (1u64 << i) != 0 {
                self.push_event(EventKind::FaultBegin, i, start as f64 * cp_s, end_s, t_ns);
            } else {
                self.push_event(EventKind::FaultEnd, i, t_s, end_s, t_ns);
            }
        }
    }
}

/// The contacts of the last observation, into the truth, their links as the robot's
/// (`robot_link_of` each model link); true when more touch than the truth carries.
pub(crate) fn publish_contacts(tr: &mut Truth, c: &mut Contact, robot_link_of: &[u32]) -> bool {
    let link = |l: Option<mb::LinkId>| l.map_or(CONTACT_BODY_TARGET, |l| robot_link_of[l.0]);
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
    let cut = points.len() > MAX_CONTACTS;
    tr.contact_begins = c.begins();
    tr.contact_peak_normal_force_n = c.take_peak();
    cut
}

/// The flexible links' part of the truth: tip deflections, elastic energies, elastic
/// coordinates, and the end-effector's offset from the rigid arm at the same robot joint
/// positions. Needs forward kinematics at `s` in `dy.data`; leaves the rigid arm's there.
pub(crate) fn publish_flex(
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
