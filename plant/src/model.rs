//! What the plant is, fixed once it is built from the scenario (its `Model` in Pinocchio's
//! and MuJoCo's sense): the robot as the interface sees it, the integration method and
//! steps, the actuator limits of the base, the end-effector and the capture task. What
//! changes while it runs (the state, time, events, truth, the integrator's and the
//! sensors' scratch) is the rest of [`crate::Plant`].

use spacehil_config::Integrator as Method;
use spacehil_mission::CaptureTask;
use spacehil_multibody as mb;

/// The plant's fixed description.
pub struct PlantModel {
    /// The robot as the interface and the flight software see it (rigid).
    pub robot: mb::Model,
    /// The scenario's integration method (its default resolved).
    pub method: Method,
    /// The plant step [ns] and the plant steps per control period.
    pub dt_ns: u64,
    pub steps_per_control: u64,
    /// The base's actuator limits [N], [N m] (infinite: none).
    pub base_force_max: f64,
    pub base_torque_max: f64,
    /// The end-effector link of the integrated model.
    pub ee_link: mb::LinkId,
    /// The desired end-effector pose relative to the target.
    pub task: CaptureTask,
    /// The robot's link index of each model link (a beam segment: its flexible link's),
    /// for the contacts in the truth.
    pub robot_link_of: Vec<u32>,
}
