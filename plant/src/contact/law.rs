//! The contact law: Hunt-Crossley normal force and regularised Coulomb friction.
//!
//! Normal force `f_n = k d^p (1 + alpha d_dot)`, d the penetration and d_dot its rate.
//! Along one impact `m w dw/dd = -k d^p (1 + alpha w)` separates, and the impact leaves with
//! speed `e v_in` exactly when `X = alpha v_in` solves `F(X) = F(-e X)` with
//! `F(x) = x - ln(1 + x)`: the restitution depends on `alpha v_in` only, not on masses,
//! stiffness or exponent. So `X` is solved once per law and `alpha = X / v_in` is set at
//! each contact's onset from its approach speed.

use spacehil_config::ContactLaw;

/// A pair's law, ready to evaluate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Law {
    pub stiffness: f64,
    pub exponent: f64,
    pub restitution: f64,
    /// `X = alpha v_in` for this restitution.
    pub damping_x: f64,
    pub friction_static: f64,
    pub friction_dynamic: f64,
    pub critical_velocity: f64,
    pub min_impact_velocity: f64,
}

impl Law {
    pub fn new(l: &ContactLaw) -> Law {
        Law {
            stiffness: l.stiffness,
            exponent: l.exponent,
            restitution: l.restitution,
            damping_x: restitution_x(l.restitution),
            friction_static: l.friction_static,
            friction_dynamic: l.friction_dynamic,
            critical_velocity: l.critical_velocity_m_s,
            min_impact_velocity: l.min_impact_velocity_m_s,
        }
    }

    /// The damping `alpha` [s/m] of a contact that began at approach speed `v_in` [m/s].
    pub fn alpha(&self, v_in: f64) -> f64 {
        self.damping_x / v_in.max(self.min_impact_velocity)
    }

    /// Normal force [N] at penetration `d` [m] and penetration rate `d_dot` [m/s].
    pub fn normal_force(&self, alpha: f64, d: f64, d_dot: f64) -> f64 {
        if d <= 0.0 {
            return 0.0;
        }
        (self.stiffness * d.powf(self.exponent) * (1.0 + alpha * d_dot)).max(0.0)
    }

    /// The normal stiffness `d f_n / d d = p k d^(p-1)` at penetration `d` [N/m].
    pub fn normal_stiffness(&self, d: f64) -> f64 {
        if d <= 0.0 {
            return 0.0;
        }
        self.exponent * self.stiffness * d.powf(self.exponent - 1.0)
    }

    /// Point model: friction coefficient at sliding speed `s` [m/s]: `mu_s x (2 - x)` up to the critical
    /// velocity (`x = s / v_c`), then `mu_d + (mu_s - mu_d) exp(-(x - 1)^2)`: continuous
    /// with a continuous slope, and `mu_d` (to 1e-7) from 5 `v_c` on.
    pub fn friction(&self, s: f64) -> f64 {
        let x = s / self.critical_velocity;
        if x <= 1.0 {
            self.friction_static * x * (2.0 - x)
        } else {
            let y = x - 1.0;
            self.friction_dynamic + (self.friction_static - self.friction_dynamic) * (-y * y).exp()
        }
    }
}

fn f(x: f64) -> f64 {
    x - x.ln_1p()
}

/// The root `X > 0` of `F(X) = F(-e X)`, `0 < X < 1/e` (0 for `e = 1`), by bisection.
pub fn restitution_x(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let g = |x: f64| f(x) - f(-e * x);
    // g > 0 just above 0, g -> -inf as X -> 1/e.
    let (mut lo, mut hi) = (1e-9, 1.0 / e);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates one impact `m w' = -k d^p (1 + alpha w)` with small RK4 steps and compares
    /// the exit speed with `e v_in`.
    #[test]
    fn the_damping_gives_the_restitution() {
        for e in [0.2, 0.5, 0.8, 0.95] {
            let law = Law::new(&ContactLaw {
                restitution: e,
                ..ContactLaw::default()
            });
            let (m, v_in) = (3.0, 0.2);
            let alpha = law.alpha(v_in);
            let acc = |d: f64, w: f64| -law.normal_force(alpha, d, w) / m;
            let (mut d, mut w, h) = (0.0, v_in, 1e-6);
            while d >= 0.0 {
                let (k1d, k1w) = (w, acc(d, w));
                let (k2d, k2w) = (w + 0.5 * h * k1w, acc(d + 0.5 * h * k1d, w + 0.5 * h * k1w));
                let (k3d, k3w) = (w + 0.5 * h * k2w, acc(d + 0.5 * h * k2d, w + 0.5 * h * k2w));
                let (k4d, k4w) = (w + h * k3w, acc(d + h * k3d, w + h * k3w));
                d += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
                w += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
            }
            let e_out = -w / v_in;
            assert!((e_out - e).abs() < 1e-4 * e, "e {e}: got {e_out}");
        }
    }

    #[test]
    fn friction_is_continuous_and_reaches_the_dynamic_coefficient() {
        let law = Law::new(&ContactLaw::default());
        let vc = law.critical_velocity;
        assert_eq!(law.friction(0.0), 0.0);
        assert!((law.friction(vc) - law.friction_static).abs() < 1e-15);
        assert!((law.friction(vc * (1.0 + 1e-9)) - law.friction_static).abs() < 1e-12);
        assert!((law.friction(5.0 * vc) - law.friction_dynamic).abs() < 1e-7);
    }
}
