//! Classic fourth-order Runge-Kutta on the state, through the one weighted sum of
//! [`crate::state::axpy`] (as MuJoCo's `mj_RungeKutta` on its flat state).

use crate::dynamics::Dynamics;
use crate::state::{axpy, Deriv, Part, PlantState};

use super::Integrator;

/// RK4 on the whole state; quaternions renormalised after each step.
pub(crate) struct Rk4 {
    tmp: PlantState,
    k: [Deriv; 4],
}

impl Rk4 {
    pub(crate) fn new(state: &PlantState) -> Self {
        Self {
            tmp: state.clone(),
            k: stages(state),
        }
    }
}

impl Integrator for Rk4 {
    fn step(&mut self, dy: &mut Dynamics, s: &mut PlantState, t0_ns: i64, h_ns: u64) {
        stages_into(
            s,
            &mut self.tmp,
            &mut self.k,
            t0_ns,
            h_ns,
            Part::Whole,
            |x, t, k| dy.derivative(x, t, k),
        );
        std::mem::swap(s, &mut self.tmp);
    }
}

/// Four stage derivatives shaped like `state`.
pub(crate) fn stages(state: &PlantState) -> [Deriv; 4] {
    let n = state.qm.len();
    [
        Deriv::zeros(n),
        Deriv::zeros(n),
        Deriv::zeros(n),
        Deriv::zeros(n),
    ]
}

/// One RK4 step of `part` of `s` into `out` (the rest of `out` is left as it was), with
/// the derivative `f(x, t_ns, k)`; the quaternions of `part` are renormalised.
pub(crate) fn stages_into(
    s: &PlantState,
    out: &mut PlantState,
    k: &mut [Deriv; 4],
    t0_ns: i64,
    h_ns: u64,
    part: Part,
    mut f: impl FnMut(&PlantState, i64, &mut Deriv),
) {
    let h = h_ns as f64 * 1e-9;
    let half = t0_ns + (h_ns / 2) as i64;
    let t1 = t0_ns + h_ns as i64;
    f(s, t0_ns, &mut k[0]);
    axpy(out, Some(s), &k[0], h / 2.0, part);
    f(out, half, &mut k[1]);
    axpy(out, Some(s), &k[1], h / 2.0, part);
    f(out, half, &mut k[2]);
    axpy(out, Some(s), &k[2], h, part);
    f(out, t1, &mut k[3]);
    axpy(out, Some(s), &k[0], h / 6.0, part);
    axpy(out, None, &k[1], h / 3.0, part);
    axpy(out, None, &k[2], h / 3.0, part);
    axpy(out, None, &k[3], h / 6.0, part);
    if part == Part::Whole {
        out.base_quat = out.base_quat.normalize();
    }
    if part != Part::Orbit {
        out.target_quat = out.target_quat.normalize();
    }
}
