//! Every dynamic quantity at one state, computed at once: what `spacehil dynamics` prints
//! and the Python API's `dynamics` returns (a convenience for design work, not for the
//! step, which calls the algorithms it needs).

use nalgebra::DMatrix;

use crate::{
    aba, bias_forces, cim, crba, rnea, system_momentum, Configuration, Data, GenAcceleration,
    GenForce, GenVelocity, Model, SystemMomentum,
};

/// The dynamics of one state; generalized coordinates ordered `[omega_B; r0_dot_I; qm_dot]`.
#[derive(Clone, Debug)]
pub struct Quantities {
    /// Generalized inertia matrix H(q).
    pub h: DMatrix<f64>,
    /// Coriolis and centrifugal matrix C(q, u) (H_dot - 2 C is skew).
    pub c: DMatrix<f64>,
    /// C(q, u) u, from the Newton-Euler recursion.
    pub c_u: Vec<f64>,
    /// Forward dynamics: u_dot for the generalized forces `tau`.
    pub udot_fd: Vec<f64>,
    /// Inverse dynamics: the generalized forces for `udot`.
    pub tau_id: Vec<f64>,
    pub momentum: SystemMomentum,
}

/// H, C, C u, forward and inverse dynamics and the system momentum at `(q, u)`.
pub fn quantities(
    m: &Model,
    d: &mut Data,
    q: &Configuration,
    u: &GenVelocity,
    tau: &GenForce,
    udot: &GenAcceleration,
) -> Quantities {
    let h = crba(m, d, q).clone();
    let c = cim(m, d, q, u).clone();
    let zero = GenAcceleration::zeros(m);
    let c_u = bias_forces(m, d, q, u, &zero).as_slice().to_vec();
    let udot_fd = aba(m, d, q, u, tau, None).as_slice().to_vec();
    let tau_id = rnea(m, d, q, u, udot, None).as_slice().to_vec();
    let momentum = system_momentum(m, d, q, u);
    Quantities {
        h,
        c,
        c_u,
        udot_fd,
        tau_id,
        momentum,
    }
}
