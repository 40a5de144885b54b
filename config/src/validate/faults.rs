//! `[[faults]]`: each target a sensor (or one channel of it), one start, the kind's
//! parameter and no other.

use crate::{ConfigError, FaultKind, FaultSpec, Scenario, Seg, SensorsSpec, ACTUATORS};

/// Most `[[faults]]` a scenario may have (the plant reports them in a 64-bit mask).
pub const MAX_FAULTS: usize = 64;
/// Most ticks a `delayed` fault may hold a sample back.
pub const MAX_FAULT_DELAY_TICKS: u64 = 100;

/// How many channels a sensor or actuator has: a joint sensor or the motors one per joint
/// (up to 16), the others three (axes, or an attitude's error angles).
fn channels(target: &str) -> usize {
    if target.starts_with("joint_") {
        16
    } else {
        3
    }
}

/// The kinds of an actuator fault, as the errors list them.
const ACTUATOR_KINDS: &str = "off, weak, saturation, stuck_torque (joint motors), stuck_on (base)";

impl Scenario {
    pub(super) fn validate_faults(&self) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let faults = &self.spec.faults;
        if faults.len() > MAX_FAULTS {
            return Err(self.error_at(
                &[K("faults"), Seg::Index(MAX_FAULTS)],
                format!(
                    "is fault {} of {}; expected at most {MAX_FAULTS}",
                    MAX_FAULTS + 1,
                    faults.len()
                ),
            ));
        }
        for (i, f) in faults.iter().enumerate() {
            self.validate_fault(i, f)?;
        }
        Ok(())
    }

    fn validate_fault(&self, i: usize, f: &FaultSpec) -> Result<(), ConfigError> {
        self.validate_fault_target(i, f)?;
        self.validate_fault_start(i, f)?;
        self.validate_fault_parameter(i, f)
    }

    /// The target is a sensor or an actuator, the kind one it can have, the channel one it has.
    fn validate_fault_target(&self, i: usize, f: &FaultSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let at = |k: &'static str| [K("faults"), Seg::Index(i), K(k)];
        let sensors: Vec<&str> = SensorsSpec::default()
            .each()
            .iter()
            .map(|(n, _)| *n)
            .collect();
        let actuators: Vec<&str> = ACTUATORS.iter().map(|(n, _)| *n).collect();
        let target = f.sensor_and_channel();
        let known = |s: &&str| sensors.contains(s) || actuators.contains(s);
        let Some((sensor, channel)) = target.filter(|(s, _)| known(s)) else {
            return Err(self.error_at(
                &at("target"),
                format!(
                    "is \"{}\"; expected a sensor ({}), an actuator ({}) or one channel of \
                     either (joint_encoders[3], joint_motors[2])",
                    f.target,
                    sensors.join(", "),
                    actuators.join(", ")
                ),
            ));
        };
        let actuator = actuators.contains(&sensor);
        let fits = if actuator {
            f.kind.of_actuator()
                && !(f.kind == FaultKind::StuckTorque && sensor != "joint_motors")
                && !(f.kind == FaultKind::StuckOn && sensor == "joint_motors")
        } else {
            f.kind.of_sensor()
        };
        if !fits {
            return Err(self.error_at(
                &at("kind"),
                format!(
                    "is \"{}\", which {sensor} cannot have; expected {}",
                    f.kind.name(),
                    if actuator {
                        ACTUATOR_KINDS
                    } else {
                        "off, stuck, garbage, bias, scale, noise, slow, delayed, intermittent"
                    }
                ),
            ));
        }
        if let Some(c) = channel.filter(|&c| c >= channels(sensor)) {
            return Err(self.error_at(
                &at("target"),
                format!(
                    "names channel {c} of {sensor}; it has channels 0 to {}",
                    channels(sensor) - 1
                ),
            ));
        }
        Ok(())
    }

    /// One start, within the run; a positive duration.
    fn validate_fault_start(&self, i: usize, f: &FaultSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let at = |k: &'static str| [K("faults"), Seg::Index(i), K(k)];
        let duration_s = self.spec.run.duration_s;
        match (f.at_s, f.at_tick) {
            (None, None) => {
                return Err(self.error_at(
                    &[K("faults"), Seg::Index(i)],
                    "has no start; expected at_s (seconds) or at_tick",
                ))
            }
            (Some(_), Some(_)) => {
                return Err(self.error_at(
                    &at("at_tick"),
                    "is given with at_s; expected one start, at_s or at_tick",
                ))
            }
            (Some(t), None) if !(t.is_finite() && (0.0..duration_s).contains(&t)) => {
                return Err(self.error_at(
                    &at("at_s"),
                    format!("is {t}; expected a time from 0 to the run's end ({duration_s} s)"),
                ))
            }
            _ => {}
        }
        if let Some(d) = f.duration_s {
            self.positive(d, &at("duration_s"), "a duration [s]")?;
        }
        Ok(())
    }

    /// The kind's parameter, in range, and no other.
    fn validate_fault_parameter(&self, i: usize, f: &FaultSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let at = |k: &'static str| [K("faults"), Seg::Index(i), K(k)];
        let wanted = f.kind.parameter();
        for given in f.parameters_given() {
            if Some(given) != wanted {
                return Err(self.error_at(
                    &at(given),
                    format!(
                        "is not a parameter of kind \"{}\"; expected {}",
                        f.kind.name(),
                        wanted.map_or("none".to_string(), |w| format!("only {w}"))
                    ),
                ));
            }
        }
        let missing = |p: &'static str, what: &str| {
            self.error_at(
                &[K("faults"), Seg::Index(i)],
                format!(
                    "is a \"{}\" fault without {p}; expected {p} = {what}",
                    f.kind.name()
                ),
            )
        };
        match f.kind {
            FaultKind::Off | FaultKind::Stuck => {}
            FaultKind::Garbage => {
                if let Some([lo, hi]) = f.range {
                    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                        return Err(self.error_at(
                            &at("range"),
                            format!("is [{lo}, {hi}]; expected [low, high] with low < high"),
                        ));
                    }
                }
            }
            FaultKind::Bias => {
                let v = f.value.ok_or_else(|| missing("value", "the offset"))?;
                if !v.is_finite() {
                    return Err(self.error_at(&at("value"), "is not finite; expected an offset"));
                }
            }
            FaultKind::Scale => {
                let v = f.factor.ok_or_else(|| missing("factor", "the factor"))?;
                if !v.is_finite() {
                    return Err(self.error_at(&at("factor"), "is not finite; expected a factor"));
                }
            }
            FaultKind::Weak => {
                let v = f
                    .factor
                    .ok_or_else(|| missing("factor", "the fraction left"))?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(self.error_at(
                        &at("factor"),
                        format!("is {v}; expected the fraction of its effort left, 0 to 1"),
                    ));
                }
            }
            FaultKind::Saturation => {
                let v = f.value.ok_or_else(|| missing("value", "the lower limit"))?;
                self.positive(v, &at("value"), "a limit")?;
            }
            FaultKind::StuckTorque | FaultKind::StuckOn => {
                let v = f
                    .value
                    .ok_or_else(|| missing("value", "the effort it gives"))?;
                if !v.is_finite() {
                    return Err(self.error_at(&at("value"), "is not finite; expected an effort"));
                }
            }
            FaultKind::Noise => {
                let v = f
                    .std
                    .ok_or_else(|| missing("std", "a standard deviation"))?;
                self.positive(v, &at("std"), "a standard deviation")?;
            }
            FaultKind::Slow => {
                let v = f
                    .rate_hz
                    .ok_or_else(|| missing("rate_hz", "the lower rate"))?;
                self.positive(v, &at("rate_hz"), "a sample rate [Hz]")?;
            }
            FaultKind::Delayed => {
                let v = f
                    .ticks
                    .ok_or_else(|| missing("ticks", "the delay in ticks"))?;
                if !(1..=MAX_FAULT_DELAY_TICKS).contains(&v) {
                    return Err(self.error_at(
                        &at("ticks"),
                        format!("is {v}; expected 1 to {MAX_FAULT_DELAY_TICKS} control ticks"),
                    ));
                }
            }
            FaultKind::Intermittent => {
                let v = f
                    .probability
                    .ok_or_else(|| missing("probability", "a probability"))?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(self.error_at(
                        &at("probability"),
                        format!("is {v}; expected a probability from 0 to 1"),
                    ));
                }
            }
        }
        Ok(())
    }
}
