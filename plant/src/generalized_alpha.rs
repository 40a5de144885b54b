//! Workspace and coefficients of the servicer's generalized-alpha step.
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

use nalgebra::{DMatrix, DVector};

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
    /// The pseudo-acceleration `A` at the step's start (valid when `started`).
    pub acc_pseudo: DVector<f64>,
    /// The pseudo-acceleration being solved for.
    pub acc_pseudo_next: DVector<f64>,
    pub started: bool,
    /// `M0` at the step's start.
    pub m0: DMatrix<f64>,
    /// `W`, factored in place into its lower Cholesky factor.
    pub w: DMatrix<f64>,
    /// `a(x0)`.
    pub a0: DVector<f64>,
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
    pub fn new(n_dof: usize, rho_infinity: f64) -> Self {
        Self {
            c: Coefficients::new(rho_infinity),
            acc_pseudo: DVector::zeros(n_dof),
            acc_pseudo_next: DVector::zeros(n_dof),
            started: false,
            m0: DMatrix::zeros(n_dof, n_dof),
            w: DMatrix::zeros(n_dof, n_dof),
            a0: DVector::zeros(n_dof),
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
