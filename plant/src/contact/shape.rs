//! Convex collision shapes: a convex core (parry3d) dilated by a rounding radius.
//!
//! Contact is found between the cores with GJK (no allocation) and the rounding taken off
//! the distance, so spheres are exact, boxes and cylinders keep their outer size with
//! rounded edges, and mesh hulls grow by the rounding.

use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Matrix, Pose, Rotation, Vector};
use parry3d_f64::shape::{Ball, ConvexPolyhedron, Cuboid, Cylinder, Shape as _, SupportMap};
use spacehil_multibody::Geometry;

/// The convex core.
#[derive(Clone, Debug)]
pub enum Core {
    Point(Ball),
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Hull(ConvexPolyhedron),
}

impl Core {
    pub fn support_map(&self) -> &dyn SupportMap {
        match self {
            Core::Point(b) => b,
            Core::Cuboid(c) => c,
            Core::Cylinder(c) => c,
            Core::Hull(h) => h,
        }
    }
}

/// A shape fixed in a body's frame (a link's URDF frame, or the target's frame T).
#[derive(Clone, Debug)]
pub struct Shape {
    pub core: Core,
    /// Pose of the core in the body frame (cylinder cores have parry's y axis along z).
    pub rot_in_body: Matrix3<f64>,
    pub pos_in_body: Vector3<f64>,
    pub rounding: f64,
    /// Bounding sphere in the body frame, rounding included.
    pub bound_center: Vector3<f64>,
    pub bound_radius: f64,
}

/// `parry` vector from nalgebra.
pub fn vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// nalgebra vector from `parry`.
pub fn from_vector(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// `parry` pose from a rotation and a position.
pub fn pose(rot: &Matrix3<f64>, pos: &Vector3<f64>) -> Pose {
    let m = Matrix::from_cols_slice(rot.as_slice());
    Pose::from_parts(vector(pos), Rotation::from_mat3(&m).normalize())
}

impl Shape {
    /// The shape of a geometry at `(rot, pos)` in its body frame. `rounding` is the edge
    /// rounding of boxes and cylinders (capped at half their smallest size) and the
    /// dilation of mesh hulls; `mesh` loads a mesh's vertices. Errors say what is wrong.
    pub fn new(
        geometry: &Geometry,
        rot: Matrix3<f64>,
        pos: Vector3<f64>,
        rounding: f64,
        mesh: impl Fn(&std::path::Path, [f64; 3]) -> Result<Vec<[f64; 3]>, String>,
    ) -> Result<Shape, String> {
        let mut core_rot = Matrix3::identity();
        let (core, r) = match geometry {
            Geometry::Sphere { radius } => (Core::Point(Ball::new(0.0)), *radius),
            Geometry::Box { size } => {
                let half = Vector3::from(*size) / 2.0;
                let r = rounding.min(0.5 * half.min());
                let core = Cuboid::new(vector(&half.add_scalar(-r)));
                (Core::Cuboid(core), r)
            }
            Geometry::Cylinder { radius, length } => {
                let r = rounding.min(0.5 * radius.min(length / 2.0));
                // parry's cylinders lie along y; URDF's along z.
                core_rot = nalgebra::Rotation3::from_axis_angle(
                    &Vector3::x_axis(),
                    std::f64::consts::FRAC_PI_2,
                )
                .into_inner();
                (
                    Core::Cylinder(Cylinder::new(length / 2.0 - r, radius - r)),
                    r,
                )
            }
            Geometry::Mesh { path, scale } => {
                let points = mesh(path, *scale)?;
                check_volume(&points).map_err(|e| format!("mesh {}: {e}", path.display()))?;
                let pts: Vec<Vector> = points
                    .iter()
                    .map(|p| Vector::new(p[0], p[1], p[2]))
                    .collect();
                let hull = ConvexPolyhedron::from_convex_hull(&pts).ok_or_else(|| {
                    format!("mesh {}: its convex hull cannot be built", path.display())
                })?;
                (Core::Hull(hull), rounding)
            }
        };
        let rot_in_body = rot * core_rot;
        let bs = core.support_map_bounding_sphere();
        Ok(Shape {
            bound_center: pos + rot_in_body * from_vector(bs.0),
            bound_radius: bs.1 + r,
            core,
            rot_in_body,
            pos_in_body: pos,
            rounding: r,
        })
    }
}

impl Core {
    /// Bounding sphere of the core in its own frame: (centre, radius).
    fn support_map_bounding_sphere(&self) -> (Vector, f64) {
        let s = match self {
            Core::Point(b) => b.compute_local_bounding_sphere(),
            Core::Cuboid(c) => c.compute_local_bounding_sphere(),
            Core::Cylinder(c) => c.compute_local_bounding_sphere(),
            Core::Hull(h) => h.compute_local_bounding_sphere(),
        };
        (s.center, s.radius)
    }
}

/// A hull needs four points that span a volume: no line, no plane.
fn check_volume(p: &[[f64; 3]]) -> Result<(), String> {
    let v: Vec<Vector3<f64>> = p.iter().map(|x| Vector3::from(*x)).collect();
    if v.len() < 4 {
        return Err(format!(
            "has {} vertices; a convex hull needs at least 4 that span a volume",
            v.len()
        ));
    }
    let far = |f: &dyn Fn(&Vector3<f64>) -> f64| {
        v.iter()
            .copied()
            .max_by(|a, b| f(a).total_cmp(&f(b)))
            .expect("vertices")
    };
    let p0 = v[0];
    let p1 = far(&|x| (x - p0).norm());
    let extent = (p1 - p0).norm();
    let axis = (p1 - p0) / extent.max(f64::MIN_POSITIVE);
    let p2 = far(&|x| (x - p0).cross(&axis).norm());
    let normal = (p2 - p0).cross(&axis);
    let p3 = far(&|x| (x - p0).dot(&normal).abs());
    let thickness = if normal.norm() > 0.0 {
        (p3 - p0).dot(&normal).abs() / normal.norm()
    } else {
        0.0
    };
    if extent == 0.0 || normal.norm() <= 1e-9 * extent || thickness <= 1e-9 * extent {
        return Err(format!(
            "is degenerate: its {} vertices lie on a line or in a plane; a convex hull needs \
             volume",
            v.len()
        ));
    }
    Ok(())
}
