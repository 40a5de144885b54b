//! A joint-space PD hold: `tau_i = -I_i (w^2 (q_i - q_hold_i) + 2 zeta w q_dot_i)` on every
//! joint, no base actuation, with `I_i = 1 / (H^-1)_ii` the joint's effective inertia on the
//! free-floating robot (from the flight software's own model) so every joint gets the same
//! bandwidth `w`. The hold point is the first measured joint position. A placeholder flight
//! software for exercising the interface, clearly not the GNC.

use spacehil_interface::{Command, Hello, Measurement, MAX_JOINTS};
use spacehil_interface::{Controller, Refusal};
use spacehil_multibody as mb;

pub struct PdHold {
    /// Effective joint inertias [kg m^2 or kg].
    inertia: [f64; MAX_JOINTS],
    /// Bandwidth [rad/s] and damping ratio.
    pub omega: f64,
    pub zeta: f64,
    hold: Option<[f64; MAX_JOINTS]>,
}

impl PdHold {
    /// Gains for `model` at its neutral configuration, 1 Hz bandwidth, damping 0.7.
    pub fn new(model: &mb::Model) -> Self {
        let mut data = mb::Data::new(model);
        let h = mb::crba(model, &mut data, &mb::Configuration::neutral(model)).clone();
        let h_inv = h.cholesky().expect("H is positive definite").inverse();
        let mut inertia = [0.0; MAX_JOINTS];
        for (i, v) in inertia
            .iter_mut()
            .enumerate()
            .take(model.n_joints().min(MAX_JOINTS))
        {
            *v = 1.0 / h_inv[(6 + i, 6 + i)];
        }
        Self {
            inertia,
            omega: 2.0 * std::f64::consts::PI,
            zeta: 0.7,
            hold: None,
        }
    }
}

impl Controller for PdHold {
    fn on_hello(&mut self, hello: &Hello) -> Result<(), Refusal> {
        if hello.header.n as usize > MAX_JOINTS {
            return Err(format!("{} joints is more than {MAX_JOINTS}", hello.header.n).into());
        }
        Ok(())
    }

    fn on_measurement(&mut self, m: &Measurement, cmd: &mut Command) {
        let n = m.header.n as usize;
        let hold = *self.hold.get_or_insert(m.joint_position);
        let (kp, kd) = (self.omega * self.omega, 2.0 * self.zeta * self.omega);
        for (i, effort) in cmd.joint_effort[..n].iter_mut().enumerate() {
            let e = m.joint_position[i] - hold[i];
            *effort = -self.inertia[i] * (kp * e + kd * m.joint_rate[i]);
        }
        cmd.base_force_b = [0.0; 3];
        cmd.base_torque_b = [0.0; 3];
    }
}
