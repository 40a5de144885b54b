//! What a tick publishes: limit events, the sensors' samples (the Measurement) and the
//! true state with its metrics (the Truth).

use super::*;

impl Plant {
    /// Counts entries into position and velocity limits.
    pub(super) fn check_limits(&mut self) {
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
    pub(super) fn robot_joints(&self) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let (mut q, mut qd) = ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
        for (i, &j) in self.dy.iface.iter().enumerate() {
            q[i] = self.state.qm[j];
            qd[i] = self.state.u.joints()[j];
        }
        (q, qd)
    }

    pub(super) fn sample_sensors(&mut self) {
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
    pub(super) fn publish(&mut self) {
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
pub(super) fn publish_contacts(tr: &mut Truth, c: &mut Contact) {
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
pub(super) fn publish_flex(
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
