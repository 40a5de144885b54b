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
