//! The checks made once at build: the step against the stiff parts (limit springs,
//! elastic modes under RK4) and the mass matrix.

use nalgebra::UnitQuaternion;
use spacehil_config::{Scenario, Seg};
use spacehil_multibody as mb;

use crate::state::PlantState;
use crate::PlantError;

/// Refuses RK4 for flexible links it cannot integrate at this `dt`: the stiffest elastic
/// mode (the robot's joints held) must keep `omega dt` below 2.5 (RK4 is stable to 2.83).
pub(crate) fn rk4_elastic(
    scenario: &Scenario,
    model: &mb::Model,
    elastic: &[mb::ElasticJoint],
    data: &mut mb::Data,
    state: &PlantState,
) -> Result<(), PlantError> {
    use Seg::Key as K;
    if elastic.is_empty() {
        return Ok(());
    }
    let q = configuration_of(state);
    let (_, reduced) = mb::elastic_modes(model, data, &q, elastic)
        .ok_or_else(|| not_positive_definite(scenario))?;
    let omega_max = reduced.symmetric_eigenvalues().max().sqrt();
    let dt = scenario.spec.run.dt_ns as f64 * 1e-9;
    if omega_max * dt > 2.5 {
        return Err(scenario
            .error_at(
                &[K("run"), K("integrator")],
                format!(
                    "rk4 cannot carry the flexible links at this dt: their stiffest mode is \
                     {omega_max:.4e} rad/s (omega dt = {:.1}; RK4 needs < 2.8); expected \
                     integrator = \"generalized_alpha\" or run.dt_ns <= {}",
                    omega_max * dt,
                    (2.5 / omega_max * 1e9).floor()
                ),
            )
            .into());
    }
    Ok(())
}

/// The error for a mass matrix that is not positive definite at the initial state: the
/// numbers of the robot or of the initial state are beyond what f64 resolves.
pub(crate) fn not_positive_definite(scenario: &Scenario) -> PlantError {
    PlantError::Scenario(scenario.error_at(
        &[Seg::Key("servicer")],
        format!(
            "the robot's mass matrix ({}) is not positive definite at the initial state: its \
             masses, inertias or link offsets, or the initial joint angles, are out of any \
             physical range",
            scenario.robot_path.display()
        ),
    ))
}

/// Refuses limit springs and dampers that explicit RK4 cannot integrate at this `dt`:
/// `sqrt(k / I) dt` and `c dt / I` must stay below 1 for the smallest effective joint
/// inertia `I = 1 / (H^-1)_ii` of the robot's joints at the initial configuration (elastic
/// joints held).
pub(crate) fn limit_stiffness(
    scenario: &Scenario,
    model: &mb::Model,
    iface: &[usize],
    data: &mut mb::Data,
    state: &PlantState,
) -> Result<(), PlantError> {
    use Seg::Key as K;
    let l = &scenario.spec.limits;
    if model.n_joints() == 0 || !(l.joint_position || l.joint_velocity) {
        return Ok(());
    }
    let q = configuration_of(state);
    // With the elastic joints held (they are far stiffer than any limit spring).
    let h = mb::crba(model, data, &q);
    let rows: Vec<usize> = (0..6).chain(iface.iter().map(|&j| 6 + j)).collect();
    let h_robot = nalgebra::DMatrix::from_fn(rows.len(), rows.len(), |r, c| h[(rows[r], rows[c])]);
    let h_inv = h_robot
        .cholesky()
        .ok_or_else(|| not_positive_definite(scenario))?
        .inverse();
    let i_min = (0..iface.len())
        .map(|i| 1.0 / h_inv[(6 + i, 6 + i)])
        .fold(f64::INFINITY, f64::min);
    let dt = scenario.spec.run.dt_ns as f64 * 1e-9;
    let checks = [
        (
            l.joint_position,
            "position_stiffness",
            (l.position_stiffness / i_min).sqrt() * dt,
            i_min / (dt * dt),
        ),
        (
            l.joint_position,
            "position_damping",
            l.position_damping * dt / i_min,
            i_min / dt,
        ),
        (
            l.joint_velocity,
            "velocity_damping",
            l.velocity_damping * dt / i_min,
            i_min / dt,
        ),
    ];
    for (on, key, ratio, max) in checks {
        if on && ratio > 1.0 {
            return Err(scenario
                .error_at(
                    &[K("limits"), K(key)],
                    format!(
                        "too stiff for run.dt_ns: the lightest joint (effective inertia {i_min:.3e}) \
                         would make RK4 unstable; expected at most {max:.3e}, or a smaller dt"
                    ),
                )
                .into());
        }
    }
    Ok(())
}

/// The servicer's configuration in a state (for the checks made once, at build).
fn configuration_of(state: &PlantState) -> mb::Configuration {
    mb::Configuration {
        base_com_inertial: state.r0,
        rot_base_to_inertial: UnitQuaternion::new_unchecked(state.base_quat)
            .to_rotation_matrix()
            .into_inner(),
        joint_positions: state.qm.clone(),
    }
}
