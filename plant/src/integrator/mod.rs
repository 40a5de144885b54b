//! The integrators: each advances the whole state one step under the held command, behind
//! [`Integrator`]; the scenario's `run.integrator` picks one ([`for_scenario`]).
//!
//! - [`embedded`]: Dormand-Prince 5(4) (the default for a rigid robot) or Bogacki-Shampine
//!   3(2) with step-size control on the whole state ([`Integrator::adaptive_step`]); their
//!   periods with contact near take RK4's fixed steps ([`Integrator::step`]).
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

pub use embedded::AdaptiveStats;
pub use generalized_alpha::Stats;

use spacehil_config::{Integrator as Method, Scenario};

use crate::dynamics::Dynamics;
use crate::state::PlantState;

/// How the plant's state advances. Every integrator takes fixed steps ([`Integrator::step`]);
/// one with step-size control (an embedded pair) also takes steps of its own length
/// ([`Integrator::adaptive_step`]), which the plant uses for the periods without contact
/// near.
pub(crate) trait Integrator: Send {
    /// Advances `s` from `t0_ns` by `h_ns` under the command held in `dy`.
    fn step(&mut self, dy: &mut Dynamics, s: &mut PlantState, t0_ns: i64, h_ns: u64);

    /// With step-size control: one accepted step from `t0_ns` of at most `max_ns`; returns
    /// its length [ns]. None: a fixed-step method (the plant takes [`Integrator::step`]s).
    fn adaptive_step(
        &mut self,
        _dy: &mut Dynamics,
        _s: &mut PlantState,
        _t0_ns: i64,
        _max_ns: u64,
    ) -> Option<u64> {
        None
    }

    /// Whether it controls its own step size (then [`Integrator::adaptive_step`] is Some).
    fn is_adaptive(&self) -> bool {
        false
    }

    /// The held inputs change now (a new command, a disturbance edge): what was derived
    /// under the old ones is stale.
    fn inputs_changed(&mut self) {}

    /// The lower-order solution of the last adaptive step (what its error estimate
    /// measured), for the end-effector's error estimate.
    fn embedded_solution(&self) -> Option<&PlantState> {
        None
    }

    /// Forgets what the integrator carries from step to step (the state was replaced).
    fn restart(&mut self) {}

    /// Iteration counts so far (zero for an explicit method).
    fn stats(&self) -> Stats {
        Stats::default()
    }

    /// With step-size control: its name, for people, and what the controller did so far.
    fn adaptive_stats(&self) -> Option<(&'static str, AdaptiveStats)> {
        None
    }
}

/// The integrator of `method` for `scenario`'s plant, whose state looks like `state`, with
/// the generalized-alpha spectral radius `rho_infinity`, and `contact` or not.
pub(crate) fn for_scenario(
    method: Method,
    scenario: &Scenario,
    state: &PlantState,
    rho_infinity: f64,
    contact: bool,
) -> Box<dyn Integrator> {
    let run = &scenario.spec.run;
    let embedded = |tableau| {
        let tol = embedded::Tolerances::from(&run.tolerance);
        embedded::EmbeddedRk::new(tableau, state, tol, run.dt_ns, run.control_period_ns)
    };
    match method {
        Method::Rk4 => Box::new(rk4::Rk4::new(state)),
        Method::DormandPrince => Box::new(embedded(&embedded::DORMAND_PRINCE)),
        Method::BogackiShampine => Box::new(embedded(&embedded::BOGACKI_SHAMPINE)),
        Method::GeneralizedAlpha => Box::new(generalized_alpha::GeneralizedAlpha::new(
            state,
            rho_infinity,
            contact,
        )),
    }
}
