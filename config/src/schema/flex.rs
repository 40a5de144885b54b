//! `[[flex]]`: flexible links as beams.

use serde::Deserialize;

/// A flexible link: a uniform beam from the link's frame origin to its child joint,
/// discretised into `elements` rigid segments joined by elastic joints.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FlexSpec {
    /// URDF link name (it must have exactly one child joint: the beam's tip).
    pub link: String,
    /// Number of beam elements (default 8).
    #[serde(default = "default_elements")]
    pub elements: usize,
    /// Young's modulus E [Pa] (with `tube`).
    #[serde(default)]
    pub youngs_modulus_pa: Option<f64>,
    /// Shear modulus G [Pa]; or give `poisson_ratio` (G = E / (2 (1 + nu))).
    #[serde(default)]
    pub shear_modulus_pa: Option<f64>,
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    /// Density [kg/m^3] (default: the URDF link mass spread along its length).
    #[serde(default)]
    pub density_kg_m3: Option<f64>,
    /// Circular tube cross-section (inner radius 0 for a solid rod).
    #[serde(default)]
    pub tube: Option<TubeSpec>,
    /// Section stiffnesses given directly, instead of material and tube.
    #[serde(default)]
    pub stiffness: Option<StiffnessSpec>,
    /// Modal damping ratio of the first bending, torsion and extension modes (stiffness-
    /// proportional, so higher modes damp more). Default 0.005.
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// Or the Kelvin-Voigt coefficient beta [s]: the damping of every elastic joint is
    /// beta times its stiffness.
    #[serde(default)]
    pub kelvin_voigt_s: Option<f64>,
    /// Also let the beam extend along its axis (default false: inextensible).
    #[serde(default)]
    pub extension: bool,
    /// Rigid masses at the beam's ends (actuator housings): at the link's origin and at
    /// its child joint. Without a density they are taken out of the URDF link's mass.
    #[serde(default)]
    pub root_mass: Option<EndMassSpec>,
    #[serde(default)]
    pub tip_mass: Option<EndMassSpec>,
}

/// A rigid mass at a beam end.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EndMassSpec {
    pub mass_kg: f64,
    /// Principal inertia about its centre in beam axes (z along the beam) [kg m^2].
    #[serde(default)]
    pub inertia_kg_m2: [f64; 3],
}

fn default_elements() -> usize {
    8
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TubeSpec {
    pub outer_radius_m: f64,
    #[serde(default)]
    pub inner_radius_m: f64,
}

/// Section stiffnesses in the beam frame (z along the beam from the link origin to its
/// child joint, x the link's x axis made normal to z): bending about x and y, torsion,
/// extension. The mass per length is the URDF link's mass over its length; the rotary
/// inertias follow from the stiffness ratios (`rho I = mu EI / EA`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StiffnessSpec {
    pub ea_n: f64,
    pub ei_x_n_m2: f64,
    pub ei_y_n_m2: f64,
    pub gj_n_m2: f64,
}
