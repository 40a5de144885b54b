//! One plant step: the held command, RK4 sub-steps (with contact sub-stepping) or one
//! generalized-alpha step, then the sensors and the truth.

use super::*;

impl Plant {
    /// Saturates and holds a command for the next control period.
    pub(super) fn hold(&mut self, cmd: &Command) {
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
    pub(super) fn observe_contact(&mut self, t_ns: i64, step_s: f64, rescan: bool) {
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
    pub(super) fn rk4_step(&mut self, t0: i64, h_ns: u64) {
        let dt = h_ns as f64 * 1e-9;
        let half = t0 + (h_ns / 2) as i64;
        let t1 = t0 + h_ns as i64;
        let (s, tmp, k, dy) = (&mut self.state, &mut self.tmp, &mut self.k, &mut self.dy);
        dy.derivative(s, t0, &mut k[0]);
        axpy(tmp, Some(s), &k[0], dt / 2.0, Part::Whole);
        dy.derivative(tmp, half, &mut k[1]);
        axpy(tmp, Some(s), &k[1], dt / 2.0, Part::Whole);
        dy.derivative(tmp, half, &mut k[2]);
        axpy(tmp, Some(s), &k[2], dt, Part::Whole);
        dy.derivative(tmp, t1, &mut k[3]);
        axpy(tmp, Some(s), &k[0], dt / 6.0, Part::Whole);
        axpy(tmp, None, &k[1], dt / 3.0, Part::Whole);
        axpy(tmp, None, &k[2], dt / 3.0, Part::Whole);
        axpy(tmp, None, &k[3], dt / 6.0, Part::Whole);
        tmp.base_quat = tmp.base_quat.normalize();
        tmp.target_quat = tmp.target_quat.normalize();
        std::mem::swap(s, tmp);
    }

    /// Target and orbit by RK4, the servicer by generalized-alpha (see
    /// [`crate::generalized_alpha`]).
    pub(super) fn generalized_alpha_step(&mut self) {
        let h = self.dt_ns as f64 * 1e-9;
        let t0 = self.t_ns();
        let t1 = t0 + self.dt_ns as i64;
        let (s, tmp, k, dy, ws) = (
            &mut self.state,
            &mut self.tmp,
            &mut self.k,
            &mut self.dy,
            &mut self.alpha,
        );
        let c = ws.c;
        // The target and the orbit do not depend on the servicer: step them first, so the
        // servicer's end state sees the orbit at t1.
        dy.world_derivative(s, &mut k[0]);
        axpy(tmp, Some(s), &k[0], h / 2.0, Part::World);
        dy.world_derivative(tmp, &mut k[1]);
        axpy(tmp, Some(s), &k[1], h / 2.0, Part::World);
        dy.world_derivative(tmp, &mut k[2]);
        axpy(tmp, Some(s), &k[2], h, Part::World);
        dy.world_derivative(tmp, &mut k[3]);
        axpy(tmp, Some(s), &k[0], h / 6.0, Part::World);
        axpy(tmp, None, &k[1], h / 3.0, Part::World);
        axpy(tmp, None, &k[2], h / 3.0, Part::World);
        axpy(tmp, None, &k[3], h / 6.0, Part::World);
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
pub(super) fn alpha_state(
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
