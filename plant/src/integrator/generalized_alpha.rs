//! The servicer by implicit generalized-alpha, the target and the orbit by RK4 beside it.
//!
//! Generalized-alpha (Chung and Hulbert 1993), in the form of Arnold and Bruls (2007) for
//! multibody systems: the equations of motion hold at the step's end,
//! `a1 = a(x1)` (forward dynamics), and a pseudo-acceleration `A` carries the step:
//!
//! ```text
//! (1 - alpha_m) A1 + alpha_m A0 = (1 - alpha_f) a1 + alpha_f a0
//! u1 = u0 + h (1 - gamma) A0 + h gamma A1
//! q1 = q0 + h u0 + h^2 (1/2 - beta) A0 + h^2 beta A1   (the base attitude: q0 exp(dtheta / 2))
//! ```
//!
//! With contact the target joins the implicit system (its angular velocity in T and CoM
//! velocity in O after the servicer's `u`), and the orbit alone goes by RK4: contact is
//! as stiff as the beam, and a target stepped apart from the servicer would see the
//! contact force of the step's start only.
//!
//! It is second order and unconditionally stable; a mode far above `1/h` is multiplied by
//! `rho_infinity` each step, a slow one (`omega h << 1`) is damped only to third order
//! in `omega h`. `rho_infinity = 1` is the trapezoidal rule (no numerical damping).
//!
//! `A1` is found by Newton iterations with the Jacobian frozen at the step's start and
//! reduced to its stiff, linear part: the elastic springs `K` and dampers `D` (plus the
//! robot joints' limit springs and brakes engaged at the start). Multiplied by the mass
//! matrix `M0` the iteration matrix is `W = (1 - alpha_m) M0 + (1 - alpha_f) (h^2 beta K +
//! h gamma D)`, symmetric positive definite and factored once per step; an iteration costs
//! one forward-dynamics evaluation and two triangular solves. The iterations converge by
//! about 1e-3 each (the neglected Jacobian is that of the slow motion, times `h`); two or
//! three per step reach the round-off floor of the stiff springs, about 1e-11 of `u`.
//! While points touch, their stiffness and damping `J^T K J`, `J^T D J` at the iterate
//! join `W`, which is then factored in every iteration (a Newton step on the contact: it
//! stiffens and vanishes within the step).
//!
//! What contact gives the servicer (impulse and angular impulse, kept in the state) is
//! integrated like the velocities, with a pseudo-force carried as `A` is: it is the
//! target's momentum change to the iterations' tolerance.

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use spacehil_multibody as mb;

use crate::dynamics::Dynamics;
use crate::state::{perturb, Deriv, Part, PlantState};

use super::contact_stiffness::{self, add_contact_stiffness, TargetPose};
use super::rk4;
use super::Integrator;

/// Iterations after which a step is accepted even if not converged (counted).
pub const MAX_ITERATIONS: usize = 12;
/// Convergence: the update's velocity change `h gamma |dA|_inf <= TOLERANCE * max(1,
/// |u|_inf)`. The iterations contract by about 1e-3, so the error left is near 1e-11 of
/// `u`, the round-off floor of the stiff springs.
pub const TOLERANCE: f64 = 1e-8;

/// The method's coefficients for a spectral radius `rho_infinity`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    pub alpha_m: f64,
    pub alpha_f: f64,
    pub gamma: f64,
    pub beta: f64,
}

impl Coefficients {
    /// Chung and Hulbert's optimal choice for `rho_infinity` in [0, 1].
    pub fn new(rho_infinity: f64) -> Self {
        let r = rho_infinity;
        let alpha_m = (2.0 * r - 1.0) / (r + 1.0);
        let alpha_f = r / (r + 1.0);
        let gamma = 0.5 + alpha_f - alpha_m;
        Self {
            alpha_m,
            alpha_f,
            gamma,
            beta: 0.25 * (gamma + 0.5) * (gamma + 0.5),
        }
    }
}

/// Spectral radius when the scenario gives none.
pub const DEFAULT_RHO_INFINITY: f64 = 0.8;

/// Preallocated matrices and vectors of one step, the pseudo-acceleration carried from
/// step to step, and iteration statistics.
#[derive(Clone, Debug)]
pub struct Workspace {
    pub c: Coefficients,
    /// The servicer's coordinates (`6 + n`); the target's six follow them when
    /// `with_target`.
    pub n_servicer: usize,
    pub with_target: bool,
    /// The pseudo-acceleration `A` at the step's start (valid when `started`).
    pub acc_pseudo: DVector<f64>,
    /// The pseudo-acceleration being solved for.
    pub acc_pseudo_next: DVector<f64>,
    pub started: bool,
    /// `M0` at the step's start.
    pub m0: DMatrix<f64>,
    /// `W`, factored in place into its lower Cholesky factor.
    pub w: DMatrix<f64>,
    /// `W` without contact, before factoring (with the target only).
    pub w_rigid: DMatrix<f64>,
    /// `a(x0)`, and `a` at the iterate.
    pub a0: DVector<f64>,
    pub a1: DVector<f64>,
    /// The contact pseudo-force on the servicer at the step's start and end: force and
    /// torque about the base CoM, in O (with the target only).
    pub force_pseudo: [Vector3<f64>; 2],
    pub force_pseudo_next: [Vector3<f64>; 2],
    /// The residual of the `A` equation.
    pub r: DVector<f64>,
    /// `-M0 r`, then the update of `A`.
    pub rhs: DVector<f64>,
    pub steps: u64,
    pub iterations: u64,
    pub unconverged: u64,
}

/// Iteration counts of the generalized-alpha steps so far.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    pub steps: u64,
    /// Forward-dynamics evaluations inside the Newton loops.
    pub iterations: u64,
    /// Steps that reached [`MAX_ITERATIONS`] without converging.
    pub unconverged: u64,
}

impl Workspace {
    /// For `n_servicer` coordinates of the servicer, and the target's six `with_target`.
    pub fn new(n_servicer: usize, with_target: bool, rho_infinity: f64) -> Self {
        let n_dof = n_servicer + if with_target { 6 } else { 0 };
        let n_rigid = if with_target { n_dof } else { 0 };
        Self {
            c: Coefficients::new(rho_infinity),
            n_servicer,
            with_target,
            acc_pseudo: DVector::zeros(n_dof),
            acc_pseudo_next: DVector::zeros(n_dof),
            started: false,
            m0: DMatrix::zeros(n_dof, n_dof),
            w: DMatrix::zeros(n_dof, n_dof),
            w_rigid: DMatrix::zeros(n_rigid, n_rigid),
            a0: DVector::zeros(n_dof),
            a1: DVector::zeros(n_dof),
            force_pseudo: [Vector3::zeros(); 2],
            force_pseudo_next: [Vector3::zeros(); 2],
            r: DVector::zeros(n_dof),
            rhs: DVector::zeros(n_dof),
            steps: 0,
            iterations: 0,
            unconverged: 0,
        }
    }

    pub fn stats(&self) -> Stats {
        Stats {
            steps: self.steps,
            iterations: self.iterations,
            unconverged: self.unconverged,
        }
    }
}

/// Cholesky factorisation in place: the lower triangle of `a` becomes `L` (`a = L L^T`).
/// Returns false if `a` is not positive definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `L L^T x = b` in place (`b` becomes `x`), with `L` from [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// Generalized-alpha for the servicer (and the target, with contact), RK4 for the rest:
/// its workspace, a scratch state and the stage derivatives.
pub(crate) struct GeneralizedAlpha {
    ws: Workspace,
    jacobians: contact_stiffness::Buffers,
    tmp: PlantState,
    k: [Deriv; 4],
}

impl GeneralizedAlpha {
    /// With `contact`, the target is in the implicit system.
    pub(crate) fn new(state: &PlantState, rho_infinity: f64, contact: bool) -> Self {
        let n_servicer = state.u.as_vector().len();
        Self {
            ws: Workspace::new(n_servicer, contact, rho_infinity),
            jacobians: contact_stiffness::Buffers::new(n_servicer),
            tmp: state.clone(),
            k: rk4::stages(state),
        }
    }
}

impl Integrator for GeneralizedAlpha {
    fn step(&mut self, dy: &mut Dynamics, s: &mut PlantState, t0_ns: i64, h_ns: u64) {
        let (tmp, k, ws) = (&mut self.tmp, &mut self.k, &mut self.ws);
        // What does not depend on the servicer goes first, so that the servicer's end
        // state sees the orbit at t1: the target and the orbit, or the orbit alone.
        if ws.with_target {
            rk4::stages_into(s, tmp, k, t0_ns, h_ns, Part::Orbit, |x, _, k| {
                dy.orbit_derivative(x, k)
            });
        } else {
            rk4::stages_into(s, tmp, k, t0_ns, h_ns, Part::World, |x, _, k| {
                dy.world_derivative(x, k)
            });
        }
        implicit_step(dy, s, tmp, k, ws, &mut self.jacobians, t0_ns, h_ns);
        std::mem::swap(s, tmp);
    }

    fn restart(&mut self) {
        self.ws.started = false;
    }

    fn stats(&self) -> Stats {
        self.ws.stats()
    }
}

/// The implicit generalized-alpha step from `s` into `out` of the servicer (and the
/// target, `with_target`), whose other parts are already at the step's end.
#[allow(clippy::too_many_arguments)]
fn implicit_step(
    dy: &mut Dynamics,
    s: &PlantState,
    tmp: &mut PlantState,
    k: &mut [Deriv; 4],
    ws: &mut Workspace,
    jacobians: &mut contact_stiffness::Buffers,
    t0: i64,
    h_ns: u64,
) {
    let h = h_ns as f64 * 1e-9;
    let t1 = t0 + h_ns as i64;
    let c = ws.c;
    // Start of the step: a0 (with the command now held), M0 and the factored W.
    derivative(dy, s, t0, &mut k[0], ws.with_target, &mut ws.a0);
    if !ws.started {
        ws.acc_pseudo.copy_from(&ws.a0);
        ws.force_pseudo = [k[0].contact_impulse, k[0].contact_angular_impulse];
        ws.started = true;
    }
    mass_matrix(dy, s, ws);
    ws.w.copy_from(&ws.m0);
    ws.w.scale_mut(1.0 - c.alpha_m);
    let (kq, kd) = (
        (1.0 - c.alpha_f) * h * h * c.beta,
        (1.0 - c.alpha_f) * h * c.gamma,
    );
    for e in &dy.elastic {
        let i = 6 + e.joint.0;
        ws.w[(i, i)] += kq * e.stiffness + kd * e.damping;
    }
    // Limit springs and brakes engaged at the start are stiff too: a robot joint next
    // to a light beam segment has a small effective inertia.
    for (i, &j) in dy.iface.iter().enumerate() {
        let (q, qd, l) = (s.qm[j], s.u.joints()[j], &dy.limits[i]);
        let d = &mut ws.w[(6 + j, 6 + j)];
        if dy.position_limits && (q > l.upper || q < l.lower) {
            *d += kq * dy.limit_k + kd * dy.limit_c;
        }
        if dy.velocity_limits && qd.abs() > l.velocity {
            *d += kd * dy.brake_c;
        }
    }
    if ws.with_target {
        ws.w_rigid.copy_from(&ws.w);
    }
    factor(&mut ws.w);
    let mut with_contact = false;

    ws.acc_pseudo_next.copy_from(&ws.acc_pseudo);
    ws.steps += 1;
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        alpha_state(tmp, s, ws, h);
        derivative(dy, tmp, t1, &mut k[1], ws.with_target, &mut ws.a1);
        ws.iterations += 1;
        // r = (1 - am) A1 + am A0 - (1 - af) a1 - af a0;  W dA = -M0 r.
        ws.r.copy_from(&ws.acc_pseudo_next);
        ws.r.scale_mut(1.0 - c.alpha_m);
        ws.r.axpy(c.alpha_m, &ws.acc_pseudo, 1.0);
        ws.r.axpy(-(1.0 - c.alpha_f), &ws.a1, 1.0);
        ws.r.axpy(-c.alpha_f, &ws.a0, 1.0);
        ws.rhs.gemv(-1.0, &ws.m0, &ws.r, 0.0);
        with_contact = contact_newton_matrix(dy, tmp, ws, jacobians, (kq, kd), with_contact);
        cholesky_solve_in_place(&ws.w, &mut ws.rhs);
        ws.acc_pseudo_next.axpy(1.0, &ws.rhs, 1.0);
        let mut scale = tmp.u.as_vector().amax().max(1.0);
        if ws.with_target {
            scale = scale
                .max(tmp.target_omega.amax())
                .max(tmp.target_velocity.amax());
        }
        if h * c.gamma * ws.rhs.amax() <= TOLERANCE * scale {
            converged = true;
            break;
        }
    }
    if !converged {
        ws.unconverged += 1;
    }
    alpha_state(tmp, s, ws, h);
    ws.acc_pseudo.copy_from(&ws.acc_pseudo_next);
    if ws.with_target {
        contact_impulse(tmp, s, &k[0], &k[1], ws, h);
    }
}

/// With points touching at the iterate `x` (or just after they stopped: `with_contact`),
/// `W` again from `W` without contact plus theirs, factored; returns whether any touch.
fn contact_newton_matrix(
    dy: &Dynamics,
    x: &PlantState,
    ws: &mut Workspace,
    jacobians: &mut contact_stiffness::Buffers,
    weights: (f64, f64),
    with_contact: bool,
) -> bool {
    let touching = match &dy.contact {
        Some(contact) if ws.with_target && dy.contact_near => contact.points(),
        _ => &[],
    };
    if touching.is_empty() && !with_contact {
        return false;
    }
    ws.w.copy_from(&ws.w_rigid);
    let target = TargetPose {
        rot: UnitQuaternion::new_unchecked(x.target_quat)
            .to_rotation_matrix()
            .into_inner(),
        position: x.target_position,
    };
    add_contact_stiffness(
        &mut ws.w, touching, &dy.model, &dy.data, &target, weights, jacobians,
    );
    factor(&mut ws.w);
    !touching.is_empty()
}

/// `a(x)` into `a` (the servicer's `u_dot`, then, `with_target`, the target's `omega_dot`
/// and `v_dot`), with `k` the whole derivative.
fn derivative(
    dy: &mut Dynamics,
    x: &PlantState,
    t_ns: i64,
    k: &mut Deriv,
    with_target: bool,
    a: &mut DVector<f64>,
) {
    dy.servicer_derivative(x, t_ns, k);
    let n = k.u.len();
    a.rows_mut(0, n).copy_from(&k.u);
    if with_target {
        dy.world_derivative(x, k);
        a.fixed_rows_mut::<3>(n).copy_from(&k.target_omega);
        a.fixed_rows_mut::<3>(n + 3).copy_from(&k.target_velocity);
    }
}

/// `M0`: the servicer's mass matrix at `s`, then the target's inertia (in T) and mass.
fn mass_matrix(dy: &mut Dynamics, s: &PlantState, ws: &mut Workspace) {
    dy.set_configuration(s);
    let h = mb::crba(&dy.model, &mut dy.data, &dy.cfg);
    let n = ws.n_servicer;
    if !ws.with_target {
        ws.m0.copy_from(h);
        return;
    }
    ws.m0.fill(0.0);
    ws.m0.view_mut((0, 0), (n, n)).copy_from(h);
    ws.m0
        .fixed_view_mut::<3, 3>(n, n)
        .copy_from(&dy.target_inertia);
    for i in 0..3 {
        ws.m0[(n + 3 + i, n + 3 + i)] = dy.target_mass;
    }
}

/// Factors `W` in place.
fn factor(w: &mut DMatrix<f64>) {
    if !cholesky_in_place(w) {
        // Only a state gone non-finite gets here: carry NaN on, and the plant's
        // finiteness check ends the run with a clear error.
        w.fill(f64::NAN);
    }
}

/// What contact gave the servicer over the step, from its pseudo-force `P`:
/// `(1 - am) P1 + am P0 = (1 - af) F1 + af F0`, `I1 = I0 + h ((1 - gamma) P0 + gamma P1)`,
/// with `F` the derivatives' contact impulse rates at the step's start (`k0`) and end.
fn contact_impulse(
    out: &mut PlantState,
    s: &PlantState,
    k0: &Deriv,
    k1: &Deriv,
    ws: &mut Workspace,
    h: f64,
) {
    let c = ws.c;
    let rates = [
        (k0.contact_impulse, k1.contact_impulse),
        (k0.contact_angular_impulse, k1.contact_angular_impulse),
    ];
    for (i, (f0, f1)) in rates.into_iter().enumerate() {
        ws.force_pseudo_next[i] = ((1.0 - c.alpha_f) * f1 + c.alpha_f * f0
            - c.alpha_m * ws.force_pseudo[i])
            / (1.0 - c.alpha_m);
    }
    let step =
        |i: usize| (ws.force_pseudo[i] * (1.0 - c.gamma) + ws.force_pseudo_next[i] * c.gamma) * h;
    out.contact_impulse = s.contact_impulse + step(0);
    out.contact_angular_impulse = s.contact_angular_impulse + step(1);
    ws.force_pseudo = ws.force_pseudo_next;
}

/// The state at the step's end from the pseudo-accelerations at the start (`A0`) and the
/// end (`A1`, being solved for): velocities and positions by the generalized-alpha update,
/// the attitudes by the rotation vector in the body's frame; the servicer's, and with the
/// target the target's.
fn alpha_state(out: &mut PlantState, s: &PlantState, ws: &Workspace, h: f64) {
    let (a0, a1, c) = (&ws.acc_pseudo, &ws.acc_pseudo_next, &ws.c);
    let (wu0, wu1) = (h * (1.0 - c.gamma), h * c.gamma);
    let (wq0, wq1) = (h * h * (0.5 - c.beta), h * h * c.beta);
    let u0 = s.u.as_slice();
    let u1 = out.u.as_mut_slice();
    for i in 0..u0.len() {
        u1[i] = u0[i] + wu0 * a0[i] + wu1 * a1[i];
    }
    let n = s.qm.len();
    for i in 0..n {
        out.qm[i] = s.qm[i] + h * u0[6 + i] + wq0 * a0[6 + i] + wq1 * a1[6 + i];
    }
    let v3_at = |v: &DVector<f64>, at: usize| Vector3::new(v[at], v[at + 1], v[at + 2]);
    out.r0 = s.r0 + s.u.base_linear() * h + v3_at(a0, 3) * wq0 + v3_at(a1, 3) * wq1;
    let dtheta_b = s.u.base_angular() * h + v3_at(a0, 0) * wq0 + v3_at(a1, 0) * wq1;
    out.base_quat = perturb(&s.base_quat, &dtheta_b);
    if ws.with_target {
        let (w, v) = (6 + n, 9 + n);
        out.target_omega = s.target_omega + v3_at(a0, w) * wu0 + v3_at(a1, w) * wu1;
        out.target_velocity = s.target_velocity + v3_at(a0, v) * wu0 + v3_at(a1, v) * wu1;
        out.target_position =
            s.target_position + s.target_velocity * h + v3_at(a0, v) * wq0 + v3_at(a1, v) * wq1;
        let dtheta_t = s.target_omega * h + v3_at(a0, w) * wq0 + v3_at(a1, w) * wq1;
        out.target_quat = perturb(&s.target_quat, &dtheta_t);
    }
}
