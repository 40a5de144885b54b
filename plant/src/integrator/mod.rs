//! The integrators: each advances the whole state one step under the held command, behind
//! [`Integrator`]; the scenario's `run.integrator` picks one ([`for_scenario`]).
//!
//! - [`embedded`]: Dormand-Prince 5(4) (the default for a rigid robot) or Bogacki-Shampine
//!   3(2) with step-size control on the whole state; their periods with contact near take
//!   RK4's fixed steps.
//! - [`rk4`]: classic RK4 on the whole state at the fixed step.
//! - [`generalized_alpha`]: the target and the orbit by RK4, the servicer by implicit
//!   generalized-alpha (the default with flexible links: the beam modes reach kHz, which
//!   explicit RK4 could carry only with a step ~20x smaller for the whole run, and a
//!   trapezoidal rule would keep forever, since it damps nothing above 1/dt, so the
//!   unresolved modes would ring into the joint sensors). With contact the target joins
//!   the implicit system, with the contact's stiffness ([`contact_stiffness`]).
//!
//! Each owns its scratch states and stage derivatives, allocated once at build.

mod contact_stiffness;
pub mod embedded;
pub mod generalized_alpha;
pub mod rk4;

pub use generalized_alpha::Stats;

use spacehil_config::Integrator as Method;

use crate::dynamics::Dynamics;
use crate::state::PlantState;

/// One fixed step of the plant's state.
pub(crate) trait Integrator: Send {
    /// Advances `s` from `t0_ns` by `h_ns` under the command held in `dy`.
    fn step(&mut self, dy: &mut Dynamics, s: &mut PlantState, t0_ns: i64, h_ns: u64);

    /// Forgets what the integrator carries from step to step (the state was replaced).
    fn restart(&mut self) {}

    /// Iteration counts so far (zero for an explicit method).
    fn stats(&self) -> Stats {
        Stats::default()
    }
}

/// The fixed-step integrator of `method` for a plant whose state looks like `state`, with
/// the generalized-alpha spectral radius `rho_infinity`, and `contact` or not (RK4 for
/// Dormand-Prince's fixed steps).
pub(crate) fn for_scenario(
    method: Method,
    state: &PlantState,
    rho_infinity: f64,
    contact: bool,
) -> Box<dyn Integrator> {
    match method {
        Method::Rk4 | Method::DormandPrince | Method::BogackiShampine => {
            Box::new(rk4::Rk4::new(state))
        }
        Method::GeneralizedAlpha => Box::new(generalized_alpha::GeneralizedAlpha::new(
            state,
            rho_infinity,
            contact,
        )),
    }
}
