//! Contact between the servicer's links and the target (and, optionally, between links).
//!
//! Geometry: each body's convex shapes ([`shape`]): the links' URDF `<collision>` elements,
//! the target's cylinder (along its z axis, centred on its CoM) and its scenario features.
//! A touching shape pair gives, with the manifold model, up to four points from its support
//! faces clipped against each other ([`manifold`]), or, with the point model, one point
//! midway between the closest points of the surfaces; each with the pair's normal from a
//! to b and its own penetration depth. Law ([`law`]): Hunt-Crossley normal force per point,
//! with the damping set at the pair's onset for its restitution; friction: stick-slip
//! bristles ([`friction`]) with the manifold model, regularised Coulomb with the point
//! model. The wrench on b is `f` at each point, on a `-f`, so momentum is exchanged exactly.
//!
//! Stepping: contact forces are functions of the state (and, for friction, of bristles
//! fixed within a step), evaluated in every RK4 stage. The plant takes `substeps` RK4 steps
//! per plant step while [`Contact::observe`] finds a pair touching or close enough to touch
//! within the step; otherwise the plant step is kept. Nothing allocates: where two cores
//! overlap (a penetration deeper than the roundings) EPA takes over, with buffers kept
//! from one query to the next and warmed up when the model is built.

pub mod friction;
mod from_scenario;
pub mod law;
pub mod manifold;
pub mod mesh;
pub mod shape;

use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::epa::EPA;
use parry3d_f64::query::gjk::{self, CsoPoint, GJKResult, VoronoiSimplex};
use parry3d_f64::shape::SupportMap;

use spacehil_config::ContactModel;
use spacehil_multibody as mb;

use friction::{Bristles, Frame, Friction};
pub use law::Law;
use manifold::{Feature, Manifold, MAX_POINTS};
pub use shape::Shape;

use shape::{from_vector, pose};

/// What a shape is fixed to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Body {
    Link(mb::LinkId),
    Target,
}

/// A shape and its body.
#[derive(Clone, Debug)]
pub struct BodyShape {
    pub body: Body,
    /// The link's name, `target/body` (the cylinder) or `target/<feature>`.
    pub name: String,
    pub shape: Shape,
}

/// Two shapes that may touch, and which law and declared pair they belong to.
#[derive(Clone, Copy, Debug)]
struct ShapePair {
    a: usize,
    b: usize,
    law: usize,
    body_pair: usize,
    /// `m_a m_b / (m_a + m_b)` of the two bodies [kg] (the friction's damping).
    reduced_mass: f64,
}

/// What a shape pair remembers between steps.
#[derive(Clone, Copy, Debug, Default)]
struct Memory {
    active: bool,
    v_in: f64,
    since_ns: i64,
    peak_n: f64,
    bristles: Bristles,
}

/// One point of a touching shape pair.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactPoint {
    /// The shape pair (internal order).
    pub shape_pair: usize,
    /// The declared body pair (index into [`Contact::pair_names`]).
    pub body_pair: usize,
    pub body_a: Option<mb::LinkId>,
    pub body_b: Option<mb::LinkId>,
    /// Midway between the surfaces, in O [m].
    pub point_o: Vector3<f64>,
    /// Unit normal from a to b, in O.
    pub normal_o: Vector3<f64>,
    /// Penetration depth [m] (> 0) and its rate [m/s] (> 0 approaching).
    pub penetration: f64,
    pub rate: f64,
    pub normal_force: f64,
    /// Force on b, in O [N] (normal plus friction).
    pub force_on_b_o: Vector3<f64>,
    /// Deeper than the two shapes' roundings: their cores overlap (see [`PairStats`]).
    pub cores_overlap: bool,
    /// The manifold model's friction at this point (zero with the point model).
    pub friction: Friction,
    /// The force's derivatives here, for an implicit integrator.
    pub linearised: Linearised,
}

/// The derivatives of a point's force on b, all >= 0: along the normal by the penetration
/// [N/m] and its rate [N s/m], in the tangent plane by the relative displacement [N/m] and
/// velocity [N s/m] (a sticking bristle; zero while sliding).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Linearised {
    pub normal_stiffness: f64,
    pub normal_damping: f64,
    pub tangent_stiffness: f64,
    pub tangent_damping: f64,
}

/// The contact wrench on the target, in O: force, torque about its CoM, and torque about
/// the servicer base's CoM (the servicer feels the opposite of both).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TargetWrench {
    pub force_o: Vector3<f64>,
    pub torque_o: Vector3<f64>,
    pub torque_about_base_o: Vector3<f64>,
}

/// The target's motion in O.
#[derive(Clone, Copy, Debug)]
pub struct TargetMotion {
    pub position: Vector3<f64>,
    pub rot: Matrix3<f64>,
    pub velocity: Vector3<f64>,
    pub omega_o: Vector3<f64>,
}

/// A shape placed in O, with its body's motion.
#[derive(Clone, Copy, Debug)]
struct Placed {
    rot: Matrix3<f64>,
    pos: Vector3<f64>,
    center: Vector3<f64>,
    /// The body's reference point (link frame origin or target CoM), its velocity and
    /// angular velocity, in O.
    origin: Vector3<f64>,
    v_origin: Vector3<f64>,
    omega: Vector3<f64>,
}

impl Placed {
    fn frame(&self) -> Frame<'_> {
        Frame {
            rot: &self.rot,
            pos: &self.pos,
        }
    }

    fn velocity_at(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.v_origin + self.omega.cross(&(p - self.origin))
    }
}

/// Per declared pair, over the run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairStats {
    pub begins: u64,
    pub peak_normal_force_n: f64,
    pub max_penetration_m: f64,
    pub max_approach_speed_m_s: f64,
    /// Time with at least one shape pair touching [s].
    pub contact_s: f64,
    pub first_contact_s: Option<f64>,
    /// Observations with the convex cores overlapping (penetration deeper than the
    /// roundings): the contact point and normal come from EPA and are less smooth. A sign
    /// of too soft a contact, too few sub-steps, or bodies that start inside each other.
    pub cores_overlapped: u64,
}

/// The contact model and its workspace.
pub struct Contact {
    model: ContactModel,
    shapes: Vec<BodyShape>,
    pairs: Vec<ShapePair>,
    laws: Vec<Law>,
    pair_names: Vec<(String, String)>,
    substeps: u32,
    memory: Vec<Memory>,
    /// Shape pairs that could touch within the step (from the last `evaluate(Some(_))`):
    /// the only ones the force evaluations look at.
    near: Vec<bool>,
    placed: Vec<Placed>,
    points: Vec<ContactPoint>,
    simplex: VoronoiSimplex,
    /// EPA for overlapping cores, kept so that its buffers are reused (warmed up when the
    /// model is built).
    epa: EPA,
    features: [Feature; 2],
    manifold: Manifold,
    stats: Vec<PairStats>,
    touching: Vec<bool>,
    peak_since_tick: f64,
    begins: u64,
    any_contact_s: f64,
}

/// Gap under which a pair counts as close, besides what it can close within a step [m].
const NEAR_M: f64 = 1e-3;

impl Contact {
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    pub fn shapes(&self) -> &[BodyShape] {
        &self.shapes
    }

    /// The declared body pairs `(a, b)`, in the order events and statistics index them.
    pub fn pair_names(&self) -> &[(String, String)] {
        &self.pair_names
    }

    /// Number of shape pairs checked.
    pub fn n_shape_pairs(&self) -> usize {
        self.pairs.len()
    }

    pub fn stats(&self) -> &[PairStats] {
        &self.stats
    }

    /// The contacts of the last evaluation.
    pub fn points(&self) -> &[ContactPoint] {
        &self.points
    }

    /// Time with any pair touching so far [s].
    pub fn contact_s(&self) -> f64 {
        self.any_contact_s
    }

    /// Contact begins so far.
    pub fn begins(&self) -> u64 {
        self.begins
    }

    /// The largest normal force since the last call [N].
    pub fn take_peak(&mut self) -> f64 {
        std::mem::take(&mut self.peak_since_tick)
    }

    /// Places every shape in O (needs forward kinematics and velocities in `data`).
    pub fn place(&mut self, model: &mb::Model, data: &mb::Data, target: &TargetMotion) {
        for (s, p) in self.shapes.iter().zip(self.placed.iter_mut()) {
            let (rot_b, origin, v_origin, omega) = match s.body {
                Body::Link(l) => {
                    let (rot, pos) = mb::link_pose(model, data, l);
                    let tw = mb::link_twist(model, data, l);
                    (rot, pos, tw.lin, tw.ang)
                }
                Body::Target => (target.rot, target.position, target.velocity, target.omega_o),
            };
            p.rot = rot_b * s.shape.rot_in_body;
            p.pos = origin + rot_b * s.shape.pos_in_body;
            p.center = origin + rot_b * s.shape.bound_center;
            p.origin = origin;
            p.v_origin = v_origin;
            p.omega = omega;
        }
    }

    /// Finds the touching pairs and their forces (needs [`Contact::place`]). With
    /// `step_s`, checks every pair and says whether any touches or could within a step of
    /// `step_s` (marking those); without, checks only the pairs so marked.
    pub fn evaluate(&mut self, step_s: Option<f64>) -> bool {
        self.points.clear();
        let mut near = false;
        for (k, pr) in self.pairs.iter().enumerate() {
            if step_s.is_none() && !self.near[k] {
                continue;
            }
            if step_s.is_some() {
                self.near[k] = false;
            }
            let (pa, pb) = (&self.placed[pr.a], &self.placed[pr.b]);
            let (sa, sb) = (&self.shapes[pr.a].shape, &self.shapes[pr.b].shape);
            let reach = match step_s {
                Some(h) => {
                    let speed = (pa.velocity_at(&pa.center) - pb.velocity_at(&pb.center)).norm()
                        + pa.omega.norm() * sa.bound_radius
                        + pb.omega.norm() * sb.bound_radius;
                    2.0 * speed * h + NEAR_M
                }
                None => 0.0,
            };
            let sphere_gap = (pa.center - pb.center).norm() - sa.bound_radius - sb.bound_radius;
            if sphere_gap > reach {
                continue;
            }
            let rounding = sa.rounding + sb.rounding;
            let pose_a = pose(&pa.rot, &pa.pos);
            let pose_ab = pose_a.inv_mul(&pose(&pb.rot, &pb.pos));
            let result = core_contact(
                &pose_ab,
                sa.core.support_map(),
                sb.core.support_map(),
                reach + rounding,
                &mut self.simplex,
                &mut self.epa,
            );
            let GJKResult::ClosestPoints(p1, p2, n1) = result else {
                continue;
            };
            let core_gap = (p2 - p1).dot(n1);
            let depth = rounding - core_gap;
            if -depth <= reach {
                near = true;
                self.near[k] = true;
            }
            if depth <= 0.0 {
                continue;
            }
            let normal = pa.rot * from_vector(n1);
            let n = normal / normal.norm();
            let qa = pa.pos + pa.rot * from_vector(p1) + n * sa.rounding;
            let qb = pa.pos + pa.rot * from_vector(p2) - n * sb.rounding;
            let m = &mut self.manifold;
            m.n = 0;
            if self.model == ContactModel::Manifold {
                let [fa, fb] = &mut self.features;
                manifold::support_feature(&sa.core, &pa.rot, &pa.pos, &n, fa);
                manifold::support_feature(&sb.core, &pb.rot, &pb.pos, &-n, fb);
                manifold::manifold(fa, fb, &n, sa.rounding, sb.rounding, m);
            }
            if m.n == 0 {
                m.point[0] = (qa + qb) * 0.5;
                m.depth[0] = depth;
                m.n = 1;
            }
            let mut used = [false; MAX_POINTS];
            for i in 0..m.n {
                let c = point_force(
                    self.model,
                    &self.laws[pr.law],
                    pr,
                    &self.memory[k],
                    &mut used,
                    (pa, pb),
                    &m.point[i],
                    &n,
                    m.depth[i],
                );
                let link = |i: usize| match self.shapes[i].body {
                    Body::Link(l) => Some(l),
                    Body::Target => None,
                };
                self.points.push(ContactPoint {
                    shape_pair: k,
                    body_pair: pr.body_pair,
                    body_a: link(pr.a),
                    body_b: link(pr.b),
                    cores_overlap: core_gap < 0.0,
                    ..c
                });
            }
        }
        near
    }

    /// Adds the contact wrenches of the last evaluation: to the links' external wrenches
    /// (about their CoMs) and to the target's force and torque about its CoM, in O.
    /// `base_com` is the servicer base's CoM, for the torque about it.
    pub fn apply(
        &self,
        model: &mb::Model,
        data: &mb::Data,
        ext: &mut [mb::LinkWrench],
        target_position: &Vector3<f64>,
        base_com: &Vector3<f64>,
    ) -> TargetWrench {
        let mut w = TargetWrench::default();
        for c in &self.points {
            for (body, f) in [(c.body_a, -c.force_on_b_o), (c.body_b, c.force_on_b_o)] {
                match body {
                    Some(l) => {
                        let com = mb::link_com(model, data, l);
                        ext[l.0].force_inertial += f;
                        ext[l.0].torque_inertial += (c.point_o - com).cross(&f);
                    }
                    None => {
                        w.force_o += f;
                        w.torque_o += (c.point_o - target_position).cross(&f);
                        w.torque_about_base_o += (c.point_o - base_com).cross(&f);
                    }
                }
            }
        }
        w
    }

    /// After a step to `t_ns` (needs [`Contact::evaluate`] at the new state): contact begins
    /// and ends, as `event(begin, pair, value, limit)`, the statistics, and the friction
    /// bristles moved to where the pairs now touch. `step_s` is the step just taken.
    pub fn observe(
        &mut self,
        t_ns: i64,
        step_s: f64,
        mut event: impl FnMut(bool, usize, f64, f64),
    ) {
        self.touching.fill(false);
        let mut j = 0;
        for k in 0..self.pairs.len() {
            let pr = self.pairs[k];
            // Points come in pair order.
            let first = j;
            while self.points.get(j).is_some_and(|c| c.shape_pair == k) {
                j += 1;
            }
            let here = &self.points[first..j];
            let mem = &mut self.memory[k];
            let st = &mut self.stats[pr.body_pair];
            if here.is_empty() {
                if mem.active {
                    mem.active = false;
                    mem.bristles.clear();
                    let held_s = (t_ns - mem.since_ns) as f64 * 1e-9;
                    event(false, pr.body_pair, mem.peak_n, held_s);
                }
                continue;
            }
            let normal_n: f64 = here.iter().map(|c| c.normal_force).sum();
            let rate = here.iter().map(|c| c.rate).fold(f64::MIN, f64::max);
            if mem.active {
                mem.peak_n = mem.peak_n.max(normal_n);
            } else {
                *mem = Memory {
                    active: true,
                    v_in: rate.max(0.0),
                    since_ns: t_ns,
                    peak_n: normal_n,
                    bristles: Bristles::default(),
                };
                st.begins += 1;
                self.begins += 1;
                st.first_contact_s.get_or_insert(t_ns as f64 * 1e-9);
                st.max_approach_speed_m_s = st.max_approach_speed_m_s.max(rate);
                event(true, pr.body_pair, rate, 0.0);
            }
            if self.model == ContactModel::Manifold {
                let (pa, pb) = (&self.placed[pr.a], &self.placed[pr.b]);
                mem.bristles.update(
                    &self.laws[pr.law],
                    (pa.frame(), pb.frame()),
                    here.iter()
                        .map(|c| (&c.point_o, &c.friction, c.normal_force)),
                );
            }
            self.touching[pr.body_pair] = true;
            st.peak_normal_force_n = st.peak_normal_force_n.max(normal_n);
            for c in here {
                st.max_penetration_m = st.max_penetration_m.max(c.penetration);
            }
            st.cores_overlapped += here[0].cores_overlap as u64;
            self.peak_since_tick = self.peak_since_tick.max(normal_n);
        }
        for (st, &t) in self.stats.iter_mut().zip(&self.touching) {
            if t {
                st.contact_s += step_s;
            }
        }
        if self.touching.iter().any(|&t| t) {
            self.any_contact_s += step_s;
        }
    }
}

/// The closest points of two convex cores (`b` at `pose_ab` in `a`'s frame) within
/// `prediction`, and their normal: GJK, then, where the cores overlap, EPA with the buffers
/// of `epa` (parry's own contact query makes a new EPA, which allocates, each time).
pub(crate) fn core_contact(
    pose_ab: &Pose,
    a: &dyn SupportMap,
    b: &dyn SupportMap,
    prediction: f64,
    simplex: &mut VoronoiSimplex,
    epa: &mut EPA,
) -> GJKResult {
    let dir = pose_ab.translation.try_normalize().unwrap_or(Vector::X);
    simplex.reset(CsoPoint::from_shapes(pose_ab, a, b, dir));
    let closest = gjk::closest_points(pose_ab, a, b, prediction, true, simplex);
    if closest != GJKResult::Intersection {
        return closest;
    }
    match epa.closest_points(pose_ab, a, b, simplex) {
        Some((p1, p2, n)) => GJKResult::ClosestPoints(p1, p2, n),
        None => GJKResult::NoIntersection(Vector::X),
    }
}

/// The force at one point of a touching pair: normal (Hunt-Crossley, damped for the pair's
/// restitution) and friction (the model's).
#[allow(clippy::too_many_arguments)]
fn point_force(
    model: ContactModel,
    law: &Law,
    pr: &ShapePair,
    mem: &Memory,
    used: &mut [bool; MAX_POINTS],
    (pa, pb): (&Placed, &Placed),
    point: &Vector3<f64>,
    n: &Vector3<f64>,
    depth: f64,
) -> ContactPoint {
    let v_rel = pb.velocity_at(point) - pa.velocity_at(point);
    let rate = -v_rel.dot(n);
    let alpha = law.alpha(if mem.active { mem.v_in } else { rate });
    let fn_ = law.normal_force(alpha, depth, rate);
    let v_t = v_rel - n * v_rel.dot(n);
    let mut friction = Friction::default();
    let mut linearised = Linearised::default();
    if fn_ > 0.0 {
        linearised.normal_stiffness = law.normal_stiffness(depth) * (1.0 + alpha * rate);
        linearised.normal_damping = law.stiffness * depth.powf(law.exponent) * alpha;
    }
    let f_t = match model {
        ContactModel::Manifold => {
            friction = friction::friction(
                law,
                pr.reduced_mass,
                &mem.bristles,
                used,
                (pa.frame(), pb.frame()),
                point,
                n,
                depth,
                fn_,
                &v_t,
            );
            if !friction.sliding {
                linearised.tangent_stiffness = friction.stiffness;
                linearised.tangent_damping = friction.damping;
            }
            friction.force_o
        }
        ContactModel::Point => {
            // Damping: the secant `mu(s) N / s` (2 mu_s N / v_c at s = 0).
            let s = v_t.norm();
            if s > 0.0 {
                linearised.tangent_damping = law.friction(s) * fn_ / s;
                v_t * (-law.friction(s) * fn_ / s)
            } else {
                linearised.tangent_damping =
                    2.0 * law.friction_static * fn_ / law.critical_velocity;
                Vector3::zeros()
            }
        }
    };
    ContactPoint {
        point_o: *point,
        normal_o: *n,
        penetration: depth,
        rate,
        normal_force: fn_,
        force_on_b_o: n * fn_ + f_t,
        friction,
        linearised,
        ..ContactPoint::default()
    }
}
