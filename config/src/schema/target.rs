//! `[target]`: the tumbling target, its features and its capture frame.

use serde::Deserialize;

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub radius_m: f64,
    pub length_m: f64,
    pub mass_kg: f64,
    /// Principal inertia override [kg m^2] (default: solid cylinder, axis z).
    #[serde(default)]
    pub inertia_kg_m2: Option<[f64; 3]>,
    /// Attitude (target body -> LVLH) as roll, pitch, yaw [deg].
    #[serde(default)]
    pub attitude_lvlh_rpy_deg: [f64; 3],
    /// Angular velocity relative to the inertial frame, in the target body frame [deg/s].
    #[serde(default)]
    pub angular_velocity_body_deg_s: [f64; 3],
    pub capture: CaptureSpec,
    /// Collision features fixed to the target besides its cylinder (capture handle, nozzle).
    #[serde(default)]
    pub features: Vec<FeatureSpec>,
}

/// A collision shape fixed to the target, in the target body frame (massless).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FeatureSpec {
    /// Its name, for contact pairs (`"target/<name>"`) and messages.
    pub name: String,
    /// `box` (`size_m`), `cylinder` (`radius_m`, `length_m`, axis z), `sphere` (`radius_m`)
    /// or `mesh` (`mesh`, `scale`: its convex hull).
    pub shape: ShapeKind,
    #[serde(default)]
    pub size_m: Option<[f64; 3]>,
    #[serde(default)]
    pub radius_m: Option<f64>,
    #[serde(default)]
    pub length_m: Option<f64>,
    /// STL or OBJ file, relative to the scenario.
    #[serde(default)]
    pub mesh: Option<String>,
    #[serde(default = "default_scale")]
    pub scale: [f64; 3],
    /// Pose of the shape in the target body frame [m], roll pitch yaw [deg].
    #[serde(default)]
    pub position_m: [f64; 3],
    #[serde(default)]
    pub rpy_deg: [f64; 3],
}

fn default_scale() -> [f64; 3] {
    [1.0; 3]
}

/// Shape of a target feature.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    Box,
    Cylinder,
    Sphere,
    Mesh,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaptureSpec {
    /// Capture frame origin in the target body frame [m].
    pub position_m: [f64; 3],
    /// Capture frame orientation in the target body frame, roll pitch yaw [deg].
    #[serde(default)]
    pub rpy_deg: [f64; 3],
    /// Desired end-effector frame relative to the capture frame: position [m] ...
    #[serde(default = "default_standoff")]
    pub standoff_m: [f64; 3],
    /// ... and orientation, roll pitch yaw [deg] (default: facing the capture point).
    #[serde(default = "default_standoff_rpy")]
    pub standoff_rpy_deg: [f64; 3],
    /// Closing in: from `start_s` the standoff moves in a straight line to `standoff_m`
    /// at `speed_m_s` (default: the standoff stays).
    #[serde(default)]
    pub approach: Option<ApproachSpec>,
}

/// The end-effector's final approach to the capture point (both plant and GNC use it).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ApproachSpec {
    pub start_s: f64,
    pub speed_m_s: f64,
    /// The final standoff in the capture frame [m] (e.g. a few mm inside the feature, to
    /// press on it).
    pub standoff_m: [f64; 3],
}

impl TargetSpec {
    /// Principal inertia about the CoM [kg m^2]: `inertia_kg_m2`, else that of a solid
    /// cylinder of the target's radius, length and mass (axis along z).
    pub fn principal_inertia_kg_m2(&self) -> [f64; 3] {
        let (rad, len, m) = (self.radius_m, self.length_m, self.mass_kg);
        self.inertia_kg_m2.unwrap_or([
            m * (3.0 * rad * rad + len * len) / 12.0,
            m * (3.0 * rad * rad + len * len) / 12.0,
            m * rad * rad / 2.0,
        ])
    }
}

impl CaptureSpec {
    /// The standoff in the capture frame at time `t_s` [m].
    pub fn standoff_at(&self, t_s: f64) -> [f64; 3] {
        let Some(a) = &self.approach else {
            return self.standoff_m;
        };
        let d: [f64; 3] = std::array::from_fn(|i| a.standoff_m[i] - self.standoff_m[i]);
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let moved = ((t_s - a.start_s) * a.speed_m_s).max(0.0);
        if len == 0.0 || moved >= len {
            return if moved > 0.0 {
                a.standoff_m
            } else {
                self.standoff_m
            };
        }
        let f = moved / len;
        std::array::from_fn(|i| self.standoff_m[i] + f * d[i])
    }

    /// Whether the standoff is closing in at `t_s`: after the approach's start and before
    /// it has reached its final standoff.
    pub fn approaching_at(&self, t_s: f64) -> bool {
        let Some(a) = &self.approach else {
            return false;
        };
        let d: [f64; 3] = std::array::from_fn(|i| a.standoff_m[i] - self.standoff_m[i]);
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        t_s >= a.start_s && (t_s - a.start_s) * a.speed_m_s < len
    }
}

fn default_standoff() -> [f64; 3] {
    [0.0, 0.0, 0.3]
}

fn default_standoff_rpy() -> [f64; 3] {
    [180.0, 0.0, 0.0]
}
