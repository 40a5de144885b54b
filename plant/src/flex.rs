//! The scenario's `[[flex]]` entries resolved into beams, and the robot built with them.

use spacehil_config::{FlexSpec, Scenario, Seg};
use spacehil_interface::{MAX_ELASTIC, MAX_FLEX_LINKS};
use spacehil_multibody as mb;

use crate::PlantError;

/// Damping ratio of a flexible link when the scenario gives none.
pub const DEFAULT_DAMPING_RATIO: f64 = 0.005;

/// Section stiffnesses and mass of one `[[flex]]` entry.
pub fn beam_spec(f: &FlexSpec) -> mb::BeamSpec {
    let damping = match (f.damping_ratio, f.kelvin_voigt_s) {
        (_, Some(beta)) => mb::BeamDamping::KelvinVoigt(beta),
        (ratio, None) => mb::BeamDamping::Ratio(ratio.unwrap_or(DEFAULT_DAMPING_RATIO)),
    };
    let (ea, ei_x, ei_y, gj, mu) = match (&f.tube, &f.stiffness) {
        (Some(t), _) => {
            let (ro, ri) = (t.outer_radius_m, t.inner_radius_m);
            let area = std::f64::consts::PI * (ro * ro - ri * ri);
            let i = std::f64::consts::FRAC_PI_4 * (ro.powi(4) - ri.powi(4));
            let e = f.youngs_modulus_pa.expect("validated");
            let g = f
                .shear_modulus_pa
                .unwrap_or_else(|| e / (2.0 * (1.0 + f.poisson_ratio.expect("validated"))));
            (
                e * area,
                e * i,
                e * i,
                g * 2.0 * i,
                f.density_kg_m3.map(|rho| rho * area),
            )
        }
        (None, Some(s)) => (s.ea_n, s.ei_x_n_m2, s.ei_y_n_m2, s.gj_n_m2, None),
        (None, None) => unreachable!("validated: one cross-section"),
    };
    mb::BeamSpec {
        link: f.link.clone(),
        elements: f.elements,
        ea_n: ea,
        ei_x_n_m2: ei_x,
        ei_y_n_m2: ei_y,
        gj_n_m2: gj,
        mass_per_length_kg_m: mu,
        damping,
        extension: f.extension,
        root_mass: f.root_mass.as_ref().map(end_mass),
        tip_mass: f.tip_mass.as_ref().map(end_mass),
    }
}

fn end_mass(e: &spacehil_config::EndMassSpec) -> mb::EndMass {
    mb::EndMass {
        mass_kg: e.mass_kg,
        inertia_kg_m2: e.inertia_kg_m2,
    }
}

/// The robot with the scenario's flexible links (errors point at the `[[flex]]` entry).
pub fn build(scenario: &Scenario, rigid: &mb::Model) -> Result<mb::FlexibleModel, PlantError> {
    use Seg::Key as K;
    let flex = &scenario.spec.flex;
    let at = |i: usize, msg: String| -> PlantError {
        scenario
            .error_at(&[K("flex"), Seg::Index(i), K("link")], msg)
            .into()
    };
    if flex.len() > MAX_FLEX_LINKS {
        return Err(at(
            MAX_FLEX_LINKS,
            format!(
                "is one flexible link too many; the truth stream carries at most {MAX_FLEX_LINKS}"
            ),
        ));
    }
    for (i, f) in flex.iter().enumerate() {
        if rigid.link_id(&f.link).is_none() {
            let names: Vec<&str> = rigid.links().iter().map(|l| l.name.as_str()).collect();
            return Err(at(
                i,
                format!(
                    "no link \"{}\"; the robot's links are {}",
                    f.link,
                    names.join(", ")
                ),
            ));
        }
    }
    let beams: Vec<mb::BeamSpec> = flex.iter().map(beam_spec).collect();
    let fm =
        mb::FlexibleModel::from_urdf_file(&scenario.robot_path, &beams).map_err(|e| {
            match (&e.kind, &e.subject) {
                (mb::ModelErrorKind::FlexibleLink, mb::Subject::Link(name)) => {
                    match flex.iter().position(|f| &f.link == name) {
                        Some(i) => at(i, format!("link \"{name}\" {}", e.message)),
                        None => e.into(),
                    }
                }
                _ => e.into(),
            }
        })?;
    if fm.elastic.len() > MAX_ELASTIC {
        return Err(at(
            flex.len() - 1,
            format!(
                "the flexible links have {} elastic coordinates together; the truth stream \
                 carries at most {MAX_ELASTIC} (use fewer elements)",
                fm.elastic.len()
            ),
        ));
    }
    Ok(fm)
}
