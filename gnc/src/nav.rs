//! Navigation from measurements only.
//!
//! - Base attitude: the star tracker's attitude, carried over its latency and between its
//!   samples by integrating the gyro. Base rate: the gyro. Base position and velocity: the
//!   relative-navigation sensor, the position extrapolated over the sample's age.
//! - Joints: encoders and rate sensors as they are.
//! - Target: a multiplicative extended Kalman filter on the target attitude (T -> O) and
//!   body rate. Prediction integrates the attitude with the rate and the rate with Euler's
//!   equations of the nominal (torque-free) target; the camera's attitude (relative to B,
//!   composed with the base attitude at the sample time) corrects it, its latency handled by
//!   comparing with the estimate carried back to the sample time.

use nalgebra::{Matrix3, Matrix3x6, Matrix6, Quaternion, UnitQuaternion, Vector3, Vector6};
use spacehil_interface::Measurement;

fn quat(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

/// Rotation by the rotation vector `w` (body-frame increment).
fn exp(w: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*w)
}

/// The target attitude and rate filter.
#[derive(Clone, Debug)]
pub struct TargetFilter {
    /// Attitude T -> O and rate in T [rad/s].
    pub q: UnitQuaternion<f64>,
    pub w: Vector3<f64>,
    p: Matrix6<f64>,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    meas_var: f64,
    rate_psd: f64,
    pub initialised: bool,
    last_sample_ns: i64,
}

impl TargetFilter {
    pub fn new(inertia: Matrix3<f64>, meas_noise_rad: f64, rate_process_noise: f64) -> Self {
        Self {
            q: UnitQuaternion::identity(),
            w: Vector3::zeros(),
            p: Matrix6::identity(),
            inertia,
            inertia_inv: inertia.try_inverse().expect("positive inertia"),
            meas_var: meas_noise_rad * meas_noise_rad,
            rate_psd: rate_process_noise * rate_process_noise,
            initialised: false,
            last_sample_ns: -1,
        }
    }

    /// Angular acceleration of the nominal torque-free target, in T.
    pub fn alpha(&self) -> Vector3<f64> {
        self.inertia_inv * (-self.w.cross(&(self.inertia * self.w)))
    }

    fn predict(&mut self, dt: f64) {
        let a = self.alpha();
        self.q *= exp(&(self.w * dt + a * (0.5 * dt * dt)));
        self.w += a * dt;
        // Error state [dtheta; dw]: dtheta' = -[w]x dtheta + dw.
        let mut f = Matrix6::identity();
        let wx = spacehil_multibody::skew(&self.w);
        f.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() - wx * dt));
        f.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(Matrix3::identity() * dt));
        let mut q = Matrix6::zeros();
        let s = self.rate_psd;
        for i in 0..3 {
            q[(i, i)] = s * dt * dt * dt / 3.0;
            q[(i, i + 3)] = s * dt * dt / 2.0;
            q[(i + 3, i)] = s * dt * dt / 2.0;
            q[(i + 3, i + 3)] = s * dt;
        }
        self.p = f * self.p * f.transpose() + q;
    }

    /// Corrects with an attitude `z` (T -> O) sampled `latency` seconds ago.
    fn update(&mut self, z: &UnitQuaternion<f64>, latency: f64) {
        let at_sample = self.q * exp(&(-self.w * latency));
        let r = (at_sample.inverse() * z).scaled_axis();
        let mut h = Matrix3x6::zeros();
        h.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        h.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-Matrix3::identity() * latency));
        let s = h * self.p * h.transpose() + Matrix3::identity() * self.meas_var;
        let Some(s_inv) = s.try_inverse() else { return };
        let k = self.p * h.transpose() * s_inv;
        let dx: Vector6<f64> = k * r;
        self.q *= exp(&Vector3::new(dx[0], dx[1], dx[2]));
        self.w += Vector3::new(dx[3], dx[4], dx[5]);
        self.p = (Matrix6::identity() - k * h) * self.p;
    }
}

/// Everything the controller needs, estimated.
#[derive(Clone, Debug)]
pub struct Nav {
    pub base_q: UnitQuaternion<f64>,
    pub base_rate_b: Vector3<f64>,
    pub base_position_o: Vector3<f64>,
    pub base_velocity_o: Vector3<f64>,
    pub target: TargetFilter,
    /// Target CoM position and velocity in O (alpha-beta filter on the relative position
    /// fix): contact can push the target off O's origin.
    pub target_position_o: Vector3<f64>,
    pub target_velocity_o: Vector3<f64>,
    last_target_position_ns: i64,
    last_star_ns: i64,
    started: bool,
}

/// Alpha-beta gains of the target position filter (per fix; the noise passes as ~0.2 of
/// its std, a velocity change settles in ~2 s at 10 Hz fixes).
const TARGET_POSITION_ALPHA: f64 = 0.1;
const TARGET_POSITION_BETA: f64 = 0.005;

impl Nav {
    pub fn new(target: TargetFilter) -> Self {
        Self {
            base_q: UnitQuaternion::identity(),
            base_rate_b: Vector3::zeros(),
            base_position_o: Vector3::zeros(),
            base_velocity_o: Vector3::zeros(),
            target,
            target_position_o: Vector3::zeros(),
            target_velocity_o: Vector3::zeros(),
            last_target_position_ns: -1,
            last_star_ns: -1,
            started: false,
        }
    }

    /// One navigation cycle at the measurement's tick, `dt` [s] after the previous one.
    pub fn update(&mut self, m: &Measurement, dt: f64) {
        let t = m.header.t_ns;
        let age = |ts: i64| (t - ts) as f64 * 1e-9;
        self.base_rate_b = Vector3::from(m.base_rate_b);
        if m.base_q_t_ns >= 0 && m.base_q_t_ns != self.last_star_ns {
            self.base_q = quat(&m.base_q_b_to_o) * exp(&(self.base_rate_b * age(m.base_q_t_ns)));
            self.last_star_ns = m.base_q_t_ns;
        } else if self.started {
            self.base_q *= exp(&(self.base_rate_b * dt));
        }
        self.base_velocity_o = Vector3::from(m.base_velocity_o);
        self.base_position_o = Vector3::from(m.base_position_o)
            + self.base_velocity_o * age(m.base_position_t_ns.max(0));
        if self.last_target_position_ns >= 0 {
            self.target_position_o += self.target_velocity_o * dt;
        }
        let fix_ns = m.target_position_t_ns;
        if fix_ns >= 0 && fix_ns != self.last_target_position_ns {
            let latency = age(fix_ns);
            let base_then = self.base_q * exp(&(-self.base_rate_b * latency));
            let z = self.base_position_o - self.base_velocity_o * latency
                + base_then * Vector3::from(m.target_position_b);
            if self.last_target_position_ns < 0 {
                self.target_position_o = z;
            } else {
                let period = (fix_ns - self.last_target_position_ns) as f64 * 1e-9;
                let r = z - (self.target_position_o - self.target_velocity_o * latency);
                self.target_position_o += r * TARGET_POSITION_ALPHA;
                self.target_velocity_o += r * (TARGET_POSITION_BETA / period);
            }
            self.last_target_position_ns = fix_ns;
        }
        let f = &mut self.target;
        if f.initialised {
            f.predict(dt);
        }
        if m.target_q_t_ns >= 0 && m.target_q_t_ns != f.last_sample_ns {
            let latency = age(m.target_q_t_ns);
            let base_then = self.base_q * exp(&(-self.base_rate_b * latency));
            let z = base_then * quat(&m.target_q_t_to_b);
            if f.initialised {
                f.update(&z, latency);
            } else {
                f.q = z;
                f.w = Vector3::zeros();
                let mut p = Matrix6::zeros();
                for i in 0..3 {
                    p[(i, i)] = f.meas_var;
                    p[(i + 3, i + 3)] = 0.1 * 0.1;
                }
                f.p = p;
                f.initialised = true;
            }
            f.last_sample_ns = m.target_q_t_ns;
        }
        self.started = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
        [q.i, q.j, q.k, q.w]
    }

    #[test]
    fn the_base_attitude_is_carried_over_the_star_tracker_s_latency_by_the_gyro() {
        let w = Vector3::new(0.01, -0.02, 0.03);
        let q0 = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        // A constant body rate: q(t) = q0 exp(w t) exactly.
        let at = |t: f64| q0 * exp(&(w * t));
        let mut nav = Nav::new(TargetFilter::new(Matrix3::identity(), 1e-3, 1e-4));
        let mut m = Measurement::empty(7);
        m.header.t_ns = 2_000_000_000;
        m.base_rate_b = [w.x, w.y, w.z];
        m.base_q_t_ns = 1_950_000_000;
        m.base_q_b_to_o = xyzw(&at(1.95));
        nav.update(&m, 0.01);
        assert!(
            nav.base_q.angle_to(&at(2.0)) < 1e-14,
            "{}",
            nav.base_q.angle_to(&at(2.0))
        );
        // Between samples, the gyro alone.
        m.header.t_ns = 2_010_000_000;
        nav.update(&m, 0.01);
        assert!(nav.base_q.angle_to(&at(2.01)) < 1e-14);
    }

    /// A torque-free rigid body (Euler's equations) by RK4 at `h`, independent of the
    /// filter's own prediction: the attitude T -> O and the rate in T after `t` [s].
    fn tumble(
        inertia: &Matrix3<f64>,
        q0: UnitQuaternion<f64>,
        w0: Vector3<f64>,
        t: f64,
        h: f64,
    ) -> (UnitQuaternion<f64>, Vector3<f64>) {
        let inv = inertia.try_inverse().unwrap();
        let f = |q: &Quaternion<f64>, w: &Vector3<f64>| {
            let dq = q * Quaternion::from_parts(0.0, *w) * 0.5;
            (dq, inv * (-w.cross(&(inertia * w))))
        };
        let (mut q, mut w) = (*q0.quaternion(), w0);
        for _ in 0..(t / h).round() as usize {
            let (k1q, k1w) = f(&q, &w);
            let (k2q, k2w) = f(&(q + k1q * (h / 2.0)), &(w + k1w * (h / 2.0)));
            let (k3q, k3w) = f(&(q + k2q * (h / 2.0)), &(w + k2w * (h / 2.0)));
            let (k4q, k4w) = f(&(q + k3q * h), &(w + k3w * h));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
            w += (k1w + k2w * 2.0 + k3w * 2.0 + k4w) * (h / 6.0);
        }
        (UnitQuaternion::from_quaternion(q), w)
    }

    #[test]
    fn the_target_filter_finds_a_tumbling_target_s_rate_from_attitude_fixes_alone() {
        let inertia = Matrix3::from_diagonal(&Vector3::new(800.0, 1000.0, 1200.0));
        let (q0, w0) = (
            UnitQuaternion::from_euler_angles(0.5, 0.1, -0.4),
            Vector3::new(0.02, 0.05, -0.03),
        );
        let mut nav = Nav::new(TargetFilter::new(inertia, 1e-3, 1e-4));
        let mut m = Measurement::empty(7);
        // The base at rest at O's attitude: the camera's T -> B is T -> O.
        let (mut q, mut w) = (q0, w0);
        for k in 0..=3000 {
            let t_ns = k * 10_000_000;
            if k > 0 {
                (q, w) = tumble(&inertia, q, w, 0.01, 1e-4);
            }
            m.header.t_ns = t_ns;
            if k % 10 == 0 {
                // 10 Hz fixes, no latency, no noise.
                m.target_q_t_ns = t_ns;
                m.target_q_t_to_b = xyzw(&q);
            }
            nav.update(&m, 0.01);
        }
        let f = &nav.target;
        let rate_err = (f.w - w).norm();
        let att_err = f.q.angle_to(&q);
        assert!(rate_err < 1e-4 * w0.norm(), "rate off by {rate_err} rad/s");
        assert!(att_err < 1e-5, "attitude off by {att_err} rad");
        // What the filter predicts is the torque-free target's acceleration.
        let alpha = inertia.try_inverse().unwrap() * (-w.cross(&(inertia * w)));
        assert!(
            (f.alpha() - alpha).norm() < 1e-3 * alpha.norm(),
            "{}",
            f.alpha()
        );
    }
}
