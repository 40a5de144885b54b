//! `[[flex]]`: a flexible link's beam, its section and its damping.

use crate::{ConfigError, FlexSpec, Scenario, Seg};

impl Scenario {
    pub(super) fn validate_flex(&self, i: usize, f: &FlexSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let p = |k: &'static str| [K("flex"), Seg::Index(i), K(k)];
        let err = |k: &'static str, msg: String| Err(self.error_at(&p(k), msg));
        let positive = |k: &'static str, v: f64, what: &str| -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                err(k, format!("is {v}; expected {what} > 0"))
            }
        };
        if !(1..=16).contains(&f.elements) {
            return err(
                "elements",
                format!("is {}; expected 1 to 16 beam elements", f.elements),
            );
        }
        match (&f.tube, &f.stiffness) {
            (Some(_), Some(_)) | (None, None) => {
                return err(
                    "link",
                    "needs exactly one cross-section: `tube = { outer_radius_m, inner_radius_m }` \
                     with the material, or `stiffness = { ea_n, ei_x_n_m2, ei_y_n_m2, gj_n_m2 }`"
                        .into(),
                );
            }
            (Some(t), None) => {
                positive("tube", t.outer_radius_m, "an outer radius [m]")?;
                if !(t.inner_radius_m.is_finite()
                    && t.inner_radius_m >= 0.0
                    && t.inner_radius_m < t.outer_radius_m)
                {
                    return err(
                        "tube",
                        format!(
                            "has inner_radius_m = {}; expected 0 <= inner < outer_radius_m = {}",
                            t.inner_radius_m, t.outer_radius_m
                        ),
                    );
                }
                match f.youngs_modulus_pa {
                    Some(e) => positive("youngs_modulus_pa", e, "a Young's modulus [Pa]")?,
                    None => {
                        return err(
                            "tube",
                            "needs the material: youngs_modulus_pa, and shear_modulus_pa or \
                             poisson_ratio"
                                .into(),
                        )
                    }
                }
                match (f.shear_modulus_pa, f.poisson_ratio) {
                    (Some(g), None) => positive("shear_modulus_pa", g, "a shear modulus [Pa]")?,
                    (None, Some(nu)) => {
                        if !(nu.is_finite() && nu > -1.0 && nu <= 0.5) {
                            return err(
                                "poisson_ratio",
                                format!("is {nu}; expected -1 < nu <= 0.5"),
                            );
                        }
                    }
                    (Some(_), Some(_)) => {
                        return err(
                            "poisson_ratio",
                            "is given with shear_modulus_pa; expected one of the two".into(),
                        )
                    }
                    (None, None) => {
                        return err(
                            "youngs_modulus_pa",
                            "needs shear_modulus_pa or poisson_ratio for the torsion stiffness"
                                .into(),
                        )
                    }
                }
                if let Some(rho) = f.density_kg_m3 {
                    positive("density_kg_m3", rho, "a density [kg/m^3]")?;
                }
            }
            (None, Some(st)) => {
                positive("stiffness", st.ea_n, "ea_n [N]")?;
                positive("stiffness", st.ei_x_n_m2, "ei_x_n_m2 [N m^2]")?;
                positive("stiffness", st.ei_y_n_m2, "ei_y_n_m2 [N m^2]")?;
                positive("stiffness", st.gj_n_m2, "gj_n_m2 [N m^2]")?;
                let material = [
                    ("youngs_modulus_pa", f.youngs_modulus_pa),
                    ("shear_modulus_pa", f.shear_modulus_pa),
                    ("poisson_ratio", f.poisson_ratio),
                    ("density_kg_m3", f.density_kg_m3),
                ];
                if let Some((k, _)) = material.iter().find(|(_, v)| v.is_some()) {
                    return err(
                        k,
                        "is not used with `stiffness` (the mass comes from the URDF link); \
                         expected a `tube` section for a material"
                            .into(),
                    );
                }
            }
        }
        for (key, end) in [("root_mass", &f.root_mass), ("tip_mass", &f.tip_mass)] {
            if let Some(e) = end {
                positive(key, e.mass_kg, "mass_kg [kg]")?;
                if !e.inertia_kg_m2.iter().all(|v| v.is_finite() && *v >= 0.0) {
                    return err(
                        key,
                        format!(
                            "has inertia_kg_m2 = {:?}; expected principal moments >= 0",
                            e.inertia_kg_m2
                        ),
                    );
                }
            }
        }
        match (f.damping_ratio, f.kelvin_voigt_s) {
            (Some(_), Some(_)) => err(
                "kelvin_voigt_s",
                "is given with damping_ratio; expected one of the two".into(),
            ),
            (Some(z), None) if !(z.is_finite() && z >= 0.0) => {
                err("damping_ratio", format!("is {z}; expected a ratio >= 0"))
            }
            (None, Some(b)) if !(b.is_finite() && b >= 0.0) => err(
                "kelvin_voigt_s",
                format!("is {b}; expected a coefficient >= 0 s"),
            ),
            _ => Ok(()),
        }
    }
}
