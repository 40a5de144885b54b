//! Collision geometry of the robot's links, from URDF `<collision>` elements (a geometry
//! description only: building shapes and finding contacts is the plant's).

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use crate::error::{ModelError, ModelErrorKind as K, Subject};
use crate::model::{LinkId, Model};
use crate::urdf::{parse, read_file};

/// A primitive or a mesh, in its own frame (cylinders along z, as in URDF).
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// Full edge lengths [m].
    Box {
        size: [f64; 3],
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A mesh file (STL or OBJ), used as its convex hull, scaled per axis.
    Mesh {
        path: PathBuf,
        scale: [f64; 3],
    },
}

/// One `<collision>` element of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionShape {
    pub link: LinkId,
    /// Pose of the geometry in the link's URDF frame.
    pub rot_in_link: Matrix3<f64>,
    pub pos_in_link: Vector3<f64>,
    pub geometry: Geometry,
}

/// Every link's collision shapes, in URDF order, for `model` built from the file `urdf`.
/// Mesh paths are resolved against the URDF's folder (`package://name/` and `file://`
/// prefixes are dropped); errors name the file and line of the link.
pub fn collision_shapes(model: &Model, urdf: &Path) -> Result<Vec<CollisionShape>, ModelError> {
    let text = read_file(urdf)?;
    let file = urdf.display().to_string();
    let (robot, scan) = parse(&text).map_err(|e| e.in_file(&file))?;
    let dir = urdf.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for link in &robot.links {
        let Some(id) = model.link_id(&link.name) else {
            continue;
        };
        let line = scan.links.get(&link.name).map(|i| i.line);
        let bad = |msg: String| {
            ModelError::new(K::CollisionGeometry, Subject::Link(link.name.clone()), msg)
                .at_line(line)
                .in_file(&file)
        };
        for c in &link.collision {
            let positive = |what: &str, v: f64| {
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(bad(format!("collision {what} is {v}; expected > 0 m")))
                }
            };
            let geometry =
                match &c.geometry {
                    urdf_rs::Geometry::Box { size } => {
                        for v in size.0 {
                            positive("box size", v)?;
                        }
                        Geometry::Box { size: size.0 }
                    }
                    urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                        radius: positive("cylinder radius", *radius)?,
                        length: positive("cylinder length", *length)?,
                    },
                    urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
                        radius: positive("sphere radius", *radius)?,
                    },
                    urdf_rs::Geometry::Capsule { .. } => return Err(bad(
                        "collision capsule is not supported; expected box, cylinder, sphere or \
                         mesh"
                            .into(),
                    )),
                    urdf_rs::Geometry::Mesh { filename, scale } => {
                        let path = crate::urdf::asset_path(dir, filename)
                            .map_err(|e| bad(e.to_string()))?;
                        let scale = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
                        for v in scale {
                            positive("mesh scale", v)?;
                        }
                        Geometry::Mesh { path, scale }
                    }
                };
            let rpy = c.origin.rpy.0;
            out.push(CollisionShape {
                link: id,
                rot_in_link: nalgebra::Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])
                    .into_inner(),
                pos_in_link: Vector3::from(c.origin.xyz.0),
                geometry,
            });
        }
    }
    Ok(out)
}
