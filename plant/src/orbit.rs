//! The reference orbit (the target's) and the relative orbital environment in frame O.
//!
//! O is centred on the target CoM, its axes fixed in inertial space and parallel to LVLH at
//! t = 0 (x radial out, y along-track, z orbit normal). In O each body feels only the tidal
//! acceleration `a(rho) = -mu (R + rho)/|R + rho|^3 + mu R/|R|^3`, R the target CoM from
//! the central body, plus the gravity-gradient torque `3 mu/|r|^5 (r x I r)`.

use nalgebra::{Matrix3, Vector3};

/// Planar two-body state of the reference orbit: radius, its rate, the angle from perigee
/// and its rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitState {
    pub r: f64,
    pub r_dot: f64,
    pub theta: f64,
    pub theta_dot: f64,
}

impl OrbitState {
    /// From perigee radius, eccentricity and true anomaly.
    pub fn from_elements(mu: f64, r_perigee: f64, e: f64, nu: f64) -> Self {
        let p = r_perigee * (1.0 + e);
        let r = p / (1.0 + e * nu.cos());
        Self {
            r,
            r_dot: (mu / p).sqrt() * e * nu.sin(),
            theta: nu,
            theta_dot: (mu * p).sqrt() / (r * r),
        }
    }

    /// Time derivative: `r'' = r th'^2 - mu/r^2`, `th'' = -2 r' th'/r`.
    pub fn derivative(&self, mu: f64) -> OrbitState {
        OrbitState {
            r: self.r_dot,
            r_dot: self.r * self.theta_dot * self.theta_dot - mu / (self.r * self.r),
            theta: self.theta_dot,
            theta_dot: -2.0 * self.r_dot * self.theta_dot / self.r,
        }
    }

    pub fn add_scaled(&self, d: &OrbitState, h: f64) -> OrbitState {
        OrbitState {
            r: self.r + d.r * h,
            r_dot: self.r_dot + d.r_dot * h,
            theta: self.theta + d.theta * h,
            theta_dot: self.theta_dot + d.theta_dot * h,
        }
    }

    /// The target CoM from the central body, in O axes, given the angle at t = 0.
    pub fn position_o(&self, theta0: f64) -> Vector3<f64> {
        let (s, c) = (self.theta - theta0).sin_cos();
        Vector3::new(self.r * c, self.r * s, 0.0)
    }

    /// Rotation from LVLH to O (about z by the angle travelled since t = 0).
    pub fn rot_lvlh_to_o(&self, theta0: f64) -> Matrix3<f64> {
        let (s, c) = (self.theta - theta0).sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }
}

/// Tidal acceleration at `rho` (relative to the target CoM) for a target at `big_r`, in
/// the cancellation-free form `-mu/|r|^3 (rho - f(q) R)`, `f(q) = q (3 + 3q + q^2) /
/// (1 + (1 + q)^(3/2))`, `q = rho . (2R + rho) / |R|^2` (Battin).
#[inline]
pub fn tidal_acceleration(mu: f64, big_r: &Vector3<f64>, rho: &Vector3<f64>) -> Vector3<f64> {
    let r = big_r + rho;
    let r2 = r.norm_squared();
    let rn = r2.sqrt();
    let q = rho.dot(&(big_r * 2.0 + rho)) / big_r.norm_squared();
    let s = (1.0 + q) * (1.0 + q).sqrt();
    let f = q * (3.0 + 3.0 * q + q * q) / (1.0 + s);
    -(rho - big_r * f) * (mu / (r2 * rn))
}

/// Gravity-gradient torque about a body's CoM at `r` from the central body, with inertia
/// `i` about its CoM (both in the same axes).
#[inline]
pub fn gravity_gradient_torque(mu: f64, r: &Vector3<f64>, i: &Matrix3<f64>) -> Vector3<f64> {
    let r2 = r.norm_squared();
    let k = 3.0 * mu / (r2 * r2 * r2.sqrt());
    r.cross(&(i * r)) * k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tidal_form_matches_the_difference_of_two_gravities() {
        let mu = 3.986004418e14;
        let big_r = Vector3::new(6.9e6, 1.0e5, 0.0);
        let rho = Vector3::new(1000.0, -300.0, 50.0);
        let g = |x: &Vector3<f64>| -x * (mu / x.norm().powi(3));
        let direct = g(&(big_r + rho)) - g(&big_r);
        let ours = tidal_acceleration(mu, &big_r, &rho);
        assert!((direct - ours).norm() < 1e-12 * ours.norm().max(1e-9) + 1e-15);
        // Linear (Hill) limit for small offsets: radial 2n^2 x, along-track -n^2 y.
        let n2 = mu / big_r.norm().powi(3);
        let small = Vector3::new(0.0, 0.0, 1.0);
        let a = tidal_acceleration(mu, &Vector3::new(big_r.norm(), 0.0, 0.0), &small);
        assert!((a.z + n2).abs() < 1e-9 * n2);
    }
}
