//! The scenario's `[[faults]]` at the plant's level: when each is active (for the Truth's
//! `faults_active` and the FaultBegin/FaultEnd events), and the actuator faults, applied to
//! the held command after saturation. The sensor faults are applied by the sensor suite
//! (`sensors/faults.rs`). Nothing allocates after construction.

use spacehil_config::{FaultKind, FaultSpec, Scenario, Seg, ACTUATORS};
use spacehil_interface::MAX_JOINTS;

use crate::PlantError;

/// Every fault's sentence and window of ticks, in scenario order.
pub(crate) struct FaultSchedule {
    labels: Vec<String>,
    /// `(first tick, first tick over)`; `u64::MAX`: to the end.
    windows: Vec<(u64, u64)>,
}

impl FaultSchedule {
    pub(crate) fn new(faults: &[FaultSpec], control_period_ns: u64) -> Self {
        Self {
            labels: faults.iter().map(FaultSpec::describe).collect(),
            windows: faults
                .iter()
                .map(|f| f.window_ticks(control_period_ns))
                .collect(),
        }
    }

    /// The faults active at `tick`: bit i = entry i.
    pub(crate) fn active(&self, tick: u64) -> u64 {
        self.windows
            .iter()
            .enumerate()
            .filter(|(_, (a, b))| (*a..*b).contains(&tick))
            .fold(0, |mask, (i, _)| mask | 1 << i)
    }

    /// Entry `i`: its sentence and its window.
    pub(crate) fn get(&self, i: usize) -> Option<(&str, u64, u64)> {
        let (a, b) = *self.windows.get(i)?;
        Some((self.labels[i].as_str(), a, b))
    }
}

/// What an actuator fault acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Actuator {
    JointMotors,
    BaseForce,
    BaseTorque,
}

/// One actuator fault, ready to apply.
pub(crate) struct ActuatorFault {
    actuator: Actuator,
    /// The channels (joints or body axes) it affects.
    mask: u32,
    window: (u64, u64),
    kind: FaultKind,
    /// `factor` (weak) or `value` (saturation, stuck_torque, stuck_on).
    amount: f64,
}

/// Fault `i`'s `channel` of `name`, which has `channels`: an error at its `target` if this
/// robot lacks it.
pub(crate) fn check_channel(
    scenario: &Scenario,
    i: usize,
    name: &str,
    channel: Option<usize>,
    channels: usize,
) -> Result<(), PlantError> {
    match channel.filter(|&c| c >= channels) {
        None => Ok(()),
        Some(c) => Err(PlantError::Scenario(scenario.error_at(
            &[Seg::Key("faults"), Seg::Index(i), Seg::Key("target")],
            format!(
                "names channel {c} of {name}; this robot's has 0 to {}",
                channels - 1
            ),
        ))),
    }
}

/// The scenario's actuator faults; a joint the robot lacks is an error at its `target`.
pub(crate) fn actuator_faults(
    scenario: &Scenario,
    n_joints: usize,
) -> Result<Vec<ActuatorFault>, PlantError> {
    let cp = scenario.spec.run.control_period_ns;
    let mut out = Vec::new();
    for (i, f) in scenario.spec.faults.iter().enumerate() {
        let Some((name, channel)) = f.sensor_and_channel() else {
            continue;
        };
        let actuator = match name {
            "joint_motors" => Actuator::JointMotors,
            "base_force" => Actuator::BaseForce,
            "base_torque" => Actuator::BaseTorque,
            _ => continue,
        };
        let channels = if actuator == Actuator::JointMotors {
            n_joints
        } else {
            ACTUATORS[1].1
        };
        check_channel(scenario, i, name, channel, channels)?;
        out.push(ActuatorFault {
            actuator,
            mask: channel.map_or((1u32 << channels) - 1, |c| 1 << c),
            window: f.window_ticks(cp),
            kind: f.kind,
            amount: match f.kind {
                FaultKind::Weak => f.factor.unwrap_or(1.0),
                _ => f.value.unwrap_or(0.0),
            },
        });
    }
    Ok(out)
}

/// The held command as the actuators active at `tick` give it: `effort` per joint,
/// `force_b` and `torque_b` per body axis, already saturated at the actuators' own limits.
pub(crate) fn apply(
    faults: &[ActuatorFault],
    tick: u64,
    effort: &mut [f64; MAX_JOINTS],
    force_b: &mut [f64],
    torque_b: &mut [f64],
) {
    for f in faults {
        if !(f.window.0..f.window.1).contains(&tick) {
            continue;
        }
        let values: &mut [f64] = match f.actuator {
            Actuator::JointMotors => effort,
            Actuator::BaseForce => force_b,
            Actuator::BaseTorque => torque_b,
        };
        for (i, v) in values.iter_mut().enumerate() {
            if f.mask & (1 << i) == 0 {
                continue;
            }
            *v = match f.kind {
                FaultKind::Off => 0.0,
                FaultKind::Weak => *v * f.amount,
                FaultKind::Saturation => v.clamp(-f.amount, f.amount),
                FaultKind::StuckTorque | FaultKind::StuckOn => f.amount,
                _ => *v,
            };
        }
    }
}
