//! Stick-slip friction of the manifold model: an elastic bristle per contact point.
//!
//! A bristle joins a material point of a (`A*`) and one of b (`B*`) that coincided when it
//! formed; its stretch `delta` is `B* - A*` in the tangent plane. The friction on b is the
//! bristle's `-k_t delta - c_t v_t`, capped at `mu N`: below the cap the bodies stick (no
//! creep: the stretch stays as long as they do), at it they slide. `mu` is `mu_s` while
//! the bristle sticks and `mu_d` once it slides. `k_t = d f_n / d d` (the normal
//! stiffness at this penetration, so the tangential and normal modes ring alike) and
//! `c_t = 2 sqrt(k_t m)` with `m` the pair's reduced mass (critical for one point).
//!
//! Bristles live between steps: within a step (every RK4 stage) they are fixed to their
//! bodies, so the force is a function of the state; after the step each point's bristle is
//! moved to where it now touches, and a sliding one is shortened to `mu_d N / k_t`.
//! Points are matched to bristles by where they touch on a, within [`MATCH_M`].

use nalgebra::{Matrix3, Vector3};

use super::law::Law;
use super::manifold::MAX_POINTS;

/// A point more than this from every bristle of its pair starts a new one [m].
pub const MATCH_M: f64 = 3e-3;

/// One bristle, in the two shapes' frames.
#[derive(Clone, Copy, Debug, Default)]
pub struct Bristle {
    a_local: Vector3<f64>,
    b_local: Vector3<f64>,
    sliding: bool,
}

/// A shape pair's bristles.
#[derive(Clone, Copy, Debug, Default)]
pub struct Bristles {
    n: usize,
    b: [Bristle; MAX_POINTS],
}

/// A shape placed in O: the frame the bristles are fixed to.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    pub rot: &'a Matrix3<f64>,
    pub pos: &'a Vector3<f64>,
}

impl Frame<'_> {
    fn point_in_o(&self, local: &Vector3<f64>) -> Vector3<f64> {
        self.pos + self.rot * local
    }

    fn point_in_frame(&self, o: &Vector3<f64>) -> Vector3<f64> {
        self.rot.tr_mul(&(o - self.pos))
    }
}

/// The friction at one point, and what the bristle update needs.
#[derive(Clone, Copy, Debug, Default)]
pub struct Friction {
    /// Friction force on b, in O [N].
    pub force_o: Vector3<f64>,
    /// The bristle's stretch in O [m] (zero for a new one).
    pub stretch_o: Vector3<f64>,
    pub stiffness: f64,
    /// `c_t` [N s/m].
    pub damping: f64,
    pub sliding: bool,
}

/// The friction at `point` (normal `n` from a to b, normal force `fn_`, penetration
/// `depth`, tangential velocity of b relative to a `v_t`), with the pair's bristles; `used`
/// marks the bristles already matched in this evaluation.
#[allow(clippy::too_many_arguments)]
pub fn friction(
    law: &Law,
    reduced_mass: f64,
    bristles: &Bristles,
    used: &mut [bool; MAX_POINTS],
    (a, b): (Frame, Frame),
    point: &Vector3<f64>,
    n: &Vector3<f64>,
    depth: f64,
    fn_: f64,
    v_t: &Vector3<f64>,
) -> Friction {
    let mut nearest = None;
    let mut best = MATCH_M * MATCH_M;
    for (i, br) in bristles.b[..bristles.n].iter().enumerate() {
        let d2 = (a.point_in_o(&br.a_local) - point).norm_squared();
        if !used[i] && d2 <= best {
            best = d2;
            nearest = Some(i);
        }
    }
    let (stretch, was_sliding) = match nearest {
        Some(i) => {
            used[i] = true;
            let br = &bristles.b[i];
            let d = b.point_in_o(&br.b_local) - a.point_in_o(&br.a_local);
            (d - n * n.dot(&d), br.sliding)
        }
        None => (Vector3::zeros(), false),
    };
    let k_t = law.normal_stiffness(depth);
    let c_t = 2.0 * (k_t * reduced_mass).sqrt();
    let trial = -stretch * k_t - v_t * c_t;
    let mu = if was_sliding {
        law.friction_dynamic
    } else {
        law.friction_static
    };
    let cap = mu * fn_;
    let size = trial.norm();
    let sliding = size > cap;
    Friction {
        force_o: if sliding { trial * (cap / size) } else { trial },
        stretch_o: stretch,
        stiffness: k_t,
        damping: c_t,
        sliding,
    }
}

impl Bristles {
    pub fn clear(&mut self) {
        self.n = 0;
    }

    /// The bristles after a step: one per point `(point, friction, normal force)` of the
    /// pair's last evaluation, at that point, a sliding one shortened to `mu_d N / k_t`.
    pub fn update<'a>(
        &mut self,
        law: &Law,
        (a, b): (Frame, Frame),
        points: impl Iterator<Item = (&'a Vector3<f64>, &'a Friction, f64)>,
    ) {
        self.n = 0;
        for (p, f, fn_) in points.take(MAX_POINTS) {
            let stretch = if f.sliding && f.stiffness > 0.0 {
                let size = f.force_o.norm();
                if size > 0.0 {
                    -f.force_o * (law.friction_dynamic * fn_ / (f.stiffness * size))
                } else {
                    Vector3::zeros()
                }
            } else {
                f.stretch_o
            };
            self.b[self.n] = Bristle {
                a_local: a.point_in_frame(p),
                b_local: b.point_in_frame(&(p + stretch)),
                sliding: f.sliding,
            };
            self.n += 1;
        }
    }
}
