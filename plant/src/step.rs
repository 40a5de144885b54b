//! One control period: the command held, the plant steps (sub-stepped while contact is
//! near), limit and contact events, then the sensors and the truth.
//!
//! With an adaptive integrator (an embedded pair) the period is the controller's: its steps
//! ([`crate::integrator::Integrator::adaptive_step`]) end on the tick, on every
//! sensor sample time and on every disturbance edge within it; the step is at most `dt_ns`
//! while a joint is beyond a limit (the limit springs are as stiff as `dt_ns` allows, see
//! [`crate::checks`]). While contact is near (a pair could touch within the period) the
//! period runs the fixed path instead: RK4 plant steps of `dt_ns`, sub-stepped while
//! touching. The near test, the friction bristles and the contact events are defined per
//! plant step, and a touching contact's stiffness would hold the controller to about that
//! step anyway.

use spacehil_interface::{Command, EventKind, Truth};
use spacehil_multibody as mb;

use crate::contact::Contact;
use crate::state::target_motion;
use crate::Plant;

impl Plant {
    /// Saturates and holds a command for the next control period, as the actuators' faults
    /// active at this tick leave it.
    pub(crate) fn hold(&mut self, cmd: &Command) {
        let n = self.plant_model.robot.n_joints();
        for i in 0..n {
            let lim = self.dy.limits[i].effort;
            let c = cmd.joint_effort[i];
            let s = c.clamp(-lim, lim);
            if s != c {
                self.push_event(EventKind::JointEffortSaturated, i, c, lim, self.t_ns());
            }
            self.dy.held_effort[i] = s;
        }
        for a in 0..3 {
            let f = cmd.base_force_b[a];
            let fs = f.clamp(
                -self.plant_model.base_force_max,
                self.plant_model.base_force_max,
            );
            if fs != f {
                self.push_event(
                    EventKind::BaseForceSaturated,
                    a,
                    f,
                    self.plant_model.base_force_max,
                    self.t_ns(),
                );
            }
            self.dy.held_force_b[a] = fs;
            let t = cmd.base_torque_b[a];
            let ts = t.clamp(
                -self.plant_model.base_torque_max,
                self.plant_model.base_torque_max,
            );
            if ts != t {
                self.push_event(
                    EventKind::BaseTorqueSaturated,
                    a,
                    t,
                    self.plant_model.base_torque_max,
                    self.t_ns(),
                );
            }
            self.dy.held_torque_b[a] = ts;
        }
        crate::faults::apply(
            &self.actuator_faults,
            self.tick,
            &mut self.dy.held_effort,
            self.dy.held_force_b.as_mut_slice(),
            self.dy.held_torque_b.as_mut_slice(),
        );
    }

    /// Advances one control period under `cmd` (zero-order hold over the period's plant
    /// steps) and publishes truth and measurement for the new tick.
    pub fn step(&mut self, cmd: &Command) {
        self.events.clear();
        self.hold(cmd);
        self.integrator.inputs_changed();
        let adaptive = self.integrator.is_adaptive();
        if adaptive && !self.contact_near {
            self.adaptive_period();
        } else {
            self.fixed_periods += adaptive as u64;
            for _ in 0..self.plant_model.steps_per_control {
                self.substep();
            }
        }
        if adaptive {
            self.rescan_contact();
        }
        self.tick += 1;
        self.publish();
        if let Some(r) = &mut self.reference {
            r.step(cmd);
            let (m, rad) = ee_distance(&self.truth, &r.truth);
            let e = &mut self.reference_error;
            (e.end_m, e.end_rad) = (m, rad);
            e.largest_m = e.largest_m.max(m);
            e.largest_rad = e.largest_rad.max(rad);
        }
    }

    /// The period's adaptive steps, each ending on the tick or the next sample or
    /// edge before it.
    fn adaptive_period(&mut self) {
        let t_end =
            self.t_ns + (self.plant_model.steps_per_control * self.plant_model.dt_ns) as i64;
        while self.t_ns < t_end {
            let t = self.t_ns;
            let edge = self.sensors.next_due_after(t).min(t_end);
            let (edge, inputs_change) = match self.dy.next_edge_after(t) {
                Some(d) if d <= edge => (d, true),
                _ => (edge, false),
            };
            let beyond = self
                .in_position_limit
                .iter()
                .chain(&self.in_velocity_limit)
                .any(|&b| b);
            let max_ns = (edge - t) as u64;
            let max_ns = if beyond {
                max_ns.min(self.plant_model.dt_ns)
            } else {
                max_ns
            };
            let taken = self
                .integrator
                .adaptive_step(&mut self.dy, &mut self.state, t, max_ns)
                .expect("an adaptive integrator");
            self.t_ns += taken as i64;
            if inputs_change && self.t_ns == edge {
                self.integrator.inputs_changed();
            }
            if let (Some(e), Some(low)) = (
                &mut self.error_estimate,
                self.integrator.embedded_solution(),
            ) {
                let h_s = (self.t_ns - t) as f64 * 1e-9;
                e.add(
                    &mut self.dy,
                    self.plant_model.ee_link,
                    &self.state,
                    low,
                    h_s,
                );
            }
            self.check_limits();
            self.sample_sensors();
        }
    }

    /// With an adaptive integrator and a contact model, at the tick: whether a pair could touch
    /// within the next period (which then runs the fixed path).
    pub(crate) fn rescan_contact(&mut self) {
        let Some(mut c) = self.dy.contact.take() else {
            return;
        };
        self.place_contact(&mut c);
        let period_s = (self.plant_model.steps_per_control * self.plant_model.dt_ns) as f64 * 1e-9;
        self.contact_near = c.evaluate(Some(period_s));
        self.dy.contact_near = self.contact_near;
        self.dy.contact = Some(c);
    }

    /// Places the contact shapes at the current state.
    fn place_contact(&mut self, c: &mut Contact) {
        let dy = &mut self.dy;
        dy.set_configuration(&self.state);
        mb::forward_kinematics(&dy.model, &mut dy.data, &dy.cfg);
        mb::velocities(&dy.model, &mut dy.data, &self.state.u);
        c.place(&dy.model, &dy.data, &target_motion(&self.state));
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

    /// One plant step of `dt` with the held command: `substeps` steps of the integrator
    /// while contact is near (see [`crate::contact`]).
    pub fn substep(&mut self) {
        let start = self.t_ns();
        if self.contact_near {
            let n = self.dy.contact.as_ref().map_or(1, |c| c.substeps()) as u64;
            let h_ns = self.plant_model.dt_ns / n;
            for i in 0..n {
                let t0 = start + (i * h_ns) as i64;
                self.integrator
                    .step(&mut self.dy, &mut self.state, t0, h_ns);
                self.observe_contact(t0 + h_ns as i64, h_ns as f64 * 1e-9, i + 1 == n);
            }
            self.t_ns = start + self.plant_model.dt_ns as i64;
        } else {
            self.integrator
                .step(&mut self.dy, &mut self.state, start, self.plant_model.dt_ns);
            self.t_ns = start + self.plant_model.dt_ns as i64;
            self.observe_contact(self.t_ns(), self.plant_model.dt_ns as f64 * 1e-9, true);
        }
        self.check_limits();
        self.sample_sensors();
    }

    /// Contact at the state just reached after a step of `step_s`: begins and ends as
    /// events, statistics, and (with `rescan`, at the end of a plant step) which pairs are
    /// near and whether the next plant step must be sub-stepped.
    pub(crate) fn observe_contact(&mut self, t_ns: i64, step_s: f64, rescan: bool) {
        let Some(mut c) = self.dy.contact.take() else {
            return;
        };
        self.place_contact(&mut c);
        if rescan {
            self.contact_near = c.evaluate(Some(self.plant_model.dt_ns as f64 * 1e-9));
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
            self.push_event(kind, pair, value, limit, t);
        }
    }

    /// Counts entries into position and velocity limits.
    pub(crate) fn check_limits(&mut self) {
        for i in 0..self.plant_model.robot.n_joints() {
            let l = self.dy.limits[i];
            let j = self.dy.iface[i];
            let q = self.state.qm[j];
            let qd = self.state.u.joints()[j];
            let beyond = self.dy.position_limits && (q > l.upper || q < l.lower);
            if beyond && !self.in_position_limit[i] {
                let lim = if q > l.upper { l.upper } else { l.lower };
                self.push_event(EventKind::JointPositionLimit, i, q, lim, self.t_ns());
            }
            self.in_position_limit[i] = beyond;
            let fast = self.dy.velocity_limits && qd.abs() > l.velocity;
            if fast && !self.in_velocity_limit[i] {
                self.push_event(
                    EventKind::JointVelocityLimit,
                    i,
                    qd,
                    l.velocity,
                    self.t_ns(),
                );
            }
            self.in_velocity_limit[i] = fast;
        }
    }
}

/// Distance [m] and angle [rad] between two truths' end-effector poses.
fn ee_distance(a: &Truth, b: &Truth) -> (f64, f64) {
    let q = |t: &Truth| {
        let [x, y, z, w] = t.ee_q_to_o;
        nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, x, y, z))
    };
    let d = |i: usize| a.ee_position_o[i] - b.ee_position_o[i];
    let m = (d(0) * d(0) + d(1) * d(1) + d(2) * d(2)).sqrt();
    (m, q(a).angle_to(&q(b)))
}
