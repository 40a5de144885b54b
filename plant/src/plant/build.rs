//! The plant of a scenario: the robot loaded, names resolved (errors point at the
//! scenario key), stiffness checked against the step, the initial state set.

use super::*;

/// The robot as the interface sees it, and the model integrated (with the elastic joints
/// of flexible links).
struct Models {
    robot: mb::Model,
    model: mb::Model,
    elastic: Vec<mb::ElasticJoint>,
    flex_links: Vec<mb::FlexLink>,
    /// The model's joint index of each robot joint.
    iface: Vec<usize>,
}

fn load_models(scenario: &Scenario) -> Result<Models, PlantError> {
    use Seg::Key as K;
    let spec = &scenario.spec;
    let robot = mb::Model::from_urdf_file(&scenario.robot_path)?;
    let (model, elastic, flex_links) = if spec.flex.is_empty() {
        (robot.clone(), Vec::new(), Vec::new())
    } else {
        let fm = crate::flex::build(scenario, &robot)?;
        (fm.model, fm.elastic, fm.links)
    };
    let iface: Vec<usize> = robot
        .joint_names()
        .map(|name| model.joint_id(name).expect("robot joints are kept").0)
        .collect();
    let n = robot.n_joints();
    if n > MAX_JOINTS {
        return Err(scenario
            .error_at(
                &[K("run"), K("robot")],
                format!("the robot has {n} joints; the interface carries at most {MAX_JOINTS}"),
            )
            .into());
    }
    Ok(Models {
        robot,
        model,
        elastic,
        flex_links,
        iface,
    })
}

/// The initial state: joints by name, the reference orbit from its elements, the servicer
/// and the target in O (= LVLH at t = 0).
fn initial_state(scenario: &Scenario, m: &Models) -> Result<PlantState, PlantError> {
    use Seg::Key as K;
    let (spec, robot, model, iface) = (&scenario.spec, &m.robot, &m.model, &m.iface);
    let joint = |table: &str, name: &str| -> Result<mb::JointId, PlantError> {
        robot.joint_id(name).ok_or_else(|| {
            let names: Vec<&str> = robot.joint_names().collect();
            scenario
                .error_at(
                    &[K("servicer"), K(table), K(name)],
                    format!(
                        "no joint of that name; the robot's joints are {}",
                        names.join(", ")
                    ),
                )
                .into()
        })
    };
    let to_si = |id: mb::JointId, v: f64| {
        if robot.joint(id).joint_type == mb::JointType::Prismatic {
            v
        } else {
            v.to_radians()
        }
    };
    let nm = model.n_joints();
    let mut qm = DVector::zeros(nm);
    for (name, v) in &spec.servicer.joint_positions {
        let id = joint("joint_positions", name)?;
        qm[iface[id.0]] = to_si(id, *v);
    }
    let mut um = DVector::zeros(nm);
    for (name, v) in &spec.servicer.joint_rates {
        let id = joint("joint_rates", name)?;
        um[iface[id.0]] = to_si(id, *v);
    }
    let o = &spec.orbit;
    let orbit = OrbitState::from_elements(
        o.mu_m3_s2,
        o.body_radius_m + o.perigee_altitude_m,
        o.eccentricity,
        o.true_anomaly_deg.to_radians(),
    );
    // O = LVLH at t = 0: positions carry over; LVLH-relative velocity gains w x rho.
    let omega_lvlh = Vector3::new(0.0, 0.0, orbit.theta_dot);
    let sv = &spec.servicer;
    let r0 = Vector3::from(sv.position_lvlh_m);
    let v0 = Vector3::from(sv.velocity_lvlh_m_s) + omega_lvlh.cross(&r0);
    let base_rot = rpy_deg(&sv.attitude_lvlh_rpy_deg);
    let base_quat = mb::quaternion_of(&base_rot).into_inner();
    let mut u = mb::GenVelocity::zeros(model);
    u.set_base_angular(&Vector3::from(sv.angular_velocity_body_deg_s).map(f64::to_radians));
    u.set_base_linear(&v0);
    u.joints_mut().copy_from_slice(um.as_slice());
    let t = &spec.target;
    Ok(PlantState {
        base_quat,
        r0,
        qm,
        u,
        target_quat: mb::quaternion_of(&rpy_deg(&t.attitude_lvlh_rpy_deg)).into_inner(),
        target_omega: Vector3::from(t.angular_velocity_body_deg_s).map(f64::to_radians),
        target_position: Vector3::zeros(),
        target_velocity: Vector3::zeros(),
        contact_impulse: Vector3::zeros(),
        contact_angular_impulse: Vector3::zeros(),
        orbit,
    })
}

/// Each robot joint's effort limit (the scenario's, else the URDF's) and range.
fn joint_limits(scenario: &Scenario, robot: &mb::Model) -> Result<Vec<JointLimit>, PlantError> {
    use Seg::Key as K;
    let act = &scenario.spec.actuators;
    let mut limits = Vec::with_capacity(robot.n_joints());
    for j in robot.joints() {
        limits.push(JointLimit {
            effort: act.joint_effort_limit(&j.name, j.limits.effort),
            lower: j.limits.lower,
            upper: j.limits.upper,
            velocity: j.limits.velocity,
        });
    }
    for name in act.joint_effort_max_by_joint.keys() {
        if robot.joint_id(name).is_none() {
            return Err(scenario
                .error_at(
                    &[K("actuators"), K("joint_effort_max_by_joint"), K(name)],
                    "no joint of that name",
                )
                .into());
        }
    }
    Ok(limits)
}

/// The scenario's disturbances, their links resolved.
fn disturbances(scenario: &Scenario, model: &mb::Model) -> Result<Vec<Disturbance>, PlantError> {
    use Seg::Key as K;
    let mut disturbances = Vec::new();
    for (i, d) in scenario.spec.disturbances.iter().enumerate() {
        let link = model.link_id(&d.link).ok_or_else(|| {
            let names: Vec<&str> = model.links().iter().map(|l| l.name.as_str()).collect();
            PlantError::from(scenario.error_at(
                &[K("disturbances"), Seg::Index(i), K("link")],
                format!(
                    "no link \"{}\"; the robot's links are {}",
                    d.link,
                    names.join(", ")
                ),
            ))
        })?;
        disturbances.push(Disturbance {
            link,
            body_frame: d.frame == WrenchFrame::Body,
            force: Vector3::from(d.force_n),
            torque: Vector3::from(d.torque_nm),
            start_ns: (d.start_s * 1e9).round() as i64,
            end_ns: d
                .end_s
                .map(|e| (e * 1e9).round() as i64)
                .unwrap_or(i64::MAX),
        });
    }
    Ok(disturbances)
}

/// Every sensor, each with its own random stream (named after it).
fn sensors(scenario: &Scenario, n: usize) -> Sensors {
    let seed = scenario.spec.run.seed;
    let cp = scenario.spec.run.control_period_ns;
    let ss = &scenario.spec.sensors;
    Sensors {
        joint_encoders: Channel::new(&ss.joint_encoders, n, cp, stream(seed, "joint_encoders")),
        joint_rates: Channel::new(&ss.joint_rates, n, cp, stream(seed, "joint_rates")),
        star_tracker: Channel::new(&ss.star_tracker, 3, cp, stream(seed, "star_tracker")),
        gyro: Channel::new(&ss.gyro, 3, cp, stream(seed, "gyro")),
        base_position: Channel::new(&ss.base_position, 3, cp, stream(seed, "base_position")),
        base_velocity: Channel::new(&ss.base_velocity, 3, cp, stream(seed, "base_velocity")),
        target_position: Channel::new(&ss.target_position, 3, cp, stream(seed, "target_position")),
        target_attitude: Channel::new(&ss.target_attitude, 3, cp, stream(seed, "target_attitude")),
    }
}

/// The servicer's integrator (the scenario's, else RK4 for a rigid robot and
/// generalized-alpha with flexible links), checked against the step.
fn integrator(
    scenario: &Scenario,
    m: &Models,
    data: &mut mb::Data,
    state: &PlantState,
) -> Result<Integrator, PlantError> {
    let integrator = scenario
        .spec
        .run
        .integrator
        .unwrap_or(if m.elastic.is_empty() {
            Integrator::Rk4
        } else {
            Integrator::GeneralizedAlpha
        });
    if integrator == Integrator::Rk4 {
        check_rk4_elastic(scenario, &m.model, &m.elastic, data, state)?;
    }
    Ok(integrator)
}

/// Contact needs RK4 (generalized-alpha does not carry it yet).
fn check_contact_integrator(
    scenario: &Scenario,
    integrator: Integrator,
    contact: bool,
) -> Result<(), PlantError> {
    use Seg::Key as K;
    if contact && integrator == Integrator::GeneralizedAlpha {
        return Err(scenario
            .error_at(
                &[K("run"), K("integrator")],
                "is generalized_alpha, which does not carry contact yet; expected rk4 \
                 (the default for a rigid robot) with [contact]",
            )
            .into());
    }
    Ok(())
}

/// The target's inverse inertia, if f64 can hold it.
fn inverse_inertia(
    scenario: &Scenario,
    inertia: &Matrix3<f64>,
    principal: [f64; 3],
) -> Result<Matrix3<f64>, PlantError> {
    use Seg::Key as K;
    inertia
        .try_inverse()
        .filter(|i| i.iter().all(|x| x.is_finite()))
        .ok_or_else(|| {
            PlantError::Scenario(scenario.error_at(
                &[K("target"), K("mass_kg")],
                format!(
                    "the target's inertia {:?} kg m^2 cannot be inverted: its mass, radius \
                     and length are too small for f64",
                    principal
                ),
            ))
        })
}

impl Plant {
    /// Builds the plant from a validated scenario: loads the robot, resolves joints and
    /// links by name (errors point at the scenario key), sets the initial state.
    pub fn new(scenario: &Scenario) -> Result<Plant, PlantError> {
        use Seg::Key as K;
        let spec = &scenario.spec;
        let m = load_models(scenario)?;
        let state = initial_state(scenario, &m)?;
        let (n, nm) = (m.robot.n_joints(), m.model.n_joints());
        let limits = joint_limits(scenario, &m.robot)?;
        let disturbances = disturbances(scenario, &m.model)?;
        let named = spec.servicer.end_effector.as_deref();
        let ee_link = m.model.end_effector(named).ok_or_else(|| {
            PlantError::from(scenario.error_at(
                &[K("servicer"), K("end_effector")],
                format!("no link \"{}\" in the robot", named.unwrap_or_default()),
            ))
        })?;
        let sensors = sensors(scenario, n);
        let mut data = mb::Data::new(&m.model);
        check_limit_stiffness(scenario, &m.model, &m.iface, &mut data, &state)?;
        let integrator = integrator(scenario, &m, &mut data, &state)?;
        let contact = Contact::new(scenario, &m.model)?;
        check_contact_integrator(scenario, integrator, contact.is_some())?;
        let principal = spec.target.principal_inertia_kg_m2();
        let target_inertia = Matrix3::from_diagonal(&Vector3::from(principal));
        let target_inertia_inv = inverse_inertia(scenario, &target_inertia, principal)?;
        let Models {
            robot,
            model,
            elastic,
            flex_links,
            iface,
        } = m;
        let (o, act) = (&spec.orbit, &spec.actuators);
        let dy = Dynamics {
            cfg: mb::Configuration::neutral(&model),
            tau: mb::GenForce::zeros(&model),
            ext: vec![mb::LinkWrench::default(); model.links().len()],
            mu: o.mu_m3_s2,
            theta0: state.orbit.theta,
            orbit_dynamics: o.dynamics,
            target_mass: spec.target.mass_kg,
            target_inertia,
            target_inertia_inv,
            contact,
            contact_near: false,
            target_contact_force_o: Vector3::zeros(),
            target_contact_torque_o: Vector3::zeros(),
            limits,
            position_limits: spec.limits.joint_position,
            velocity_limits: spec.limits.joint_velocity,
            limit_k: spec.limits.position_stiffness,
            limit_c: spec.limits.position_damping,
            brake_c: spec.limits.velocity_damping,
            disturbances,
            iface,
            elastic,
            flex_links,
            held_effort: [0.0; MAX_JOINTS],
            held_force_b: Vector3::zeros(),
            held_torque_b: Vector3::zeros(),
            data,
            model,
        };
        let mut plant = Plant {
            robot,
            integrator,
            alpha: Workspace::new(
                6 + nm,
                spec.run.rho_infinity.unwrap_or(ga::DEFAULT_RHO_INFINITY),
            ),
            tmp: state.clone(),
            k: [
                Deriv::zeros(nm),
                Deriv::zeros(nm),
                Deriv::zeros(nm),
                Deriv::zeros(nm),
            ],
            state,
            dt_ns: spec.run.dt_ns,
            steps_per_control: scenario.steps_per_control(),
            base_force_max: act.base_force_max_n.unwrap_or(f64::INFINITY),
            base_torque_max: act.base_torque_max_nm.unwrap_or(f64::INFINITY),
            ee_link,
            sensors,
            step: 0,
            tick: 0,
            in_position_limit: vec![false; n],
            in_velocity_limit: vec![false; n],
            events: Vec::with_capacity(4 * MAX_JOINTS + 8),
            event_count: 0,
            truth: Truth::empty(n),
            measurement: Measurement::empty(n),
            run_id: [0; 32],
            task: CaptureTask::new(&spec.target.capture),
            contact_near: false,
            ee_error: PoseError::default(),
            dy,
        };
        plant.sample_sensors();
        plant.observe_contact(0, 0.0, true);
        plant.publish();
        Ok(plant)
    }
}

/// Refuses RK4 for flexible links it cannot integrate at this `dt`: the stiffest elastic
/// mode (the robot's joints held) must keep `omega dt` below 2.5 (RK4 is stable to 2.83).
pub(super) fn check_rk4_elastic(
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
pub(super) fn not_positive_definite(scenario: &Scenario) -> PlantError {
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
pub(super) fn check_limit_stiffness(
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
