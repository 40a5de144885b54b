//! Validation of a scenario, section by section: every number in range, every reference
//! resolvable, each error naming the file, the line and the key.

mod contact;
mod faults;
mod flex;
mod montecarlo;

pub use faults::{MAX_FAULTS, MAX_FAULT_DELAY_TICKS};

use crate::{ConfigError, Scenario, Seg, MAX_DURATION_S};

use Seg::Key as K;

impl Scenario {
    /// Checks the whole scenario, sections in file order; the first error is returned.
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        self.validate_run()?;
        self.validate_success()?;
        self.validate_orbit()?;
        self.validate_servicer()?;
        self.validate_target()?;
        self.validate_actuators()?;
        self.validate_sensors()?;
        self.validate_disturbances()?;
        self.validate_faults()?;
        for (i, f) in s.flex.iter().enumerate() {
            self.validate_flex(i, f)?;
            if s.flex[..i].iter().any(|g| g.link == f.link) {
                return Err(self.error_at(
                    &[K("flex"), Seg::Index(i), K("link")],
                    format!(
                        "\"{}\" has two [[flex]] entries; expected one per link",
                        f.link
                    ),
                ));
            }
        }
        for (i, f) in s.target.features.iter().enumerate() {
            self.validate_feature(i, f)?;
        }
        if let Some(c) = &s.contact {
            self.validate_contact(c)?;
        }
        if let Some(a) = &s.target.capture.approach {
            let at = |k: &'static str| [K("target"), K("capture"), K("approach"), K(k)];
            if !(a.start_s.is_finite() && a.start_s >= 0.0) {
                return Err(self.error_at(
                    &at("start_s"),
                    format!("is {}; expected a time >= 0 s", a.start_s),
                ));
            }
            self.positive(a.speed_m_s, &at("speed_m_s"), "an approach speed [m/s]")?;
            self.finite3(&a.standoff_m, &at("standoff_m"))?;
        }
        self.positive(
            s.gnc.mass_scale,
            &[K("gnc"), K("mass_scale")],
            "a scale of the GNC model's masses",
        )?;
        self.positive(
            s.gnc.inertia_scale,
            &[K("gnc"), K("inertia_scale")],
            "a scale of the GNC model's inertias",
        )?;
        if let Some(g) = &s.gnc.grasp {
            self.validate_grasp(g)?;
        }
        if let Some(mc) = &s.montecarlo {
            self.validate_montecarlo(mc)?;
        }
        if !self.robot_path.exists() {
            return Err(self.error_at(
                &[K("run"), K("robot")],
                format!(
                    "robot file {} does not exist (paths are relative to the scenario file)",
                    self.robot_path.display()
                ),
            ));
        }
        Ok(())
    }

    /// `v` > 0 and finite, else an error at `path` naming `what`.
    fn positive(&self, v: f64, path: &[Seg], what: &str) -> Result<(), ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.error_at(path, format!("is {v}; expected {what} > 0")))
        }
    }

    /// `[gnc.grasp]`: fingers named, every number positive, the fraction at most 1.
    fn validate_grasp(&self, g: &crate::GraspSpec) -> Result<(), ConfigError> {
        let at = |k: &'static str| [K("gnc"), K("grasp"), K(k)];
        if g.fingers.is_empty() || g.fingers.len() > 4 {
            return Err(self.error_at(
                &at("fingers"),
                format!(
                    "names {} joints; expected 1 to 4 finger joints (prismatic)",
                    g.fingers.len()
                ),
            ));
        }
        for (v, k, what) in [
            (g.open_m, "open_m", "an open finger position [m]"),
            (
                g.close_speed_m_s,
                "close_speed_m_s",
                "a closing speed [m/s]",
            ),
            (g.force_n, "force_n", "a squeeze force [N]"),
            (
                g.finger_bandwidth_hz,
                "finger_bandwidth_hz",
                "a bandwidth [Hz]",
            ),
            (g.close_within_m, "close_within_m", "a position error [m]"),
            (
                g.close_within_deg,
                "close_within_deg",
                "an attitude error [deg]",
            ),
            (g.close_dwell_s, "close_dwell_s", "a time [s]"),
            (
                g.detect_speed_m_s,
                "detect_speed_m_s",
                "a finger speed [m/s]",
            ),
            (g.detect_dwell_s, "detect_dwell_s", "a time [s]"),
            (
                g.detect_effort_fraction,
                "detect_effort_fraction",
                "a fraction",
            ),
            (g.min_position_m, "min_position_m", "a finger position [m]"),
            (
                g.hold_damping_nm_s_rad,
                "hold_damping_nm_s_rad",
                "a damping [N m s/rad]",
            ),
            (g.hold_torque_nm, "hold_torque_nm", "a torque [N m]"),
            (
                g.detumble_bandwidth_hz,
                "detumble_bandwidth_hz",
                "a bandwidth [Hz]",
            ),
            (g.detumble_torque_nm, "detumble_torque_nm", "a torque [N m]"),
            (g.detumble_force_n, "detumble_force_n", "a force [N]"),
        ] {
            self.positive(v, &at(k), what)?;
        }
        if !(g.hold_stiffness_nm_rad.is_finite() && g.hold_stiffness_nm_rad >= 0.0) {
            return Err(self.error_at(
                &at("hold_stiffness_nm_rad"),
                format!(
                    "is {}; expected a stiffness >= 0 [N m/rad]",
                    g.hold_stiffness_nm_rad
                ),
            ));
        }
        if g.detect_effort_fraction > 1.0 {
            return Err(self.error_at(
                &at("detect_effort_fraction"),
                format!(
                    "is {}; expected a fraction of force_n in (0, 1]",
                    g.detect_effort_fraction
                ),
            ));
        }
        if g.min_position_m >= g.open_m {
            return Err(self.error_at(
                &at("min_position_m"),
                format!(
                    "is {} m; expected less than open_m = {} m",
                    g.min_position_m, g.open_m
                ),
            ));
        }
        Ok(())
    }

    /// Three finite numbers, else an error at `path`.
    fn finite3(&self, v: &[f64; 3], path: &[Seg]) -> Result<(), ConfigError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(self.error_at(path, "contains NaN or infinity; expected finite numbers"))
        }
    }

    /// Checks the run's timing: plant step, control period, duration.
    fn validate_run(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        if s.run.dt_ns == 0 {
            return Err(self.error_at(
                &[K("run"), K("dt_ns")],
                "is 0; expected a plant step > 0 ns",
            ));
        }
        if s.run.control_period_ns == 0 || !s.run.control_period_ns.is_multiple_of(s.run.dt_ns) {
            return Err(self.error_at(
                &[K("run"), K("control_period_ns")],
                format!(
                    "is {} ns; expected a positive integer multiple of run.dt_ns = {} ns",
                    s.run.control_period_ns, s.run.dt_ns
                ),
            ));
        }
        self.positive(
            s.run.duration_s,
            &[K("run"), K("duration_s")],
            "a duration in seconds",
        )?;
        if s.run.duration_s > MAX_DURATION_S {
            return Err(self.error_at(
                &[K("run"), K("duration_s")],
                format!(
                    "is {} s; expected at most {MAX_DURATION_S} s (about 11.6 days)",
                    s.run.duration_s
                ),
            ));
        }
        Ok(())
    }

    /// Checks the success criterion (Eq. 7's tolerances and settle time).
    fn validate_success(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        let sp = &s.success;
        self.positive(
            sp.position_m,
            &[K("success"), K("position_m")],
            "a position tolerance in metres",
        )?;
        self.positive(
            sp.attitude_deg,
            &[K("success"), K("attitude_deg")],
            "an attitude tolerance in degrees",
        )?;
        if sp.attitude_deg > 180.0 {
            return Err(self.error_at(
                &[K("success"), K("attitude_deg")],
                format!(
                    "is {} deg; expected a tolerance of at most 180 deg (an error angle never exceeds it)",
                    sp.attitude_deg
                ),
            ));
        }
        if !(sp.settle_by_s.is_finite() && sp.settle_by_s >= 0.0) {
            return Err(self.error_at(
                &[K("success"), K("settle_by_s")],
                format!("is {}; expected a time >= 0 s", sp.settle_by_s),
            ));
        }
        Ok(())
    }

    /// Checks the reference orbit.
    fn validate_orbit(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        self.positive(
            s.orbit.mu_m3_s2,
            &[K("orbit"), K("mu_m3_s2")],
            "a gravitational parameter",
        )?;
        self.positive(
            s.orbit.body_radius_m,
            &[K("orbit"), K("body_radius_m")],
            "a radius",
        )?;
        self.positive(
            s.orbit.perigee_altitude_m,
            &[K("orbit"), K("perigee_altitude_m")],
            "an altitude",
        )?;
        if let Some(epoch) = &s.orbit.epoch_utc {
            crate::parse_utc(epoch)
                .map_err(|why| self.error_at(&[K("orbit"), K("epoch_utc")], why))?;
        }
        if !(0.0..1.0).contains(&s.orbit.eccentricity) {
            return Err(self.error_at(
                &[K("orbit"), K("eccentricity")],
                format!(
                    "is {}; expected 0 <= e < 1 (a closed orbit)",
                    s.orbit.eccentricity
                ),
            ));
        }
        if !s.orbit.true_anomaly_deg.is_finite() {
            return Err(self.error_at(
                &[K("orbit"), K("true_anomaly_deg")],
                "expected a finite angle",
            ));
        }
        Ok(())
    }

    /// Checks the servicer's initial state.
    fn validate_servicer(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        self.finite3(
            &s.servicer.position_lvlh_m,
            &[K("servicer"), K("position_lvlh_m")],
        )?;
        self.finite3(
            &s.servicer.velocity_lvlh_m_s,
            &[K("servicer"), K("velocity_lvlh_m_s")],
        )?;
        self.finite3(
            &s.servicer.attitude_lvlh_rpy_deg,
            &[K("servicer"), K("attitude_lvlh_rpy_deg")],
        )?;
        self.finite3(
            &s.servicer.angular_velocity_body_deg_s,
            &[K("servicer"), K("angular_velocity_body_deg_s")],
        )?;
        for (table, map) in [
            ("joint_positions", &s.servicer.joint_positions),
            ("joint_rates", &s.servicer.joint_rates),
        ] {
            for (name, v) in map {
                if !v.is_finite() {
                    return Err(self.error_at(
                        &[K("servicer"), K(table), K(name)],
                        "expected a finite number",
                    ));
                }
            }
        }
        for (name, v) in &s.servicer.armature {
            if !(v.is_finite() && *v >= 0.0) {
                return Err(self.error_at(
                    &[K("servicer"), K("armature"), K(name)],
                    format!(
                        "is {v}; expected the reflected rotor inertia, a number >= 0 (kg m^2, \
                         kg for a prismatic joint)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Checks the target: size, mass, inertia, initial state, capture frame.
    fn validate_target(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        self.positive(s.target.radius_m, &[K("target"), K("radius_m")], "a radius")?;
        self.positive(s.target.length_m, &[K("target"), K("length_m")], "a length")?;
        self.positive(s.target.mass_kg, &[K("target"), K("mass_kg")], "a mass")?;
        if let Some(i) = s.target.inertia_kg_m2 {
            let ok = i.iter().all(|x| x.is_finite() && *x > 0.0)
                && i[0] + i[1] >= i[2]
                && i[1] + i[2] >= i[0]
                && i[0] + i[2] >= i[1];
            if !ok {
                return Err(self.error_at(
                    &[K("target"), K("inertia_kg_m2")],
                    format!(
                        "{i:?} is not a physical inertia; expected three positive principal moments, \
                         each at most the sum of the other two"
                    ),
                ));
            }
        }
        self.finite3(
            &s.target.attitude_lvlh_rpy_deg,
            &[K("target"), K("attitude_lvlh_rpy_deg")],
        )?;
        self.finite3(
            &s.target.angular_velocity_body_deg_s,
            &[K("target"), K("angular_velocity_body_deg_s")],
        )?;
        self.finite3(
            &s.target.capture.position_m,
            &[K("target"), K("capture"), K("position_m")],
        )?;
        self.finite3(
            &s.target.capture.rpy_deg,
            &[K("target"), K("capture"), K("rpy_deg")],
        )?;
        Ok(())
    }

    /// Checks the actuators' and the joint limits' numbers.
    fn validate_actuators(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        for (key, v) in [
            ("joint_effort_max", s.actuators.joint_effort_max),
            ("base_force_max_n", s.actuators.base_force_max_n),
            ("base_torque_max_nm", s.actuators.base_torque_max_nm),
        ] {
            if let Some(v) = v {
                self.positive(v, &[K("actuators"), K(key)], "a limit")?;
            }
        }
        for (name, v) in &s.actuators.joint_effort_max_by_joint {
            self.positive(
                *v,
                &[K("actuators"), K("joint_effort_max_by_joint"), K(name)],
                "a limit",
            )?;
        }
        for (key, v) in [
            ("position_stiffness", s.limits.position_stiffness),
            ("position_damping", s.limits.position_damping),
            ("velocity_damping", s.limits.velocity_damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(self.error_at(&[K("limits"), K(key)], format!("is {v}; expected >= 0")));
            }
        }
        Ok(())
    }

    /// Checks every sensor's noise, bias, quantization and rate.
    fn validate_sensors(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        let sensors = &s.sensors;
        for (name, spec) in sensors.each() {
            for (key, v) in [
                ("noise_std", spec.noise_std),
                ("bias_random_walk", spec.bias_random_walk),
                ("quantization", spec.quantization),
                ("rate_hz", spec.rate_hz),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(self.error_at(
                        &[K("sensors"), K(name), K(key)],
                        format!("is {v}; expected a finite value >= 0"),
                    ));
                }
            }
            if !spec.bias.is_finite() {
                return Err(self.error_at(
                    &[K("sensors"), K(name), K("bias")],
                    "expected a finite number",
                ));
            }
            if spec.rate_hz > 0.0 {
                let period_ns = 1e9 / spec.rate_hz;
                let steps = period_ns / s.run.dt_ns as f64;
                if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
                    return Err(self.error_at(
                        &[K("sensors"), K(name), K("rate_hz")],
                        format!(
                            "{} Hz gives a sample period of {period_ns} ns; expected a whole number of \
                             plant steps (run.dt_ns = {} ns)",
                            spec.rate_hz, s.run.dt_ns
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks the disturbances, the integrator's tolerances and its spectral radius.
    fn validate_disturbances(&self) -> Result<(), ConfigError> {
        let s = &self.spec;
        for (i, d) in s.disturbances.iter().enumerate() {
            let p = |k: &'static str| [K("disturbances"), Seg::Index(i), K(k)];
            self.finite3(&d.force_n, &p("force_n"))?;
            self.finite3(&d.torque_nm, &p("torque_nm"))?;
            if !(d.start_s.is_finite() && d.start_s >= 0.0) {
                return Err(self.error_at(
                    &p("start_s"),
                    format!("is {}; expected a time >= 0 s", d.start_s),
                ));
            }
            if let Some(e) = d.end_s {
                if !(e.is_finite() && e > d.start_s) {
                    return Err(self.error_at(
                        &p("end_s"),
                        format!("is {e}; expected a time after start_s = {}", d.start_s),
                    ));
                }
            }
        }
        let t = &s.run.tolerance;
        for (group, tol) in [
            ("position", t.position),
            ("attitude", t.attitude),
            ("rate", t.rate),
        ] {
            let at = |k: &'static str| [K("run"), K("tolerance"), K(group), K(k)];
            if !(tol.abs.is_finite() && tol.abs > 0.0) {
                return Err(self.error_at(
                    &at("abs"),
                    format!("is {}; expected an absolute tolerance > 0", tol.abs),
                ));
            }
            if !(tol.rel.is_finite() && (0.0..1.0).contains(&tol.rel)) {
                return Err(self.error_at(
                    &at("rel"),
                    format!(
                        "is {}; expected a relative tolerance from 0 to below 1",
                        tol.rel
                    ),
                ));
            }
        }
        if let Some(rho) = s.run.rho_infinity {
            if !(0.0..=1.0).contains(&rho) {
                return Err(self.error_at(
                    &[K("run"), K("rho_infinity")],
                    format!("is {rho}; expected a spectral radius from 0 to 1"),
                ));
            }
        }
        Ok(())
    }
}
