//! Kinetic energy, linear and angular momentum, system CoM (need kinematics and velocities).

use nalgebra::Vector3;

use crate::data::Data;
use crate::kinematics::{forward_kinematics, update_inertias, velocities};
use crate::model::Model;
use crate::spatial::Force;
use crate::state::{Configuration, GenVelocity};

/// Energy and momentum of the whole system at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SystemMomentum {
    /// Kinetic energy [J].
    pub kinetic_energy: f64,
    /// Total linear momentum P in I [kg m/s].
    pub linear: Vector3<f64>,
    /// Total angular momentum L about the inertial origin, in I [kg m^2/s].
    pub angular_about_origin: Vector3<f64>,
    /// System CoM in I [m].
    pub com: Vector3<f64>,
}

/// Kinetic energy, momentum and CoM at state `(q, u)`.
pub fn system_momentum(
    model: &Model,
    data: &mut Data,
    q: &Configuration,
    u: &GenVelocity,
) -> SystemMomentum {
    forward_kinematics(model, data, q);
    update_inertias(model, data);
    velocities(model, data, u);
    let mut ke = 0.0;
    let mut h = Force::ZERO;
    let mut first = Vector3::zeros();
    for b in &data.bodies {
        let p = b.inertia.mul_motion(&b.v);
        ke += 0.5 * b.v.dot(&p);
        h += p;
        first += b.inertia.h;
    }
    // The rotors' spin energy; their angular momentum is not modelled (as in Pinocchio and
    // MuJoCo, armature adds inertia to the joint coordinate only: no gyroscopic coupling).
    for (body, &rate) in model.bodies[1..].iter().zip(u.joints()) {
        ke += 0.5 * body.armature * rate * rate;
    }
    SystemMomentum {
        kinetic_energy: ke,
        linear: h.lin,
        angular_about_origin: h.ang + data.r0.cross(&h.lin),
        com: data.r0 + first / model.total_mass,
    }
}
