//! The contact model of a scenario: the bodies' shapes, the pairs that may touch and
//! their laws.

use nalgebra::{Matrix3, Vector3};
use parry3d_f64::query::epa::EPA;
use parry3d_f64::query::gjk::VoronoiSimplex;
use spacehil_config::{ContactLaw, ContactSpec, Scenario, Seg, ShapeKind};
use spacehil_multibody as mb;

use super::manifold::{Feature, Manifold, MAX_POINTS};
use super::{mesh, Body, BodyShape, Contact, Law, Memory, PairStats, Placed, Shape, ShapePair};
use crate::PlantError;

use Seg::Key as K;

/// A pair of bodies (by name) that may touch, with its law.
type Declared = (String, String, ContactLaw);

impl Contact {
    /// The contact model of a scenario, for the plant's model `model` (the robot).
    pub fn new(scenario: &Scenario, model: &mb::Model) -> Result<Option<Contact>, PlantError> {
        let Some(spec) = &scenario.spec.contact else {
            return Ok(None);
        };
        let r = spec.rounding_m;
        let mut shapes = robot_shapes(scenario, model, r)?;
        target_shapes(scenario, r, &mut shapes)?;
        let declared = declared_pairs(spec, model, &shapes);
        let (pairs, laws, pair_names) = shape_pairs(scenario, spec, model, &shapes, &declared)?;
        let n = pairs.len();
        let zero = Placed {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
            center: Vector3::zeros(),
            origin: Vector3::zeros(),
            v_origin: Vector3::zeros(),
            omega: Vector3::zeros(),
        };
        Ok(Some(Contact {
            model: spec.model,
            placed: vec![zero; shapes.len()],
            shapes,
            memory: vec![Memory::default(); n],
            near: vec![true; n],
            points: Vec::with_capacity(n * MAX_POINTS),
            touching: vec![false; pair_names.len()],
            stats: vec![PairStats::default(); pair_names.len()],
            pairs,
            laws,
            pair_names,
            substeps: spec.substeps,
            simplex: VoronoiSimplex::new(),
            epa: warmed_up_epa(),
            features: [Feature::default(); 2],
            manifold: Manifold::default(),
            peak_since_tick: 0.0,
            begins: 0,
            any_contact_s: 0.0,
        }))
    }
}

/// An EPA whose buffers have grown on two overlapping boxes and a box in a cylinder, so
/// that the step's first deep penetrations do not allocate.
fn warmed_up_epa() -> EPA {
    use parry3d_f64::math::Vector;
    use parry3d_f64::shape::{Cuboid, Cylinder};
    let mut epa = EPA::new();
    let mut simplex = VoronoiSimplex::new();
    let (cube, cylinder) = (
        Cuboid::new(Vector::new(0.5, 0.3, 0.2)),
        Cylinder::new(0.4, 0.6),
    );
    let rot = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.5).into_inner();
    let pose = super::shape::pose(&rot, &Vector3::new(0.1, 0.05, -0.02));
    for _ in 0..2 {
        super::core_contact(&pose, &cube, &cube, 0.0, &mut simplex, &mut epa);
        super::core_contact(&pose, &cube, &cylinder, 0.0, &mut simplex, &mut epa);
    }
    epa
}

/// The links' `<collision>` shapes.
fn robot_shapes(
    scenario: &Scenario,
    model: &mb::Model,
    r: f64,
) -> Result<Vec<BodyShape>, PlantError> {
    let urdf = &scenario.robot_path;
    let mut shapes = Vec::new();
    for c in mb::collision_shapes(model, urdf)? {
        let name = model.link(c.link).name.clone();
        let shape = Shape::new(
            &c.geometry,
            c.rot_in_link,
            c.pos_in_link,
            r,
            mesh::load_vertices,
        )
        .map_err(|e| PlantError::Geometry(format!("{}: link \"{name}\": {e}", urdf.display())))?;
        shapes.push(BodyShape {
            body: Body::Link(c.link),
            name,
            shape,
        });
    }
    Ok(shapes)
}

/// The target's cylinder and its scenario features, into `shapes`.
fn target_shapes(
    scenario: &Scenario,
    r: f64,
    shapes: &mut Vec<BodyShape>,
) -> Result<(), PlantError> {
    let t = &scenario.spec.target;
    let cylinder = mb::Geometry::Cylinder {
        radius: t.radius_m,
        length: t.length_m,
    };
    shapes.push(BodyShape {
        body: Body::Target,
        name: "target/body".into(),
        shape: Shape::new(
            &cylinder,
            Matrix3::identity(),
            Vector3::zeros(),
            r,
            mesh::load_vertices,
        )
        .expect("a cylinder"),
    });
    for (i, f) in t.features.iter().enumerate() {
        let g = match f.shape {
            ShapeKind::Box => mb::Geometry::Box {
                size: f.size_m.unwrap_or_default(),
            },
            ShapeKind::Cylinder => mb::Geometry::Cylinder {
                radius: f.radius_m.unwrap_or_default(),
                length: f.length_m.unwrap_or_default(),
            },
            ShapeKind::Sphere => mb::Geometry::Sphere {
                radius: f.radius_m.unwrap_or_default(),
            },
            ShapeKind::Mesh => mb::Geometry::Mesh {
                path: mb::asset_path(
                    scenario.path.parent().unwrap_or(std::path::Path::new(".")),
                    f.mesh.as_deref().unwrap_or_default(),
                )
                .map_err(|e| {
                    PlantError::Geometry(format!(
                        "{}: target feature {}: {e}",
                        scenario.path.display(),
                        f.name
                    ))
                })?,
                scale: f.scale,
            },
        };
        let rpy = f.rpy_deg.map(f64::to_radians);
        let rot = nalgebra::Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner();
        let shape = Shape::new(&g, rot, Vector3::from(f.position_m), r, mesh::load_vertices)
            .map_err(|e| {
                PlantError::from(
                    scenario.error_at(&[K("target"), K("features"), Seg::Index(i), K("shape")], e),
                )
            })?;
        shapes.push(BodyShape {
            body: Body::Target,
            name: format!("target/{}", f.name),
            shape,
        });
    }
    Ok(())
}

/// The declared pairs, or every link with geometry against the target; with
/// `self_collision`, every two links not joined by one joint too.
fn declared_pairs(spec: &ContactSpec, model: &mb::Model, shapes: &[BodyShape]) -> Vec<Declared> {
    let mut declared: Vec<Declared> = Vec::new();
    if spec.pairs.is_empty() {
        let mut seen: Vec<&str> = Vec::new();
        for s in shapes {
            if matches!(s.body, Body::Link(_)) && !seen.contains(&s.name.as_str()) {
                seen.push(&s.name);
                declared.push((s.name.clone(), "target".into(), spec.law));
            }
        }
    } else {
        for p in &spec.pairs {
            declared.push((p.a.clone(), p.b.clone(), p.law(&spec.law)));
        }
    }
    if spec.self_collision {
        let links: Vec<(mb::LinkId, String)> = {
            let mut v: Vec<(mb::LinkId, String)> = Vec::new();
            for s in shapes {
                if let Body::Link(l) = s.body {
                    if !v.iter().any(|(x, _)| *x == l) {
                        v.push((l, s.name.clone()));
                    }
                }
            }
            v
        };
        for (i, (la, na)) in links.iter().enumerate() {
            for (lb, nb) in &links[i + 1..] {
                if !adjacent(model, *la, *lb) {
                    declared.push((na.clone(), nb.clone(), spec.law));
                }
            }
        }
    }
    declared
}

/// Every pair of shapes of each declared pair (shapes of one body never), with the laws
/// and the pairs' names.
#[allow(clippy::type_complexity)]
fn shape_pairs(
    scenario: &Scenario,
    spec: &ContactSpec,
    model: &mb::Model,
    shapes: &[BodyShape],
    declared: &[Declared],
) -> Result<(Vec<ShapePair>, Vec<Law>, Vec<(String, String)>), PlantError> {
    let mut pairs = Vec::new();
    let mut laws = Vec::new();
    let mut pair_names = Vec::new();
    let body_mass = |s: &BodyShape| match s.body {
        Body::Target => scenario.spec.target.mass_kg,
        Body::Link(l) => model
            .links()
            .iter()
            .filter(|x| x.body == model.link(l).body)
            .map(|x| x.mass)
            .sum(),
    };
    for (bi, (a, b, law)) in declared.iter().enumerate() {
        let select = |name: &str, key: &'static str| -> Result<Vec<usize>, PlantError> {
            let idx: Vec<usize> = shapes
                .iter()
                .enumerate()
                .filter(|(_, s)| s.name == name || (name == "target" && s.body == Body::Target))
                .map(|(i, _)| i)
                .collect();
            if idx.is_empty() {
                let mut names: Vec<&str> = shapes.iter().map(|s| s.name.as_str()).collect();
                names.dedup();
                let msg = format!(
                    "\"{name}\" has no collision shape; expected \"target\", a target \
                     feature or a link with <collision>: {}",
                    names.join(", ")
                );
                return Err(if spec.pairs.is_empty() {
                    PlantError::Geometry(msg)
                } else {
                    scenario
                        .error_at(&[K("contact"), K("pairs"), Seg::Index(bi), K(key)], msg)
                        .into()
                });
            }
            Ok(idx)
        };
        let (sa, sb) = (select(a, "a")?, select(b, "b")?);
        laws.push(Law::new(law));
        pair_names.push((a.clone(), b.clone()));
        for &i in &sa {
            for &j in &sb {
                let same_body = match (shapes[i].body, shapes[j].body) {
                    (Body::Target, Body::Target) => true,
                    (Body::Link(x), Body::Link(y)) => model.link(x).body == model.link(y).body,
                    _ => false,
                };
                if !same_body
                    && !pairs
                        .iter()
                        .any(|p: &ShapePair| (p.a, p.b) == (i, j) || (p.a, p.b) == (j, i))
                {
                    let (ma, mb) = (body_mass(&shapes[i]), body_mass(&shapes[j]));
                    pairs.push(ShapePair {
                        a: i,
                        b: j,
                        law: laws.len() - 1,
                        body_pair: bi,
                        reduced_mass: ma * mb / (ma + mb),
                    });
                }
            }
        }
    }
    Ok((pairs, laws, pair_names))
}

/// Two links on bodies joined by one joint.
fn adjacent(model: &mb::Model, a: mb::LinkId, b: mb::LinkId) -> bool {
    let parent_body = |l: mb::LinkId| {
        let mut p = model.link(l).parent;
        while let Some(x) = p {
            if model.link(x).body != model.link(l).body {
                return Some(model.link(x).body);
            }
            p = model.link(x).parent;
        }
        None
    };
    let (ba, bb) = (model.link(a).body, model.link(b).body);
    parent_body(a) == Some(bb) || parent_body(b) == Some(ba)
}
