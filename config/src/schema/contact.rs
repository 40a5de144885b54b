//! `[contact]`: the contact model, its law and its pairs.

use serde::Deserialize;

/// Contact dynamics (`[contact]`): the geometry is the URDF links' `<collision>` shapes and
/// the target's cylinder and features; the law is Hunt-Crossley normal force with Coulomb
/// friction, per pair of bodies.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// How a touching pair is resolved (default `"manifold"`).
    #[serde(default)]
    pub model: ContactModel,
    /// RK4 sub-steps per plant step while any pair is touching or could touch within the
    /// step (default 20: 50 us at a 1 ms plant step); the rest of the run keeps the plant
    /// step. The sub-step must resolve the contact stiffness and damping (and, with the
    /// point model, the friction slope `2 mu_s N / v_c`) against the bodies' effective mass.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Edge rounding of boxes and cylinders, and dilation of mesh hulls [m] (default 2 mm):
    /// contact is computed between convex cores, so it is smooth and allocation-free.
    #[serde(default = "default_rounding")]
    pub rounding_m: f64,
    /// Check the robot's links against each other too (links joined by a joint, or on
    /// the same rigid body, never are). Default false.
    #[serde(default)]
    pub self_collision: bool,
    /// The law of every pair, unless the pair says otherwise.
    #[serde(default)]
    pub law: ContactLaw,
    /// Pairs of bodies: a robot link name, `"target"` (cylinder and features) or
    /// `"target/<feature>"`. Default: every link with collision geometry against the target.
    #[serde(default)]
    pub pairs: Vec<ContactPairSpec>,
}

/// How a touching pair of shapes is resolved.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ContactModel {
    /// Up to 4 points per pair, from the two shapes' support faces clipped against each
    /// other (a face on a face is carried at its corners), with stick-slip friction: an
    /// elastic bristle per point holds any tangential force below `mu_s N` without creep
    /// and slides at `mu_d N` above it.
    #[default]
    Manifold,
    /// One point per pair (the closest points of the two shapes) with regularised
    /// friction `mu(v) N`: the model before manifolds. It creeps under any tangential load.
    Point,
}

fn default_substeps() -> u32 {
    20
}

fn default_rounding() -> f64 {
    0.002
}

/// Hunt-Crossley normal force `f_n = k d^p (1 + alpha d_dot)` (d penetration, d_dot its
/// rate), with `alpha` set at each contact's onset from the approach speed so the impact
/// leaves with `restitution`. Friction: with the manifold model, stick below
/// `friction_static` N and sliding at `friction_dynamic` N; with the point model, `mu(v) N`
/// against the sliding velocity, `mu` rising from 0 to `friction_static` at
/// `critical_velocity_m_s` and easing to `friction_dynamic`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactLaw {
    /// k [N / m^p] (default 1e6).
    #[serde(default = "default_contact_stiffness")]
    pub stiffness: f64,
    /// p (default 1.5, Hertz).
    #[serde(default = "default_contact_exponent")]
    pub exponent: f64,
    /// Coefficient of restitution, 0 < e <= 1 (default 0.5).
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    #[serde(default = "default_friction_static")]
    pub friction_static: f64,
    #[serde(default = "default_friction_dynamic")]
    pub friction_dynamic: f64,
    /// Point model: sliding speed at which friction reaches `friction_static` [m/s]
    /// (default 1 mm/s).
    #[serde(default = "default_critical_velocity")]
    pub critical_velocity_m_s: f64,
    /// Approach speeds below this set the damping as if they were this [m/s] (default
    /// 1 mm/s): resting contact stays damped.
    #[serde(default = "default_min_impact_velocity")]
    pub min_impact_velocity_m_s: f64,
}

impl Default for ContactLaw {
    fn default() -> Self {
        ContactLaw {
            stiffness: default_contact_stiffness(),
            exponent: default_contact_exponent(),
            restitution: default_restitution(),
            friction_static: default_friction_static(),
            friction_dynamic: default_friction_dynamic(),
            critical_velocity_m_s: default_critical_velocity(),
            min_impact_velocity_m_s: default_min_impact_velocity(),
        }
    }
}

fn default_contact_stiffness() -> f64 {
    1e6
}

fn default_contact_exponent() -> f64 {
    1.5
}

fn default_restitution() -> f64 {
    0.5
}

fn default_friction_static() -> f64 {
    0.3
}

fn default_friction_dynamic() -> f64 {
    0.2
}

fn default_critical_velocity() -> f64 {
    1e-3
}

fn default_min_impact_velocity() -> f64 {
    1e-3
}

/// A pair of bodies that may touch, with its own law where given.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactPairSpec {
    pub a: String,
    pub b: String,
    #[serde(default)]
    pub stiffness: Option<f64>,
    #[serde(default)]
    pub exponent: Option<f64>,
    #[serde(default)]
    pub restitution: Option<f64>,
    #[serde(default)]
    pub friction_static: Option<f64>,
    #[serde(default)]
    pub friction_dynamic: Option<f64>,
    #[serde(default)]
    pub critical_velocity_m_s: Option<f64>,
    #[serde(default)]
    pub min_impact_velocity_m_s: Option<f64>,
}

impl ContactPairSpec {
    /// This pair's law: its own values over `default`.
    pub fn law(&self, default: &ContactLaw) -> ContactLaw {
        ContactLaw {
            stiffness: self.stiffness.unwrap_or(default.stiffness),
            exponent: self.exponent.unwrap_or(default.exponent),
            restitution: self.restitution.unwrap_or(default.restitution),
            friction_static: self.friction_static.unwrap_or(default.friction_static),
            friction_dynamic: self.friction_dynamic.unwrap_or(default.friction_dynamic),
            critical_velocity_m_s: self
                .critical_velocity_m_s
                .unwrap_or(default.critical_velocity_m_s),
            min_impact_velocity_m_s: self
                .min_impact_velocity_m_s
                .unwrap_or(default.min_impact_velocity_m_s),
        }
    }
}
