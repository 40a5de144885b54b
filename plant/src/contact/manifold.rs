//! Contact manifolds: where two convex shapes touch, as up to [`MAX_POINTS`] points.
//!
//! GJK gives the normal `n` from a to b. Each core's support feature toward the other (a's
//! toward `n`, b's toward `-n`) is a vertex, an edge or a face: a face when its normal lies
//! within [`FLAT_DEG`] of the direction, an edge when the edge lies within [`FLAT_DEG`] of
//! the plane normal to it. The two features are projected on the plane normal to `n` and
//! clipped against each other (Sutherland-Hodgman for two faces); at each clipped point
//! the gap is measured along `n` between the two features, and the points that penetrate
//! are kept: the deepest and those spanning the largest area. A vertex on either side, or
//! two crossing edges, leave one point: GJK's. Nothing allocates: every buffer is an array.

use nalgebra::{Matrix3, Vector2, Vector3};
use parry3d_f64::shape::ConvexPolyhedron;

use super::shape::{from_vector, Core};

/// At most this many points per touching pair.
pub const MAX_POINTS: usize = 4;
/// A face's normal (an edge's perpendicular) within this angle of the contact normal makes
/// it the support feature [deg]. Large, so that a face seen at a slant still carries the
/// corners that penetrate (only those count), and small enough to pick one face.
pub const FLAT_DEG: f64 = 20.0;
/// Vertices of a support feature at most; a cylinder's cap is this polygon.
const MAX_FEATURE: usize = 16;
const MAX_CLIPPED: usize = 2 * MAX_FEATURE + 4;

/// `cos` and `sin` of [`FLAT_DEG`].
const COS_FLAT: f64 = 0.939_692_620_785_908_4;
const SIN_FLAT: f64 = 0.342_020_143_325_668_7;

/// A support feature in O: one vertex, an edge (two) or a convex face (three or more, in
/// order around it).
#[derive(Clone, Copy, Debug)]
pub struct Feature {
    pub n: usize,
    pub v: [Vector3<f64>; MAX_FEATURE],
}

impl Default for Feature {
    fn default() -> Self {
        Feature {
            n: 0,
            v: [Vector3::zeros(); MAX_FEATURE],
        }
    }
}

impl Feature {
    fn push(&mut self, p: Vector3<f64>) {
        if self.n < MAX_FEATURE {
            self.v[self.n] = p;
            self.n += 1;
        }
    }

    fn vertices(&self) -> &[Vector3<f64>] {
        &self.v[..self.n]
    }
}

/// The points of a manifold: midway between the surfaces, in O, and their penetration [m].
#[derive(Clone, Copy, Debug, Default)]
pub struct Manifold {
    pub n: usize,
    pub point: [Vector3<f64>; MAX_POINTS],
    pub depth: [f64; MAX_POINTS],
}

/// The support feature of `core` placed at `(rot, pos)` toward the unit direction `dir_o`.
pub fn support_feature(
    core: &Core,
    rot: &Matrix3<f64>,
    pos: &Vector3<f64>,
    dir_o: &Vector3<f64>,
    out: &mut Feature,
) {
    out.n = 0;
    let d = rot.tr_mul(dir_o);
    match core {
        Core::Point(_) => out.push(Vector3::zeros()),
        Core::Cuboid(c) => cuboid_feature(&from_vector(c.half_extents), &d, out),
        Core::Cylinder(c) => cylinder_feature(c.half_height, c.radius, &d, out),
        Core::Hull(h) => hull_feature(h, &d, out),
    }
    for v in &mut out.v[..out.n] {
        *v = pos + rot * *v;
    }
}

fn sign(x: f64) -> f64 {
    if x < 0.0 {
        -1.0
    } else {
        1.0
    }
}

fn cuboid_feature(h: &Vector3<f64>, d: &Vector3<f64>, out: &mut Feature) {
    let i = d.iamax();
    let corner = Vector3::new(sign(d.x) * h.x, sign(d.y) * h.y, sign(d.z) * h.z);
    if d[i].abs() >= COS_FLAT {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        for (sj, sk) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
            let mut v = corner;
            v[j] = sj * h[j];
            v[k] = sk * h[k];
            out.push(v);
        }
        return;
    }
    let flat: Vec3Mask = [0, 1, 2].map(|j| d[j].abs() <= SIN_FLAT);
    match flat.iter().filter(|&&f| f).count() {
        1 => {
            let j = flat.iter().position(|&f| f).expect("one axis");
            for s in [1.0, -1.0] {
                let mut v = corner;
                v[j] = s * h[j];
                out.push(v);
            }
        }
        _ => out.push(corner),
    }
}

type Vec3Mask = [bool; 3];

/// `cos` and `sin` of `k * 22.5` deg, k = 0..4.
const CIRCLE: [(f64, f64); 5] = [
    (1.0, 0.0),
    (0.923_879_532_511_286_7, 0.382_683_432_365_089_8),
    (
        std::f64::consts::FRAC_1_SQRT_2,
        std::f64::consts::FRAC_1_SQRT_2,
    ),
    (0.382_683_432_365_089_8, 0.923_879_532_511_286_7),
    (0.0, 1.0),
];

/// parry's cylinder: axis y, `half_height`, `radius`.
fn cylinder_feature(half_height: f64, radius: f64, d: &Vector3<f64>, out: &mut Feature) {
    let radial = (d.x * d.x + d.z * d.z).sqrt();
    let y = sign(d.y) * half_height;
    if d.y.abs() >= COS_FLAT {
        // The cap's rim as a 16-gon, counter-clockwise seen from +y.
        for k in 0..MAX_FEATURE {
            let (c, s) = CIRCLE[k % 4];
            let (c, s) = match k / 4 {
                0 => (c, s),
                1 => (-s, c),
                2 => (-c, -s),
                _ => (s, -c),
            };
            out.push(Vector3::new(radius * c, y, -radius * s));
        }
        return;
    }
    let u = Vector3::new(d.x / radial, 0.0, d.z / radial) * radius;
    if d.y.abs() <= SIN_FLAT {
        out.push(u + Vector3::new(0.0, half_height, 0.0));
        out.push(u - Vector3::new(0.0, half_height, 0.0));
    } else {
        out.push(u + Vector3::new(0.0, y, 0.0));
    }
}

fn hull_feature(h: &ConvexPolyhedron, d: &Vector3<f64>, out: &mut Feature) {
    let dir = super::shape::vector(d);
    let best = h
        .faces()
        .iter()
        .max_by(|a, b| a.normal.dot(dir).total_cmp(&b.normal.dot(dir)))
        .expect("a hull has faces");
    if best.normal.dot(dir) >= COS_FLAT {
        let first = best.first_vertex_or_edge as usize;
        let n = best.num_vertices_or_edges as usize;
        let ids = &h.vertices_adj_to_face()[first..first + n];
        // A subset of a convex polygon's vertices, in order, is convex.
        let m = n.min(MAX_FEATURE);
        for k in 0..m {
            out.push(from_vector(h.points()[ids[k * n / m] as usize]));
        }
        return;
    }
    let far = h
        .points()
        .iter()
        .max_by(|a, b| a.dot(dir).total_cmp(&b.dot(dir)))
        .expect("a hull has vertices");
    out.push(from_vector(*far));
}

/// The plane normal to `n`: two unit vectors spanning it.
fn basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.6 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&a).normalize();
    (t1, n.cross(&t1))
}

/// A feature seen along `n`: its 2-D outline and how to go back to the feature in 3-D.
struct Projected<'a> {
    f: &'a Feature,
    p: [Vector2<f64>; MAX_FEATURE],
    /// A face's plane (normal, a point on it).
    plane: (Vector3<f64>, Vector3<f64>),
}

impl<'a> Projected<'a> {
    fn new(f: &'a Feature, t: &(Vector3<f64>, Vector3<f64>)) -> Projected<'a> {
        let mut p = [Vector2::zeros(); MAX_FEATURE];
        for (q, v) in p.iter_mut().zip(f.vertices()) {
            *q = Vector2::new(v.dot(&t.0), v.dot(&t.1));
        }
        let mut normal = Vector3::zeros();
        let mut centre = Vector3::zeros();
        if f.n >= 3 {
            // Newell's normal; its sign does not matter.
            for (i, a) in f.vertices().iter().enumerate() {
                let b = f.v[(i + 1) % f.n];
                normal += (a - b).cross(&(a + b));
                centre += a;
            }
            centre /= f.n as f64;
        }
        Projected {
            f,
            p,
            plane: (normal, centre),
        }
    }

    fn outline(&self) -> &[Vector2<f64>] {
        &self.p[..self.f.n]
    }

    /// The feature's point seen at `u` along `n` (`x0` is `u` in 3-D, on the plane
    /// through the origin normal to `n`).
    fn lift(&self, u: &Vector2<f64>, x0: &Vector3<f64>, n: &Vector3<f64>) -> Vector3<f64> {
        if self.f.n >= 3 {
            let (m, c) = &self.plane;
            return x0 + n * (m.dot(&(c - x0)) / m.dot(n));
        }
        let (p0, p1) = (self.p[0], self.p[1]);
        let e = p1 - p0;
        let s = ((u - p0).dot(&e) / e.norm_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        self.f.v[0] + (self.f.v[1] - self.f.v[0]) * s
    }
}

fn cross2(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Signed area of an outline (> 0 counter-clockwise).
fn area(p: &[Vector2<f64>]) -> f64 {
    (0..p.len())
        .map(|i| cross2(&p[i], &p[(i + 1) % p.len()]))
        .sum::<f64>()
        * 0.5
}

/// The outline of `b` clipped to the convex outline `a` (Sutherland-Hodgman).
fn clip_polygon(a: &[Vector2<f64>], b: &[Vector2<f64>], out: &mut [Vector2<f64>]) -> usize {
    let orient = sign(area(a));
    let mut buf = [[Vector2::zeros(); MAX_CLIPPED]; 2];
    let mut n = b.len();
    buf[0][..n].copy_from_slice(b);
    let mut src = 0;
    for i in 0..a.len() {
        let (e0, e1) = (a[i], a[(i + 1) % a.len()]);
        let e = e1 - e0;
        let side = |p: &Vector2<f64>| orient * cross2(&e, &(p - e0));
        let (from, to) = if src == 0 {
            let (x, y) = buf.split_at_mut(1);
            (&x[0], &mut y[0])
        } else {
            let (x, y) = buf.split_at_mut(1);
            (&y[0], &mut x[0])
        };
        let mut m = 0;
        for j in 0..n {
            let (p, q) = (from[j], from[(j + 1) % n]);
            let (sp, sq) = (side(&p), side(&q));
            if sp >= 0.0 && m < MAX_CLIPPED {
                to[m] = p;
                m += 1;
            }
            if (sp >= 0.0) != (sq >= 0.0) && m < MAX_CLIPPED {
                to[m] = p + (q - p) * (sp / (sp - sq));
                m += 1;
            }
        }
        n = m;
        src = 1 - src;
        if n == 0 {
            return 0;
        }
    }
    out[..n].copy_from_slice(&buf[src][..n]);
    n
}

/// The segment `s0 s1` clipped to the convex outline `a`: its two ends, or none.
fn clip_segment(
    a: &[Vector2<f64>],
    s0: &Vector2<f64>,
    s1: &Vector2<f64>,
) -> Option<[Vector2<f64>; 2]> {
    let orient = sign(area(a));
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let d = s1 - s0;
    for i in 0..a.len() {
        let (e0, e1) = (a[i], a[(i + 1) % a.len()]);
        let e = e1 - e0;
        let f0 = orient * cross2(&e, &(s0 - e0));
        let df = orient * cross2(&e, &d);
        if df == 0.0 {
            if f0 < 0.0 {
                return None;
            }
            continue;
        }
        let t = -f0 / df;
        if df > 0.0 {
            lo = lo.max(t);
        } else {
            hi = hi.min(t);
        }
    }
    (lo <= hi).then(|| [s0 + d * lo, s0 + d * hi])
}

/// The overlap of two parallel segments seen along `n`, or none when they cross.
fn overlap(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> Option<[Vector2<f64>; 2]> {
    let (da, db) = (a[1] - a[0], b[1] - b[0]);
    let (la, lb) = (da.norm(), db.norm());
    if la == 0.0 || lb == 0.0 || cross2(&da, &db).abs() > SIN_FLAT * la * lb {
        return None;
    }
    let u = da / la;
    let (b0, b1) = ((b[0] - a[0]).dot(&u), (b[1] - a[0]).dot(&u));
    let lo = b0.min(b1).max(0.0);
    let hi = b0.max(b1).min(la);
    (lo <= hi).then(|| [a[0] + u * lo, a[0] + u * hi])
}

/// The manifold of features `fa` (a's, toward `n`) and `fb` (b's, toward `-n`), cores
/// rounded by `ra` and `rb`. Leaves `out.n = 0` where GJK's single point is the answer.
pub fn manifold(
    fa: &Feature,
    fb: &Feature,
    n: &Vector3<f64>,
    ra: f64,
    rb: f64,
    out: &mut Manifold,
) {
    out.n = 0;
    if fa.n < 2 || fb.n < 2 {
        return;
    }
    let t = basis(n);
    let (pa, pb) = (Projected::new(fa, &t), Projected::new(fb, &t));
    let mut clipped = [Vector2::zeros(); MAX_CLIPPED];
    let m = match (fa.n >= 3, fb.n >= 3) {
        (true, true) => clip_polygon(pa.outline(), pb.outline(), &mut clipped),
        (true, false) => put(clip_segment(pa.outline(), &pb.p[0], &pb.p[1]), &mut clipped),
        (false, true) => put(clip_segment(pb.outline(), &pa.p[0], &pa.p[1]), &mut clipped),
        (false, false) => put(overlap(pa.outline(), pb.outline()), &mut clipped),
    };
    let mut cand = [(Vector3::zeros(), 0.0); MAX_CLIPPED];
    let mut k = 0;
    for u in &clipped[..m] {
        let x0 = t.0 * u.x + t.1 * u.y;
        let (a, b) = (pa.lift(u, &x0, n), pb.lift(u, &x0, n));
        let depth = ra + rb - n.dot(&(b - a));
        if depth > 0.0 {
            cand[k] = (((a + n * ra) + (b - n * rb)) * 0.5, depth);
            k += 1;
        }
    }
    reduce(&cand[..k], n, out);
}

fn put(seg: Option<[Vector2<f64>; 2]>, out: &mut [Vector2<f64>]) -> usize {
    match seg {
        Some(s) => {
            out[..2].copy_from_slice(&s);
            2
        }
        None => 0,
    }
}

/// At most [`MAX_POINTS`] of `cand`: the deepest, the farthest from it, the one making the
/// largest triangle with those, and the one farthest outside that triangle.
fn reduce(cand: &[(Vector3<f64>, f64)], n: &Vector3<f64>, out: &mut Manifold) {
    let take = |i: usize, out: &mut Manifold| {
        out.point[out.n] = cand[i].0;
        out.depth[out.n] = cand[i].1;
        out.n += 1;
    };
    if cand.len() <= MAX_POINTS {
        for i in 0..cand.len() {
            take(i, out);
        }
        return;
    }
    let best = |score: &dyn Fn(&Vector3<f64>) -> f64| {
        (0..cand.len())
            .max_by(|&i, &j| score(&cand[i].0).total_cmp(&score(&cand[j].0)))
            .expect("candidates")
    };
    let i0 = (0..cand.len())
        .max_by(|&i, &j| cand[i].1.total_cmp(&cand[j].1))
        .expect("candidates");
    let p0 = cand[i0].0;
    let i1 = best(&|p| (p - p0).norm_squared());
    let p1 = cand[i1].0;
    let i2 = best(&|p| (p1 - p0).cross(&(p - p0)).dot(n).abs());
    let p2 = cand[i2].0;
    let turn = sign((p1 - p0).cross(&(p2 - p0)).dot(n));
    let outside = |p: &Vector3<f64>| {
        [(p0, p1), (p1, p2), (p2, p0)]
            .iter()
            .map(|(a, b)| -turn * (b - a).cross(&(p - a)).dot(n))
            .fold(f64::MIN, f64::max)
    };
    let i3 = best(&outside);
    for i in [i0, i1, i2, i3] {
        take(i, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::shape::Cuboid;

    fn cuboid(h: [f64; 3]) -> Core {
        Core::Cuboid(Cuboid::new(super::super::shape::vector(&Vector3::from(h))))
    }

    #[test]
    fn a_box_face_on_a_larger_face_touches_at_its_four_corners() {
        let (big, small) = (cuboid([1.0, 1.0, 0.1]), cuboid([0.1, 0.2, 0.05]));
        let n = Vector3::z();
        let (mut fa, mut fb) = (Feature::default(), Feature::default());
        support_feature(&big, &Matrix3::identity(), &Vector3::zeros(), &n, &mut fa);
        // The small box sits 1 mm into the big one's top face, tilted 1 mrad about x.
        let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 1e-3).into_inner();
        let pos = Vector3::new(0.3, -0.2, 0.1 + 0.05 - 0.001);
        support_feature(&small, &rot, &pos, &-n, &mut fb);
        assert_eq!((fa.n, fb.n), (4, 4));
        let mut m = Manifold::default();
        manifold(&fa, &fb, &n, 0.0, 0.0, &mut m);
        assert_eq!(m.n, 4);
        for i in 0..4 {
            let corner =
                fb.v.iter()
                    .take(4)
                    .find(|v| (v.xy() - m.point[i].xy()).norm() < 1e-12);
            let corner = corner.expect("each point is a corner of the small box");
            let want = 0.1 - corner.z;
            assert!(
                (m.depth[i] - want).abs() < 1e-12,
                "{} vs {want}",
                m.depth[i]
            );
        }
    }

    #[test]
    fn a_tilted_face_keeps_only_the_corners_that_penetrate() {
        let (big, small) = (cuboid([1.0, 1.0, 0.1]), cuboid([0.1, 0.1, 0.05]));
        let n = Vector3::z();
        let (mut fa, mut fb) = (Feature::default(), Feature::default());
        support_feature(&big, &Matrix3::identity(), &Vector3::zeros(), &n, &mut fa);
        // Tilted 0.1 rad about y: the corners at x = +0.1 sit 20 mm above the others.
        let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), -0.1).into_inner();
        let pos = Vector3::new(
            0.0,
            0.0,
            0.1 + 0.05 * 0.1f64.cos() + 0.1 * 0.1f64.sin() - 0.002,
        );
        support_feature(&small, &rot, &pos, &-n, &mut fb);
        let mut m = Manifold::default();
        manifold(&fa, &fb, &n, 0.0, 0.0, &mut m);
        assert_eq!(m.n, 2, "the lower edge's two corners");
        for i in 0..2 {
            assert!(m.point[i].x < 0.0);
            assert!((m.depth[i] - 0.002).abs() < 1e-12);
        }
    }

    #[test]
    fn a_cylinder_on_its_side_touches_along_a_line_and_an_edge_on_a_face_at_its_ends() {
        let plate = cuboid([1.0, 1.0, 0.1]);
        let n = Vector3::z();
        let (mut fa, mut fb) = (Feature::default(), Feature::default());
        support_feature(&plate, &Matrix3::identity(), &Vector3::zeros(), &n, &mut fa);
        let cyl = Core::Cylinder(parry3d_f64::shape::Cylinder::new(0.2, 0.05));
        // parry's axis y lies along O's y: the side faces down.
        support_feature(
            &cyl,
            &Matrix3::identity(),
            &Vector3::new(0.0, 0.0, 0.149),
            &-n,
            &mut fb,
        );
        assert_eq!(fb.n, 2);
        let mut m = Manifold::default();
        manifold(&fa, &fb, &n, 0.0, 0.0, &mut m);
        assert_eq!(m.n, 2);
        assert!((m.point[0].y.abs() - 0.2).abs() < 1e-12 && (m.depth[0] - 1e-3).abs() < 1e-12);
        // Its cap down: 16 rim points, reduced to 4 spanning the cap.
        let up =
            nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        support_feature(
            &cyl,
            up.matrix(),
            &Vector3::new(0.0, 0.0, 0.299),
            &-n,
            &mut fb,
        );
        assert_eq!(fb.n, 16);
        manifold(&fa, &fb, &n, 0.0, 0.0, &mut m);
        assert_eq!(m.n, 4);
        let centroid: Vector3<f64> = m.point.iter().sum::<Vector3<f64>>() / 4.0;
        assert!(
            centroid.xy().norm() < 0.02,
            "spread over the cap: {centroid}"
        );
    }
}
