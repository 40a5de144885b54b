//! `[contact]`, its laws, and the target's `[[target.features]]`.

use std::path::Path;

use crate::{ConfigError, ContactLaw, ContactSpec, FeatureSpec, Scenario, Seg, ShapeKind};

impl Scenario {
    pub(super) fn validate_contact(&self, c: &ContactSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let s = &self.spec;
        let at = |k: &'static str| [K("contact"), K(k)];
        if c.substeps == 0 || !s.run.dt_ns.is_multiple_of(c.substeps as u64) {
            return Err(self.error_at(
                &at("substeps"),
                format!(
                    "is {}; expected a count >= 1 that divides run.dt_ns = {} (time is integer ns)",
                    c.substeps, s.run.dt_ns
                ),
            ));
        }
        if !(c.rounding_m.is_finite() && c.rounding_m >= 0.0) {
            return Err(self.error_at(
                &at("rounding_m"),
                format!("is {}; expected a radius >= 0 m", c.rounding_m),
            ));
        }
        self.validate_law(&c.law, &[K("contact"), K("law")])?;
        for (i, p) in c.pairs.iter().enumerate() {
            let path = [K("contact"), K("pairs"), Seg::Index(i)];
            if p.a == p.b {
                return Err(self.error_at(
                    &[K("contact"), K("pairs"), Seg::Index(i), K("b")],
                    format!("is \"{}\" like a; expected two different bodies", p.b),
                ));
            }
            self.validate_law(&p.law(&c.law), &path)?;
        }
        Ok(())
    }

    pub(super) fn validate_law(&self, l: &ContactLaw, path: &[Seg]) -> Result<(), ConfigError> {
        let bad = |what: &str| Err(self.error_at(path, what.to_string()));
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(l.stiffness) {
            return bad(&format!(
                "has stiffness = {}; expected k > 0 [N/m^p]",
                l.stiffness
            ));
        }
        if !(l.exponent.is_finite() && l.exponent >= 1.0) {
            return bad(&format!(
                "has exponent = {}; expected p >= 1 (1.5: Hertz)",
                l.exponent
            ));
        }
        if !(l.restitution > 0.0 && l.restitution <= 1.0) {
            return bad(&format!(
                "has restitution = {}; expected 0 < e <= 1",
                l.restitution
            ));
        }
        let coefficient = |mu: f64| mu.is_finite() && mu >= 0.0;
        if !(coefficient(l.friction_static) && coefficient(l.friction_dynamic)) {
            return bad(&format!(
                "has friction_static = {}, friction_dynamic = {}; expected coefficients >= 0",
                l.friction_static, l.friction_dynamic
            ));
        }
        if !pos(l.critical_velocity_m_s) || !pos(l.min_impact_velocity_m_s) {
            return bad(&format!(
                "has critical_velocity_m_s = {}, min_impact_velocity_m_s = {}; expected \
                 speeds > 0 m/s",
                l.critical_velocity_m_s, l.min_impact_velocity_m_s
            ));
        }
        Ok(())
    }

    pub(super) fn validate_feature(&self, i: usize, f: &FeatureSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let p = |k: &'static str| [K("target"), K("features"), Seg::Index(i), K(k)];
        let pos = |v: Option<f64>| v.is_some_and(|x| x.is_finite() && x > 0.0);
        let need = |k: &'static str, what: &str| {
            let shape = match f.shape {
                ShapeKind::Box => "box",
                ShapeKind::Cylinder => "cylinder",
                ShapeKind::Sphere => "sphere",
                ShapeKind::Mesh => "mesh",
            };
            Err(self.error_at(&p(k), format!("needs {what} for shape = \"{shape}\"")))
        };
        match f.shape {
            ShapeKind::Box => {
                if !f
                    .size_m
                    .is_some_and(|s| s.iter().all(|x| x.is_finite() && *x > 0.0))
                {
                    return need("size_m", "size_m = [x, y, z] > 0 [m]");
                }
            }
            ShapeKind::Cylinder => {
                if !pos(f.radius_m) || !pos(f.length_m) {
                    return need("radius_m", "radius_m > 0 and length_m > 0 [m]");
                }
            }
            ShapeKind::Sphere => {
                if !pos(f.radius_m) {
                    return need("radius_m", "radius_m > 0 [m]");
                }
            }
            ShapeKind::Mesh => match &f.mesh {
                None => return need("mesh", "mesh = \"file.stl\" (or .obj)"),
                Some(m) => {
                    let path = self.resolve(m);
                    let rel = Path::new(m);
                    if rel.is_absolute()
                        || rel
                            .components()
                            .any(|c| c == std::path::Component::ParentDir)
                    {
                        return Err(self.error_at(
                            &p("mesh"),
                            format!(
                                "{m:?}: expected a path relative to the scenario's folder, \
                                 without '..' (meshes are read from that folder and below)"
                            ),
                        ));
                    }
                    if !path.exists() {
                        return Err(self.error_at(
                            &p("mesh"),
                            format!(
                                "mesh file {} does not exist (paths are relative to the \
                                 scenario file)",
                                path.display()
                            ),
                        ));
                    }
                    if !f.scale.iter().all(|x| x.is_finite() && *x > 0.0) {
                        return Err(self.error_at(
                            &p("scale"),
                            format!("is {:?}; expected factors > 0", f.scale),
                        ));
                    }
                }
            },
        }
        if self.spec.target.features[..i]
            .iter()
            .any(|g| g.name == f.name)
        {
            return Err(self.error_at(
                &p("name"),
                format!("\"{}\" names two features; expected unique names", f.name),
            ));
        }
        Ok(())
    }
}
