//! The preallocated workspace of the algorithms. Allocated once by [`Data::new`]; no
//! algorithm allocates afterwards.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::model::Model;
use crate::spatial::{Force, Inertia, Inertia6, Motion};
use crate::state::{GenAcceleration, GenForce};

/// Per-body quantities, all in inertial axes, referenced to the base CoM `o = r0`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct BodyData {
    /// Body frame orientation (body -> I).
    pub rot: Matrix3<f64>,
    /// Body frame origin relative to `r0` [m].
    pub pos_rel: Vector3<f64>,
    /// Joint motion subspace (one column) at `o`.
    pub s: Motion,
    /// Twist at `o`.
    pub v: Motion,
    /// Velocity-product acceleration `v x (s qdot)`.
    pub c: Motion,
    /// Rigid-body inertia at `o`.
    pub inertia: Inertia,
    /// Articulated (ABA) or composite (CRBA) inertia.
    pub ia: Inertia6,
    /// Articulated bias force, or the body force in RNEA.
    pub pa: Force,
    /// `U = IA s`.
    pub u: Force,
    /// `1 / (s^T IA s)`.
    pub d_inv: f64,
    /// `tau - s^T pA`.
    pub u_scalar: f64,
    /// Spatial acceleration at `o`.
    pub a: Motion,
}

/// Workspace and results. Results of the last call: `h` (crba), `c` (cim),
/// `udot` (aba), `tau` (rnea, bias_forces).
#[derive(Clone, Debug)]
pub struct Data {
    pub(crate) r0: Vector3<f64>,
    pub(crate) rot0: Matrix3<f64>,
    pub(crate) bodies: Vec<BodyData>,
    /// Composite inertias for CRBA / CIM.
    pub(crate) composite: Vec<Inertia>,
    /// Per-body sums of SPART's per-link K blocks for CIM: (K11, K21).
    pub(crate) cim_k: Vec<(Matrix3<f64>, Matrix3<f64>)>,
    /// Generalized inertia matrix H (6+n square).
    pub h: DMatrix<f64>,
    /// Convective inertia matrix C (SPART CIM).
    pub c: DMatrix<f64>,
    /// Forward dynamics result.
    pub udot: GenAcceleration,
    /// Inverse dynamics result.
    pub tau: GenForce,
}

impl Data {
    pub fn new(model: &Model) -> Self {
        let nb = model.n_bodies();
        let nd = model.n_dof();
        Self {
            r0: Vector3::zeros(),
            rot0: Matrix3::identity(),
            bodies: vec![BodyData::default(); nb],
            composite: vec![Inertia::ZERO; nb],
            cim_k: vec![(Matrix3::zeros(), Matrix3::zeros()); nb],
            h: DMatrix::zeros(nd, nd),
            c: DMatrix::zeros(nd, nd),
            udot: GenAcceleration::zeros(model),
            tau: GenForce::zeros(model),
        }
    }
}
