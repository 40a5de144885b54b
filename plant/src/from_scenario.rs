//! The plant of a scenario, built as a sequence of named steps: the robot loaded, names
//! resolved (errors point at the scenario key), the step checked against the stiff parts
//! ([`crate::checks`]), the initial state set, the dynamics, integrator and sensors made.

use mb::rpy_deg;
use nalgebra::{DVector, Matrix3, Vector3};
use spacehil_config::{Integrator as Method, Scenario, Seg, WrenchFrame};
use spacehil_interface::{Measurement, Truth, MAX_FAULTS, MAX_JOINTS};
use spacehil_mission::{CaptureTask, PoseError};
use spacehil_multibody as mb;

use crate::checks;
use crate::contact::Contact;
use crate::dynamics::{Disturbance, Dynamics, JointLimit};
use crate::error_estimate::ErrorEstimate;
use crate::integrator::{self, generalized_alpha::DEFAULT_RHO_INFINITY};
use crate::model::PlantModel;
use crate::orbit::OrbitState;
use crate::sensors::Suite;
use crate::state::PlantState;
use crate::{Plant, PlantError};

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
    let mut robot = mb::Model::from_urdf_file(&scenario.robot_path)?;
    let (mut model, elastic, flex_links) = if spec.flex.is_empty() {
        (robot.clone(), Vec::new(), Vec::new())
    } else {
        let fm = crate::flex::build(scenario, &robot)?;
        (fm.model, fm.elastic, fm.links)
    };
    for (name, &a) in &spec.servicer.armature {
        let (Some(r), Some(j)) = (robot.joint_id(name), model.joint_id(name)) else {
            let names: Vec<&str> = robot.joint_names().collect();
            let why = format!(
                "no joint of that name; the robot's joints are {}",
                names.join(", ")
            );
            return Err(scenario
                .error_at(&[K("servicer"), K("armature"), K(name)], why)
                .into());
        };
        robot = robot.with_armature(r, a);
        model = model.with_armature(j, a);
    }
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

/// The integration method (the scenario's, else Dormand-Prince for a rigid robot and
/// generalized-alpha with flexible links), checked against the step.
fn method(
    scenario: &Scenario,
    m: &Models,
    data: &mut mb::Data,
    state: &PlantState,
) -> Result<Method, PlantError> {
    let integrator = scenario
        .spec
        .run
        .integrator
        .unwrap_or(if m.elastic.is_empty() {
            Method::DormandPrince
        } else {
            Method::GeneralizedAlpha
        });
    if integrator == Method::Rk4 {
        checks::rk4_elastic(scenario, &m.model, &m.elastic, data, state)?;
    }
    let adaptive = matches!(integrator, Method::DormandPrince | Method::BogackiShampine);
    if scenario.spec.run.error_reference && !adaptive {
        return Err(scenario
            .error_at(
                &[Seg::Key("run"), Seg::Key("error_reference")],
                format!(
                    "needs an adaptive integrator (the reference is a run at a tenth of its \
                     tolerance); this scenario's is {}: expected integrator = \
                     \"dormand_prince\" or \"bogacki_shampine\"",
                    integrator.name()
                ),
            )
            .into());
    }
    if adaptive && !m.elastic.is_empty() {
        return Err(scenario
            .error_at(
                &[Seg::Key("run"), Seg::Key("integrator")],
                "the adaptive integrators are for rigid robots: the flexible links' modes (kHz) would hold \
                 its step near their period for the whole run; expected integrator = \
                 \"generalized_alpha\" (their default) or \"rk4\""
                    .to_string(),
            )
            .into());
    }
    Ok(integrator)
}

/// The reference of `run.error_reference`: the scenario at a tenth of its tolerance.
fn reference_plant(scenario: &Scenario) -> Result<Plant, PlantError> {
    let mut s = scenario.clone();
    let t = &mut s.spec.run.tolerance;
    for g in [&mut t.position, &mut t.attitude, &mut t.rate] {
        g.abs *= 0.1;
        g.rel *= 0.1;
    }
    s.spec.run.error_reference = false;
    Plant::new(&s)
}

/// The target's inertia (principal axes) and its inverse, if f64 can hold it.
fn target_inertia(scenario: &Scenario) -> Result<(Matrix3<f64>, Matrix3<f64>), PlantError> {
    use Seg::Key as K;
    let principal = scenario.spec.target.principal_inertia_kg_m2();
    let inertia = Matrix3::from_diagonal(&Vector3::from(principal));
    let inverse = inertia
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
        })?;
    Ok((inertia, inverse))
}

/// The robot's link index of each link of `model`: the robot's link of the same name, or
/// for a beam segment (not in the robot) that of its nearest ancestor in the robot, the
/// flexible link itself.
fn robot_link_of(model: &mb::Model, robot: &mb::Model) -> Vec<u32> {
    (0..model.links().len())
        .map(|i| {
            let mut at = Some(mb::LinkId(i));
            while let Some(l) = at {
                let link = model.link(l);
                if let Some(r) = robot.link_id(&link.name) {
                    return r.0 as u32;
                }
                at = link.parent;
            }
            0
        })
        .collect()
}

/// The end-effector link (the scenario's, else the robot's last link).
fn end_effector(scenario: &Scenario, model: &mb::Model) -> Result<mb::LinkId, PlantError> {
    let named = scenario.spec.servicer.end_effector.as_deref();
    model.end_effector(named).ok_or_else(|| {
        PlantError::from(scenario.error_at(
            &[Seg::Key("servicer"), Seg::Key("end_effector")],
            format!("no link \"{}\" in the robot", named.unwrap_or_default()),
        ))
    })
}

/// The derivative's model, workspace and parameters, with the command held at zero.
fn dynamics(
    scenario: &Scenario,
    m: Models,
    data: mb::Data,
    state: &PlantState,
) -> Result<(Dynamics, mb::Model), PlantError> {
    let spec = &scenario.spec;
    let limits = joint_limits(scenario, &m.robot)?;
    let disturbances = disturbances(scenario, &m.model)?;
    let contact = Contact::new(scenario, &m.model)?;
    let (target_inertia, target_inertia_inv) = target_inertia(scenario)?;
    let Models {
        robot,
        model,
        elastic,
        flex_links,
        iface,
    } = m;
    let o = &spec.orbit;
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
    Ok((dy, robot))
}

impl Plant {
    /// Builds the plant from a validated scenario: loads the robot, resolves joints and
    /// links by name (errors point at the scenario key), checks the step against the
    /// stiff parts, sets the initial state and publishes its tick 0.
    pub fn new(scenario: &Scenario) -> Result<Plant, PlantError> {
        let spec = &scenario.spec;
        let models = load_models(scenario)?;
        let state = initial_state(scenario, &models)?;
        let ee_link = end_effector(scenario, &models.model)?;
        let mut data = mb::Data::new(&models.model);
        checks::limit_stiffness(scenario, &models.model, &models.iface, &mut data, &state)?;
        let method = method(scenario, &models, &mut data, &state)?;
        let (dy, robot) = dynamics(scenario, models, data, &state)?;
        let n = robot.n_joints();
        let rho_infinity = spec.run.rho_infinity.unwrap_or(DEFAULT_RHO_INFINITY);
        let act = &spec.actuators;
        let plant_model = PlantModel {
            method,
            dt_ns: spec.run.dt_ns,
            steps_per_control: scenario.steps_per_control(),
            base_force_max: act.base_force_max_n.unwrap_or(f64::INFINITY),
            base_torque_max: act.base_torque_max_nm.unwrap_or(f64::INFINITY),
            ee_link,
            task: CaptureTask::new(&spec.target.capture),
            robot_link_of: robot_link_of(&dy.model, &robot),
            robot,
        };
        let mut plant = Plant {
            integrator: integrator::for_scenario(
                method,
                scenario,
                &state,
                rho_infinity,
                dy.contact.is_some(),
            ),
            error_estimate: matches!(method, Method::DormandPrince | Method::BogackiShampine)
                .then(|| ErrorEstimate::new(&state)),
            fixed_periods: 0,
            reference: None,
            reference_error: Default::default(),
            plant_model,
            state,
            sensors: Suite::new(scenario, n)?,
            faults_active: 0,
            fault_schedule: crate::faults::FaultSchedule::new(
                &spec.faults,
                spec.run.control_period_ns,
            ),
            actuator_faults: crate::faults::actuator_faults(scenario, n)?,
            t_ns: 0,
            tick: 0,
            in_position_limit: vec![false; n],
            in_velocity_limit: vec![false; n],
            events: Vec::with_capacity(4 * MAX_JOINTS + 8 + MAX_FAULTS),
            limit_count: 0,
            truth: Truth::empty(n),
            measurement: Measurement::empty(n),
            run_id: [0; 32],
            contact_near: false,
            ee_error: PoseError::default(),
            contact_ticks_cut: 0,
            dy,
        };
        if spec.run.error_reference {
            plant.reference = Some(Box::new(reference_plant(scenario)?));
        }
        plant.sample_sensors();
        plant.observe_contact(0, 0.0, true);
        if plant.integrator.is_adaptive() {
            plant.rescan_contact();
        }
        plant.publish();
        Ok(plant)
    }
}
