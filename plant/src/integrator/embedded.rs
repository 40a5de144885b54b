//! Embedded explicit Runge-Kutta pairs with step-size control (Hairer, Norsett and Wanner,
//! *Solving ODEs I*, II.4): the higher-order solution carried on (local extrapolation),
//! its difference to the embedded lower-order one as the error estimate, the last stage
//! (at the new state) reused as the next step's first (FSAL) while the derivative stays the
//! same function.
//!
//! - [`DORMAND_PRINCE`]: 5(4), seven stages, six per step with FSAL (Dormand and Prince
//!   1980).
//! - [`BOGACKI_SHAMPINE`]: 3(2), four stages, three per step with FSAL (Bogacki and
//!   Shampine 1989): cheaper per step, smaller steps for the same tolerance.
//!
//! Every stage reads the inputs' schedules (disturbances) at the step's midpoint: they
//! change only on edges, and steps end on edges.
//!
//! The controller is deterministic: integer nanosecond steps, the error as the largest
//! component of the estimate over its tolerance (`abs + rel max(|x0|, |x1|)` per group of
//! [`Tolerances`]), the next step `h * clamp(0.9 err^(-1/(p+1)), 0.2, 5)` for an estimate
//! of order `p` (at most `h` after a rejection), so the step sequence is a function of the
//! state and the inputs alone.

use spacehil_config::{Tolerance, ToleranceSpec};

use super::rk4::Rk4;
use super::Integrator;

use crate::dynamics::Dynamics;
use crate::state::{axpy, Deriv, Part, PlantState};

/// Most stages of a pair here.
const MAX_STAGES: usize = 7;

/// An embedded pair's Butcher tableau: `a[i]` are stage `i`'s coefficients (its last row
/// the solution's weights: the last stage is at the new state), `e` the solution's weights
/// minus the embedded ones (the estimate is `h sum e_i k_i`), `exponent` `1/(p+1)`.
pub struct Tableau {
    pub name: &'static str,
    a: &'static [&'static [f64]],
    e: &'static [f64],
    exponent: f64,
}

impl Tableau {
    fn stages(&self) -> usize {
        self.a.len()
    }
}

/// Dormand-Prince 5(4).
pub const DORMAND_PRINCE: Tableau = Tableau {
    name: "Dormand-Prince 5(4)",
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    e: &[
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ],
    exponent: 0.2,
};

/// Bogacki-Shampine 3(2).
pub const BOGACKI_SHAMPINE: Tableau = Tableau {
    name: "Bogacki-Shampine 3(2)",
    a: &[
        &[],
        &[1.0 / 2.0],
        &[0.0, 3.0 / 4.0],
        &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
    ],
    e: &[
        2.0 / 9.0 - 7.0 / 24.0,
        1.0 / 3.0 - 1.0 / 4.0,
        4.0 / 9.0 - 1.0 / 3.0,
        -1.0 / 8.0,
    ],
    exponent: 1.0 / 3.0,
};

/// Step factors: the safety factor and the bounds on one change.
const SAFETY: f64 = 0.9;
const FACTOR_MIN: f64 = 0.2;
const FACTOR_MAX: f64 = 5.0;

/// The smallest step the controller takes [ns]: a step this small is accepted whatever
/// its error (and counted in [`AdaptiveStats::forced`]).
pub const MIN_STEP_NS: u64 = 1_000;

/// The tolerances per state group.
#[derive(Clone, Copy, Debug)]
pub struct Tolerances {
    pub position: Tolerance,
    pub attitude: Tolerance,
    pub rate: Tolerance,
}

impl From<&ToleranceSpec> for Tolerances {
    fn from(t: &ToleranceSpec) -> Self {
        Self {
            position: t.position,
            attitude: t.attitude,
            rate: t.rate,
        }
    }
}

/// What the controller did over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AdaptiveStats {
    /// Accepted and rejected steps, derivative evaluations.
    pub steps: u64,
    pub rejected: u64,
    pub evaluations: u64,
    /// Steps of [`MIN_STEP_NS`] accepted beyond the tolerance.
    pub forced: u64,
    /// The smallest accepted step [ns] and its start [ns] (0 before any step).
    pub smallest_step_ns: u64,
    pub smallest_step_at_ns: i64,
    /// The largest accepted step [ns].
    pub largest_step_ns: u64,
}

/// An embedded pair and its controller, with RK4 for the fixed steps (the periods with
/// contact near); scratch states and stages allocated once.
pub(crate) struct EmbeddedRk {
    fixed: Rk4,
    tableau: &'static Tableau,
    tol: Tolerances,
    tmp: PlantState,
    out: PlantState,
    k: [Deriv; MAX_STAGES],
    /// `k[0]` is the derivative at the current state under the current inputs.
    first_stage_valid: bool,
    /// The step the controller proposes next [ns], and the largest it proposes.
    h_next_ns: u64,
    h_max_ns: u64,
    stats: AdaptiveStats,
}

impl EmbeddedRk {
    /// `tableau` for states shaped like `state`, first proposing `h0_ns`, never more than
    /// `h_max_ns`.
    pub(crate) fn new(
        tableau: &'static Tableau,
        state: &PlantState,
        tol: Tolerances,
        h0_ns: u64,
        h_max_ns: u64,
    ) -> Self {
        let n = state.qm.len();
        Self {
            fixed: Rk4::new(state),
            tableau,
            tol,
            tmp: state.clone(),
            out: state.clone(),
            k: std::array::from_fn(|_| Deriv::zeros(n)),
            first_stage_valid: false,
            h_next_ns: h0_ns.clamp(MIN_STEP_NS, h_max_ns.max(MIN_STEP_NS)),
            h_max_ns: h_max_ns.max(MIN_STEP_NS),
            stats: AdaptiveStats::default(),
        }
    }

    /// One accepted step from `t0_ns` of at most `max_ns` (to the next edge), retrying
    /// smaller steps until the error is within tolerance; returns its length [ns]. A proposal that would leave a
    /// sliver before the edge becomes two equal steps.
    fn step_within(
        &mut self,
        dy: &mut Dynamics,
        s: &mut PlantState,
        t0_ns: i64,
        max_ns: u64,
    ) -> u64 {
        loop {
            let proposed = self.h_next_ns;
            let h_ns = if max_ns <= proposed {
                max_ns
            } else if max_ns < 2 * proposed {
                max_ns.div_ceil(2)
            } else {
                proposed
            };
            let error = self.attempt(dy, s, t0_ns, h_ns);
            let factor = if error == 0.0 {
                FACTOR_MAX
            } else if error.is_nan() {
                FACTOR_MIN
            } else {
                (SAFETY * error.powf(-self.tableau.exponent)).clamp(FACTOR_MIN, FACTOR_MAX)
            };
            let accept = error <= 1.0;
            if accept || h_ns <= MIN_STEP_NS {
                if !accept {
                    self.stats.forced += 1;
                }
                let grown = (h_ns as f64 * factor) as u64;
                // A step cut short to end on an edge keeps the proposal it was cut from.
                let next = if h_ns < proposed {
                    grown.max(proposed)
                } else {
                    grown
                };
                self.h_next_ns = next.clamp(MIN_STEP_NS, self.h_max_ns);
                self.record(t0_ns, h_ns);
                let h = h_ns as f64 * 1e-9;
                let e = self.tableau.e;
                axpy(
                    &mut self.tmp,
                    Some(&self.out),
                    &self.k[0],
                    -h * e[0],
                    Part::Whole,
                );
                for (j, w) in e.iter().enumerate().skip(1).filter(|(_, w)| **w != 0.0) {
                    axpy(&mut self.tmp, None, &self.k[j], -h * w, Part::Whole);
                }
                std::mem::swap(s, &mut self.out);
                self.k.swap(0, self.tableau.stages() - 1);
                self.first_stage_valid = true;
                // A state gone NaN takes the rest of the interval at once: the run ends at
                // the tick (the plant's state is not finite).
                return if error.is_nan() { max_ns } else { h_ns };
            }
            self.stats.rejected += 1;
            let shrunk = (h_ns as f64 * factor.min(1.0)) as u64;
            self.h_next_ns = shrunk.clamp(MIN_STEP_NS, h_ns - 1);
        }
    }

    fn record(&mut self, t0_ns: i64, h_ns: u64) {
        let st = &mut self.stats;
        st.steps += 1;
        if st.smallest_step_ns == 0 || h_ns < st.smallest_step_ns {
            st.smallest_step_ns = h_ns;
            st.smallest_step_at_ns = t0_ns;
        }
        st.largest_step_ns = st.largest_step_ns.max(h_ns);
    }

    /// The stages from `s` over `h_ns`, the new state into `self.out`; the error over
    /// tolerance.
    fn attempt(&mut self, dy: &mut Dynamics, s: &PlantState, t0_ns: i64, h_ns: u64) -> f64 {
        let h = h_ns as f64 * 1e-9;
        let t_mid = t0_ns + (h_ns / 2) as i64;
        if !self.first_stage_valid {
            dy.derivative(s, t_mid, &mut self.k[0]);
            self.stats.evaluations += 1;
            self.first_stage_valid = true;
        }
        let last = self.tableau.stages() - 1;
        for i in 1..=last {
            let (done, rest) = self.k.split_at_mut(i);
            let x = if i == last {
                &mut self.out
            } else {
                &mut self.tmp
            };
            for (j, a) in self.tableau.a[i].iter().enumerate() {
                let base = if j == 0 { Some(s) } else { None };
                if j == 0 || *a != 0.0 {
                    axpy(x, base, &done[j], h * a, Part::Whole);
                }
            }
            if i == last {
                x.base_quat = x.base_quat.normalize();
                x.target_quat = x.target_quat.normalize();
            }
            dy.derivative(x, t_mid, &mut rest[0]);
            self.stats.evaluations += 1;
        }
        error_over_tolerance(&self.tol, self.tableau.e, s, &self.out, &self.k, h)
    }
}

impl Integrator for EmbeddedRk {
    /// A fixed step (contact near) by RK4; the pair's first stage is stale after it.
    fn step(&mut self, dy: &mut Dynamics, s: &mut PlantState, t0_ns: i64, h_ns: u64) {
        self.fixed.step(dy, s, t0_ns, h_ns);
        self.first_stage_valid = false;
    }

    fn adaptive_step(
        &mut self,
        dy: &mut Dynamics,
        s: &mut PlantState,
        t0_ns: i64,
        max_ns: u64,
    ) -> Option<u64> {
        Some(self.step_within(dy, s, t0_ns, max_ns))
    }

    fn is_adaptive(&self) -> bool {
        true
    }

    /// The derivative changes here (a new command, a disturbance edge, a replaced state):
    /// the last stage is no longer the next step's first.
    fn inputs_changed(&mut self) {
        self.first_stage_valid = false;
    }

    /// The embedded lower-order solution of the step last accepted, `x1 - h sum e_i k_i`
    /// (valid until the next step).
    fn embedded_solution(&self) -> Option<&PlantState> {
        Some(&self.tmp)
    }

    fn restart(&mut self) {
        self.first_stage_valid = false;
    }

    fn adaptive_stats(&self) -> Option<(&'static str, AdaptiveStats)> {
        Some((self.tableau.name, self.stats))
    }
}

/// The largest component of the error estimate `h sum e_i k_i` over its tolerance (NaN
/// when the estimate is not finite: rejected).
fn error_over_tolerance(
    tol: &Tolerances,
    weights: &[f64],
    x0: &PlantState,
    x1: &PlantState,
    k: &[Deriv; MAX_STAGES],
    h: f64,
) -> f64 {
    let mut worst = 0.0_f64;
    let mut group = |x0: &[f64], x1: &[f64], ks: [&[f64]; MAX_STAGES], t: Tolerance| {
        for i in 0..x0.len() {
            let mut e = 0.0;
            for (j, w) in weights.iter().enumerate() {
                if *w != 0.0 {
                    e += w * ks[j][i];
                }
            }
            let scale = t.abs + t.rel * x0[i].abs().max(x1[i].abs());
            let q = (h * e).abs() / scale;
            // A NaN estimate stays the worst (rejected).
            if q > worst || q.is_nan() {
                worst = q;
            }
        }
    };
    macro_rules! component {
        ($tol:expr, $($field:ident).+) => {
            group(
                x0.$($field).+.as_slice(),
                x1.$($field).+.as_slice(),
                std::array::from_fn(|j| k[j].$($field).+.as_slice()),
                $tol,
            )
        };
    }
    component!(tol.position, r0);
    component!(tol.position, qm);
    component!(tol.position, target_position);
    component!(tol.attitude, base_quat.coords);
    component!(tol.attitude, target_quat.coords);
    component!(tol.rate, target_omega);
    component!(tol.rate, target_velocity);
    group(
        x0.u.as_vector().as_slice(),
        x1.u.as_vector().as_slice(),
        std::array::from_fn(|j| k[j].u.as_slice()),
        tol.rate,
    );
    let orbit = |f: fn(&crate::orbit::OrbitState) -> f64| {
        let ks: [f64; MAX_STAGES] = std::array::from_fn(|j| f(&k[j].orbit));
        ([f(&x0.orbit)], [f(&x1.orbit)], ks)
    };
    for (f, t) in [
        (
            (|o| o.r) as fn(&crate::orbit::OrbitState) -> f64,
            tol.position,
        ),
        (|o| o.theta, tol.attitude),
        (|o| o.r_dot, tol.rate),
        (|o| o.theta_dot, tol.rate),
    ] {
        let (a, b, ks) = orbit(f);
        group(
            &a,
            &b,
            std::array::from_fn(|j| std::slice::from_ref(&ks[j])),
            t,
        );
    }
    worst
}
