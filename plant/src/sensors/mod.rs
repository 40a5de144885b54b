//! The sensors: one file per kind, each saying what it measures and where its sample goes
//! in the [`Measurement`], behind [`Sensor`]; [`SENSORS`] lists them. Every sensor has its
//! performance model in a [`Channel`] (noise, bias, random walk, quantization, rate,
//! latency) with its own random stream, named after it.
//!
//! A new sensor is a file here, its line in [`SENSORS`], its `[sensors]` entry in the
//! scenario schema (`config::SensorsSpec`) and its fields in the `Measurement`. A test
//! checks that the two lists agree.

mod base_position;
mod base_velocity;
pub mod channel;
mod faults;
mod gyro;
mod joint_encoders;
mod joint_rates;
mod joint_torques;
mod star_tracker;
mod target_attitude;
mod target_position;

pub use channel::{Channel, Sample};

use nalgebra::{Quaternion, Vector3};
use spacehil_config::Scenario;
use spacehil_interface::{Measurement, MAX_JOINTS};

use crate::rng::stream;
use crate::state::{perturb, PlantState};
use crate::PlantError;
use faults::{SensorFault, SensorHistory};

pub(crate) use crate::state::quat_xyzw;

/// What a sensor can see at a sampling instant: the true state and the robot's joints.
pub(crate) struct SensedState<'a> {
    pub state: &'a PlantState,
    /// Robot joint positions [rad or m], rates [rad/s or m/s] and applied efforts [N m
    /// or N].
    pub joint_position: &'a [f64],
    pub joint_rate: &'a [f64],
    pub joint_effort: &'a [f64],
}

/// One kind of sensor.
pub(crate) trait Sensor: Sync {
    /// Its key under `[sensors]` (its performance model), which also names its random
    /// stream.
    fn name(&self) -> &'static str;

    /// Values per sample for a robot of `n_joints`.
    fn dims(&self, n_joints: usize) -> usize;

    /// The true values into `out` (its `dims`), and exact values carried with the sample
    /// unchanged (an attitude the sampled error angles apply to).
    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4];

    /// Writes a sample (taken for a robot of `n_joints`) into the measurement.
    fn write(&self, sample: &Sample, n_joints: usize, m: &mut Measurement);
}

/// Every sensor of the plant.
pub(crate) const SENSORS: &[&dyn Sensor] = &[
    &joint_encoders::JointEncoders,
    &joint_rates::JointRates,
    &joint_torques::JointTorques,
    &star_tracker::StarTracker,
    &gyro::Gyro,
    &base_position::BasePosition,
    &base_velocity::BaseVelocity,
    &target_position::TargetPosition,
    &target_attitude::TargetAttitude,
];

/// The sensor suite of a plant: each sensor with its channel, its faults and what it
/// last gave.
pub(crate) struct Suite {
    sensors: Vec<(&'static dyn Sensor, Channel)>,
    /// Per sensor: the scenario's faults on it, and its history.
    faults: Vec<Vec<SensorFault>>,
    histories: Vec<SensorHistory>,
    n_joints: usize,
    control_period_ns: u64,
}

impl Suite {
    /// Every sensor of [`SENSORS`] with the scenario's performance model and its own
    /// random stream, and the scenario's faults (a channel the robot lacks is an error at
    /// its `target`).
    pub(crate) fn new(scenario: &Scenario, n_joints: usize) -> Result<Self, PlantError> {
        let (seed, cp) = (scenario.spec.run.seed, scenario.spec.run.control_period_ns);
        let specs = &scenario.spec.sensors;
        let sensors: Vec<_> = SENSORS
            .iter()
            .map(|&s| {
                let spec = specs
                    .get(s.name())
                    .expect("every sensor has a [sensors] entry");
                let rng = stream(seed, s.name());
                (s, Channel::new(spec, s.dims(n_joints), cp, rng))
            })
            .collect();
        let mut faults: Vec<Vec<SensorFault>> = SENSORS.iter().map(|_| Vec::new()).collect();
        for (i, spec) in scenario.spec.faults.iter().enumerate() {
            let (name, channel) = spec.sensor_and_channel().expect("a validated fault target");
            let Some(sensor) = SENSORS.iter().position(|s| s.name() == name) else {
                continue; // an actuator's
            };
            let dims = SENSORS[sensor].dims(n_joints);
            crate::faults::check_channel(scenario, i, name, channel, dims)?;
            let rng = stream(seed, &format!("fault/{i}"));
            let fault = SensorFault::new(spec, name, dims, channel, cp, rng);
            faults[sensor].push(fault);
        }
        let histories = faults
            .iter()
            .map(|f| SensorHistory::new(f.iter().any(|f| f.ticks > 0)))
            .collect();
        Ok(Self {
            sensors,
            faults,
            histories,
            n_joints,
            control_period_ns: cp,
        })
    }

    /// Samples every sensor due at `t_ns`.
    pub(crate) fn sample(&mut self, t_ns: i64, scene: &SensedState) {
        let mut truth = [0.0; MAX_JOINTS];
        for (sensor, channel) in &mut self.sensors {
            if channel.due(t_ns) {
                let dims = sensor.dims(self.n_joints);
                let exact = sensor.sense(scene, &mut truth[..dims]);
                channel.record(t_ns, &truth[..dims], exact);
            }
        }
    }

    /// Whether any sensor is due at `t_ns`.
    pub(crate) fn any_due(&self, t_ns: i64) -> bool {
        self.sensors.iter().any(|(_, c)| c.due(t_ns))
    }

    /// The first sample time of any sensor after `t_ns`.
    pub(crate) fn next_due_after(&self, t_ns: i64) -> i64 {
        self.sensors
            .iter()
            .map(|(_, c)| c.next_due_after(t_ns))
            .min()
            .unwrap_or(i64::MAX)
    }

    /// Writes into `m` each sensor's newest sample available at `t_ns`, as its active
    /// faults leave it, and which channels are stale.
    pub(crate) fn write(&mut self, t_ns: i64, m: &mut Measurement) {
        let tick = t_ns as u64 / self.control_period_ns;
        for (s, (sensor, channel)) in self.sensors.iter_mut().enumerate() {
            let raw = channel.available(t_ns).copied();
            let dims = sensor.dims(self.n_joints);
            let (sample, stale) =
                faults::apply(&mut self.faults[s], &mut self.histories[s], tick, dims, raw);
            if let Some(sample) = sample {
                sensor.write(&sample, self.n_joints, m);
            }
            m.stale[s] = stale;
        }
    }
}

/// No exact values carried with the sample.
const NONE: [f64; 4] = [0.0; 4];

/// The sample's first three values.
fn xyz(sample: &Sample) -> [f64; 3] {
    [sample.v[0], sample.v[1], sample.v[2]]
}

/// The exact attitude carried with the sample (`[x, y, z, w]`) rotated by the sampled
/// error angles, in the body frame.
fn with_error(sample: &Sample) -> [f64; 4] {
    let [x, y, z, w] = sample.exact;
    let error = Vector3::new(sample.v[0], sample.v[1], sample.v[2]);
    quat_xyzw(&perturb(&Quaternion::new(w, x, y, z), &error))
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacehil_config::SensorsSpec;

    #[test]
    fn the_sensors_are_in_the_interface_order() {
        assert_eq!(SENSORS.len(), spacehil_interface::SENSOR_COUNT);
        for (variant, value, _) in spacehil_interface::SensorId::C.variants {
            let mut snake = String::new();
            for (i, c) in variant.chars().enumerate() {
                if c.is_ascii_uppercase() && i > 0 {
                    snake.push('_');
                }
                snake.push(c.to_ascii_lowercase());
            }
            assert_eq!(SENSORS[*value as usize].name(), snake);
        }
    }

    #[test]
    fn every_sensor_has_its_scenario_entry_and_every_entry_its_sensor() {
        let specs = SensorsSpec::default();
        let mut plant: Vec<&str> = SENSORS.iter().map(|s| s.name()).collect();
        let mut config: Vec<&str> = specs.each().iter().map(|(n, _)| *n).collect();
        plant.sort_unstable();
        config.sort_unstable();
        assert_eq!(plant, config);
    }
}
