//! spacehil's scenario configuration: the TOML schema ([`schema`]), validation, defaults
//! and errors that name the file, the line and the key and say what was expected.
//! No physics here: checks that need the robot (joint names) are made by whoever loads it,
//! with [`Scenario::error_at`] to point at the offending key.

mod numbers;
pub mod schema;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use numbers::check_numbers;
pub use schema::*;

/// A configuration error: where (file, line, key) and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub file: String,
    pub line: Option<usize>,
    /// Dotted key path, e.g. `run.dt_ns` or `disturbances[1].link`.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "key `{k}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ConfigError {}

/// A number to put at a key of a scenario ([`Scenario::with_overrides`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Override {
    Integer(i64),
    Float(f64),
    Floats(Vec<f64>),
}

/// A validated scenario with its source kept for error reporting and for logs.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub spec: ScenarioFile,
    /// The scenario file as given.
    pub path: PathBuf,
    /// Its text, verbatim (recorded in logs).
    pub text: String,
    /// The robot URDF, resolved against the scenario's folder.
    pub robot_path: PathBuf,
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// One segment of a key path.
#[derive(Clone, Copy, Debug)]
pub enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

fn path_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Byte offset of the key at `path` (or of the deepest part of it that exists).
fn locate(text: &str, path: &[Seg]) -> Option<usize> {
    let doc = toml_edit::Document::parse(text).ok()?;
    find_in_table(doc.as_table(), path, None)
}

fn find_in_table(t: &toml_edit::Table, path: &[Seg], best: Option<usize>) -> Option<usize> {
    let Some((Seg::Key(k), rest)) = path.split_first() else {
        return best;
    };
    let best = t
        .key(k)
        .and_then(|key| key.span())
        .map(|s| s.start)
        .or(best);
    match t.get(k) {
        Some(item) => find_in_item(item, rest, best),
        None => best,
    }
}

fn find_in_item(item: &toml_edit::Item, path: &[Seg], best: Option<usize>) -> Option<usize> {
    use toml_edit::{Item, Value};
    let Some((seg, rest)) = path.split_first() else {
        return best;
    };
    match (*seg, item) {
        (Seg::Key(_), Item::Table(t)) => find_in_table(t, path, best),
        (Seg::Key(k), Item::Value(Value::InlineTable(t))) => {
            let best = t
                .key(k)
                .and_then(|key| key.span())
                .map(|s| s.start)
                .or(best);
            match t.get(k) {
                Some(v) => find_in_item(&Item::Value(v.clone()), rest, best),
                None => best,
            }
        }
        (Seg::Index(i), Item::ArrayOfTables(a)) => match a.get(i) {
            Some(t) => find_in_table(t, rest, t.span().map(|s| s.start).or(best)),
            None => best,
        },
        _ => best,
    }
}

/// Longest run a scenario may ask for [s] (its tick buffers are sized up front).
pub const MAX_DURATION_S: f64 = 1e6;

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scenario, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: path.display().to_string(),
            line: None,
            key: None,
            message: format!("cannot read the scenario file: {e}"),
        })?;
        Self::from_str_at(&text, path)
    }

    /// Parses and validates scenario text that came from `path` (for messages and for
    /// resolving the robot path).
    pub fn from_str_at(text: &str, path: &Path) -> Result<Scenario, ConfigError> {
        let file = path.display().to_string();
        check_numbers(text, &file)?;
        let spec: ScenarioFile = toml::from_str(text).map_err(|e| ConfigError {
            file: file.clone(),
            line: e.span().map(|s| line_of(text, s.start)),
            key: e.span().and_then(|s| key_at(text, s.start)),
            message: e.message().trim().replace('\n', "; ") + expected_hint(e.message()),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let robot_path = dir.join(&spec.run.robot);
        let s = Scenario {
            spec,
            path: path.to_path_buf(),
            text: text.to_string(),
            robot_path,
        };
        s.validate()?;
        Ok(s)
    }

    fn validate_montecarlo(&self, mc: &MonteCarloSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        if mc.runs == Some(0) {
            return Err(self.error_at(
                &[K("montecarlo"), K("runs")],
                "is 0; expected at least one run",
            ));
        }
        let d = &mc.dispersions;
        let entries = [
            ("joint_positions_deg", &d.joint_positions_deg),
            ("base_attitude_deg", &d.base_attitude_deg),
            ("base_position_m", &d.base_position_m),
            ("target_rate_scale", &d.target_rate_scale),
            ("target_axis_deg", &d.target_axis_deg),
            ("sensor_noise_scale", &d.sensor_noise_scale),
            ("gnc_mass_scale", &d.gnc_mass_scale),
            ("gnc_inertia_scale", &d.gnc_inertia_scale),
            ("flex_stiffness_scale", &d.flex_stiffness_scale),
            ("flex_damping_scale", &d.flex_damping_scale),
            ("contact_stiffness_scale", &d.contact_stiffness_scale),
            ("contact_friction_scale", &d.contact_friction_scale),
            ("contact_restitution", &d.contact_restitution),
        ];
        for (name, dist) in entries {
            let Some(dist) = dist else { continue };
            let at = |k: &'static str| [K("montecarlo"), K("dispersions"), K(name), K(k)];
            let pair_ok = |p: &[f64; 2]| p.iter().all(|x| x.is_finite()) && p[0] <= p[1];
            match (dist.uniform, dist.normal) {
                (Some(u), None) if !pair_ok(&u) => {
                    return Err(self.error_at(
                        &at("uniform"),
                        format!("is {u:?}; expected [lo, hi] with lo <= hi"),
                    ))
                }
                (None, Some(n)) if !(n.iter().all(|x| x.is_finite()) && n[1] >= 0.0) => {
                    return Err(self.error_at(
                        &at("normal"),
                        format!("is {n:?}; expected [mean, std] with std >= 0"),
                    ))
                }
                (Some(_), None) | (None, Some(_)) => {}
                _ => {
                    return Err(self.error_at(
                        &[K("montecarlo"), K("dispersions"), K(name)],
                        "expected exactly one of uniform = [lo, hi] or normal = [mean, std]",
                    ))
                }
            }
            if let Some(c) = dist.clip {
                if !pair_ok(&c) {
                    return Err(self.error_at(
                        &at("clip"),
                        format!("is {c:?}; expected [lo, hi] with lo <= hi"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// This scenario with numbers replaced at dotted keys (`servicer.joint_positions.joint2`,
    /// `target.angular_velocity_body_deg_s`, `run.seed`): the text is edited, keeping its
    /// comments and layout, then parsed and validated again. Missing tables and keys are
    /// created. Floats are written in their shortest exact form, so the result is exact.
    pub fn with_overrides(
        &self,
        overrides: &BTreeMap<String, Override>,
    ) -> Result<Scenario, ConfigError> {
        let err = |key: &str, message: String| ConfigError {
            file: self.path.display().to_string(),
            line: None,
            key: Some(key.to_string()),
            message,
        };
        let mut doc: toml_edit::DocumentMut = self
            .text
            .parse()
            .map_err(|e| err("", format!("cannot edit the scenario: {e}")))?;
        for (key, value) in overrides {
            let parts: Vec<&str> = key.split('.').collect();
            let (last, tables) = parts
                .split_last()
                .ok_or_else(|| err(key, "empty key".into()))?;
            let v = match value {
                Override::Float(x) => toml_edit::value(*x),
                Override::Integer(i) => toml_edit::value(*i),
                Override::Floats(xs) => {
                    let mut a = toml_edit::Array::new();
                    for x in xs {
                        a.push(*x);
                    }
                    toml_edit::value(a)
                }
            };
            let table =
                match override_target(doc.as_table_mut(), tables).map_err(|m| err(key, m))? {
                    Target::Table(t) => t,
                    Target::Inline(it) => {
                        let value = v.into_value().expect("a value");
                        let decor = it.get(last).map(|old| old.decor().clone());
                        it.insert(*last, value);
                        if let (Some(decor), Some(v)) = (decor, it.get_mut(last)) {
                            *v.decor_mut() = decor;
                        }
                        continue;
                    }
                };
            let keep = table
                .get(last)
                .and_then(|i| i.as_value())
                .map(|v| v.decor().clone());
            table[*last] = v;
            if let (Some(decor), Some(v)) = (keep, table[*last].as_value_mut()) {
                *v.decor_mut() = decor;
            }
        }
        Scenario::from_str_at(&doc.to_string(), &self.path)
    }

    /// An error pointing at the key `path` of this scenario's file.
    pub fn error_at(&self, path: &[Seg], message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.path.display().to_string(),
            line: locate(&self.text, path).map(|b| line_of(&self.text, b)),
            key: Some(path_string(path)),
            message: message.into(),
        }
    }

    /// Number of plant steps per control period.
    pub fn steps_per_control(&self) -> u64 {
        self.spec.run.control_period_ns / self.spec.run.dt_ns
    }

    /// Number of control periods in the run.
    pub fn control_ticks(&self) -> u64 {
        let period_s = self.spec.run.control_period_ns as f64 * 1e-9;
        (self.spec.run.duration_s / period_s).round() as u64
    }

    fn validate_flex(&self, i: usize, f: &FlexSpec) -> Result<(), ConfigError> {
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

    fn validate_contact(&self, c: &ContactSpec) -> Result<(), ConfigError> {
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
        if !s.flex.is_empty() {
            return Err(self.error_at(
                &[K("contact")],
                "is given with [[flex]] links; contact on a flexible arm is not supported yet \
                 (remove one of the two)",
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

    fn validate_law(&self, l: &ContactLaw, path: &[Seg]) -> Result<(), ConfigError> {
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

    fn validate_feature(&self, i: usize, f: &FeatureSpec) -> Result<(), ConfigError> {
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

    /// The files the scenario reads besides itself and its robot (target feature meshes).
    pub fn input_files(&self) -> Vec<PathBuf> {
        self.spec
            .target
            .features
            .iter()
            .filter_map(|f| f.mesh.as_deref())
            .map(|m| self.resolve(m))
            .collect()
    }

    /// A path given in the scenario, relative to the scenario file.
    pub fn resolve(&self, relative: &str) -> PathBuf {
        self.path
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join(relative)
    }

    fn validate(&self) -> Result<(), ConfigError> {
        use Seg::Key as K;
        let s = &self.spec;
        let positive = |v: f64, path: &[Seg], what: &str| -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(self.error_at(path, format!("is {v}; expected {what} > 0")))
            }
        };
        let finite3 = |v: &[f64; 3], path: &[Seg]| -> Result<(), ConfigError> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(self.error_at(path, "contains NaN or infinity; expected finite numbers"))
            }
        };
        if s.run.dt_ns == 0 {
            return Err(self.error_at(
                &[K("run"), K("dt_ns")],
                "is 0; expected a plant step > 0 ns",
            ));
        }
        if s.run.control_period_ns == 0 || !s.run.control_period_ns.is_multiple_of(s.run.dt_ns) {
            return Err(self.error_at(
                &[K("run"), K("control_period_ns")],
                format!(
                    "is {} ns; expected a positive integer multiple of run.dt_ns = {} ns",
                    s.run.control_period_ns, s.run.dt_ns
                ),
            ));
        }
        positive(
            s.run.duration_s,
            &[K("run"), K("duration_s")],
            "a duration in seconds",
        )?;
        if s.run.duration_s > MAX_DURATION_S {
            return Err(self.error_at(
                &[K("run"), K("duration_s")],
                format!(
                    "is {} s; expected at most {MAX_DURATION_S} s (about 11.6 days)",
                    s.run.duration_s
                ),
            ));
        }
        let sp = &s.success;
        positive(
            sp.position_m,
            &[K("success"), K("position_m")],
            "a position tolerance in metres",
        )?;
        positive(
            sp.attitude_deg,
            &[K("success"), K("attitude_deg")],
            "an attitude tolerance in degrees",
        )?;
        if sp.attitude_deg > 180.0 {
            return Err(self.error_at(
                &[K("success"), K("attitude_deg")],
                format!(
                    "is {} deg; expected a tolerance of at most 180 deg (an error angle never exceeds it)",
                    sp.attitude_deg
                ),
            ));
        }
        if !(sp.settle_by_s.is_finite() && sp.settle_by_s >= 0.0) {
            return Err(self.error_at(
                &[K("success"), K("settle_by_s")],
                format!("is {}; expected a time >= 0 s", sp.settle_by_s),
            ));
        }
        positive(
            s.orbit.mu_m3_s2,
            &[K("orbit"), K("mu_m3_s2")],
            "a gravitational parameter",
        )?;
        positive(
            s.orbit.body_radius_m,
            &[K("orbit"), K("body_radius_m")],
            "a radius",
        )?;
        positive(
            s.orbit.perigee_altitude_m,
            &[K("orbit"), K("perigee_altitude_m")],
            "an altitude",
        )?;
        if !(0.0..1.0).contains(&s.orbit.eccentricity) {
            return Err(self.error_at(
                &[K("orbit"), K("eccentricity")],
                format!(
                    "is {}; expected 0 <= e < 1 (a closed orbit)",
                    s.orbit.eccentricity
                ),
            ));
        }
        if !s.orbit.true_anomaly_deg.is_finite() {
            return Err(self.error_at(
                &[K("orbit"), K("true_anomaly_deg")],
                "expected a finite angle",
            ));
        }
        finite3(
            &s.servicer.position_lvlh_m,
            &[K("servicer"), K("position_lvlh_m")],
        )?;
        finite3(
            &s.servicer.velocity_lvlh_m_s,
            &[K("servicer"), K("velocity_lvlh_m_s")],
        )?;
        finite3(
            &s.servicer.attitude_lvlh_rpy_deg,
            &[K("servicer"), K("attitude_lvlh_rpy_deg")],
        )?;
        finite3(
            &s.servicer.angular_velocity_body_deg_s,
            &[K("servicer"), K("angular_velocity_body_deg_s")],
        )?;
        for (table, map) in [
            ("joint_positions", &s.servicer.joint_positions),
            ("joint_rates", &s.servicer.joint_rates),
        ] {
            for (name, v) in map {
                if !v.is_finite() {
                    return Err(self.error_at(
                        &[K("servicer"), K(table), K(name)],
                        "expected a finite number",
                    ));
                }
            }
        }
        positive(s.target.radius_m, &[K("target"), K("radius_m")], "a radius")?;
        positive(s.target.length_m, &[K("target"), K("length_m")], "a length")?;
        positive(s.target.mass_kg, &[K("target"), K("mass_kg")], "a mass")?;
        if let Some(i) = s.target.inertia_kg_m2 {
            let ok = i.iter().all(|x| x.is_finite() && *x > 0.0)
                && i[0] + i[1] >= i[2]
                && i[1] + i[2] >= i[0]
                && i[0] + i[2] >= i[1];
            if !ok {
                return Err(self.error_at(
                    &[K("target"), K("inertia_kg_m2")],
                    format!(
                        "{i:?} is not a physical inertia; expected three positive principal moments, \
                         each at most the sum of the other two"
                    ),
                ));
            }
        }
        finite3(
            &s.target.attitude_lvlh_rpy_deg,
            &[K("target"), K("attitude_lvlh_rpy_deg")],
        )?;
        finite3(
            &s.target.angular_velocity_body_deg_s,
            &[K("target"), K("angular_velocity_body_deg_s")],
        )?;
        finite3(
            &s.target.capture.position_m,
            &[K("target"), K("capture"), K("position_m")],
        )?;
        finite3(
            &s.target.capture.rpy_deg,
            &[K("target"), K("capture"), K("rpy_deg")],
        )?;
        for (key, v) in [
            ("joint_effort_max", s.actuators.joint_effort_max),
            ("base_force_max_n", s.actuators.base_force_max_n),
            ("base_torque_max_nm", s.actuators.base_torque_max_nm),
        ] {
            if let Some(v) = v {
                positive(v, &[K("actuators"), K(key)], "a limit")?;
            }
        }
        for (name, v) in &s.actuators.joint_effort_max_by_joint {
            positive(
                *v,
                &[K("actuators"), K("joint_effort_max_by_joint"), K(name)],
                "a limit",
            )?;
        }
        for (key, v) in [
            ("position_stiffness", s.limits.position_stiffness),
            ("position_damping", s.limits.position_damping),
            ("velocity_damping", s.limits.velocity_damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(self.error_at(&[K("limits"), K(key)], format!("is {v}; expected >= 0")));
            }
        }
        let sensors = &s.sensors;
        for (name, spec) in [
            ("joint_encoders", &sensors.joint_encoders),
            ("joint_rates", &sensors.joint_rates),
            ("star_tracker", &sensors.star_tracker),
            ("gyro", &sensors.gyro),
            ("base_position", &sensors.base_position),
            ("base_velocity", &sensors.base_velocity),
            ("target_position", &sensors.target_position),
            ("target_attitude", &sensors.target_attitude),
        ] {
            for (key, v) in [
                ("noise_std", spec.noise_std),
                ("bias_random_walk", spec.bias_random_walk),
                ("quantization", spec.quantization),
                ("rate_hz", spec.rate_hz),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(self.error_at(
                        &[K("sensors"), K(name), K(key)],
                        format!("is {v}; expected a finite value >= 0"),
                    ));
                }
            }
            if !spec.bias.is_finite() {
                return Err(self.error_at(
                    &[K("sensors"), K(name), K("bias")],
                    "expected a finite number",
                ));
            }
            if spec.rate_hz > 0.0 {
                let period_ns = 1e9 / spec.rate_hz;
                let steps = period_ns / s.run.dt_ns as f64;
                if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
                    return Err(self.error_at(
                        &[K("sensors"), K(name), K("rate_hz")],
                        format!(
                            "{} Hz gives a sample period of {period_ns} ns; expected a whole number of \
                             plant steps (run.dt_ns = {} ns)",
                            spec.rate_hz, s.run.dt_ns
                        ),
                    ));
                }
            }
        }
        for (i, d) in s.disturbances.iter().enumerate() {
            let p = |k: &'static str| [K("disturbances"), Seg::Index(i), K(k)];
            finite3(&d.force_n, &p("force_n"))?;
            finite3(&d.torque_nm, &p("torque_nm"))?;
            if !(d.start_s.is_finite() && d.start_s >= 0.0) {
                return Err(self.error_at(
                    &p("start_s"),
                    format!("is {}; expected a time >= 0 s", d.start_s),
                ));
            }
            if let Some(e) = d.end_s {
                if !(e.is_finite() && e > d.start_s) {
                    return Err(self.error_at(
                        &p("end_s"),
                        format!("is {e}; expected a time after start_s = {}", d.start_s),
                    ));
                }
            }
        }
        if let Some(rho) = s.run.rho_infinity {
            if !(0.0..=1.0).contains(&rho) {
                return Err(self.error_at(
                    &[K("run"), K("rho_infinity")],
                    format!("is {rho}; expected a spectral radius from 0 to 1"),
                ));
            }
        }
        for (i, f) in s.flex.iter().enumerate() {
            self.validate_flex(i, f)?;
            if s.flex[..i].iter().any(|g| g.link == f.link) {
                return Err(self.error_at(
                    &[K("flex"), Seg::Index(i), K("link")],
                    format!(
                        "\"{}\" has two [[flex]] entries; expected one per link",
                        f.link
                    ),
                ));
            }
        }
        for (i, f) in s.target.features.iter().enumerate() {
            self.validate_feature(i, f)?;
        }
        if let Some(c) = &s.contact {
            self.validate_contact(c)?;
        }
        if let Some(a) = &s.target.capture.approach {
            let at = |k: &'static str| [K("target"), K("capture"), K("approach"), K(k)];
            if !(a.start_s.is_finite() && a.start_s >= 0.0) {
                return Err(self.error_at(
                    &at("start_s"),
                    format!("is {}; expected a time >= 0 s", a.start_s),
                ));
            }
            positive(a.speed_m_s, &at("speed_m_s"), "an approach speed [m/s]")?;
            finite3(&a.standoff_m, &at("standoff_m"))?;
        }
        positive(
            s.gnc.mass_scale,
            &[K("gnc"), K("mass_scale")],
            "a scale of the GNC model's masses",
        )?;
        positive(
            s.gnc.inertia_scale,
            &[K("gnc"), K("inertia_scale")],
            "a scale of the GNC model's inertias",
        )?;
        if let Some(mc) = &s.montecarlo {
            self.validate_montecarlo(mc)?;
        }
        if !self.robot_path.exists() {
            return Err(self.error_at(
                &[K("run"), K("robot")],
                format!(
                    "robot file {} does not exist (paths are relative to the scenario file)",
                    self.robot_path.display()
                ),
            ));
        }
        Ok(())
    }
}

/// The dotted key written on the line holding byte `at` (or the table it heads).
fn key_at(text: &str, at: usize) -> Option<String> {
    let line_start = text[..at.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let code = line.split('#').next().unwrap_or("").trim();
    let table_of = |l: &str| {
        l.trim()
            .trim_start_matches('[')
            .trim_end_matches(']')
            .trim()
            .to_string()
    };
    if code.starts_with('[') {
        return Some(table_of(code));
    }
    let key = code.split('=').next()?.trim();
    if key.is_empty() {
        return None;
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .find(|l| l.starts_with('['))
        .map(table_of);
    Some(match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

/// A short hint for the commonest TOML mistakes.
fn expected_hint(message: &str) -> &'static str {
    if message.contains("unknown field") {
        " (check the spelling; unknown keys are errors)"
    } else {
        ""
    }
}

/// Where an override's value goes.
enum Target<'a> {
    Table(&'a mut toml_edit::Table),
    Inline(&'a mut toml_edit::InlineTable),
}

/// Walks `parts` from `table`: tables by name (created when missing), `name[i]` for the
/// i-th of an array of tables, and an inline table as the last part
/// (`flex[0].stiffness.ea_n`).
fn override_target<'a>(
    table: &'a mut toml_edit::Table,
    parts: &[&str],
) -> Result<Target<'a>, String> {
    let Some((t, rest)) = parts.split_first() else {
        return Ok(Target::Table(table));
    };
    let (name, index) = match t.split_once('[') {
        Some((name, i)) => {
            let i = i
                .strip_suffix(']')
                .and_then(|i| i.parse::<usize>().ok())
                .ok_or_else(|| format!("`{t}`: expected name[index]"))?;
            (name, Some(i))
        }
        None => (*t, None),
    };
    let item = match index {
        None => table
            .entry(name)
            .or_insert_with(|| toml_edit::Item::Table(toml_edit::Table::new())),
        Some(_) => table
            .get_mut(name)
            .ok_or_else(|| format!("no `{name}` entries"))?,
    };
    match (item, index) {
        (toml_edit::Item::Table(t), None) => override_target(t, rest),
        (toml_edit::Item::ArrayOfTables(a), Some(i)) => {
            let len = a.len();
            let t = a
                .get_mut(i)
                .ok_or_else(|| format!("`{name}` has {len} entries, not {}", i + 1))?;
            override_target(t, rest)
        }
        (toml_edit::Item::Value(toml_edit::Value::InlineTable(it)), None) if rest.is_empty() => {
            Ok(Target::Inline(it))
        }
        _ => Err(format!("`{t}` is not a table")),
    }
}
