//! The flight software of a scenario: its own robot model (optionally mis-scaled), its
//! gains from the `[gnc]` bandwidths, its limits and its capture task; errors name the
//! scenario's file, line and key.

use super::*;
use crate::GncError;

fn gains(bandwidth_hz: f64, zeta: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * bandwidth_hz;
    (w * w, 2.0 * zeta * w)
}

impl Gnc {
    /// The GNC for a scenario: its own model (`[gnc] robot`, scaled by `mass_scale` and
    /// `inertia_scale`), gains, limits and the capture task.
    pub fn new(s: &Scenario) -> Result<Gnc, GncError> {
        let g = &s.spec.gnc;
        let path = match &g.robot {
            Some(r) => s.path.parent().unwrap_or(std::path::Path::new(".")).join(r),
            None => s.robot_path.clone(),
        };
        let model = mb::Model::from_urdf_file(&path)?;
        let mut model = model.scaled(g.mass_scale, g.inertia_scale);
        let n = model.n_joints();
        use Seg::Key as K;
        for (name, &a) in &s.spec.servicer.armature {
            let id = model.joint_id(name).ok_or_else(|| {
                let why = format!(
                    "no joint of that name in the GNC's robot {}",
                    path.display()
                );
                s.error_at(&[K("servicer"), K("armature"), K(name)], why)
            })?;
            model = model.with_armature(id, a);
        }
        if n > MAX_JOINTS {
            let at = [K("gnc"), K("robot")];
            let why = format!(
                "the GNC's robot has {n} joints; the interface carries at most {MAX_JOINTS}"
            );
            return Err(s.error_at(&at, why).into());
        }
        let named = s.spec.servicer.end_effector.as_deref();
        let ee = model.end_effector(named).ok_or_else(|| {
            let why = format!(
                "no link \"{}\" in the GNC's robot {}",
                named.unwrap_or_default(),
                path.display()
            );
            s.error_at(&[K("servicer"), K("end_effector")], why)
        })?;
        let mut joint_target = [None; MAX_JOINTS];
        for (name, v) in &g.joint_target {
            let id = model.joint_id(name).ok_or_else(|| {
                let names: Vec<&str> = model.joint_names().collect();
                let why = format!(
                    "no joint of that name; the GNC's robot has {}",
                    names.join(", ")
                );
                let at = [K("gnc"), K("joint_target"), K(name)];
                s.error_at(&at, why)
            })?;
            let si = if model.joint(id).joint_type == mb::JointType::Prismatic {
                *v
            } else {
                v.to_radians()
            };
            joint_target[id.0] = Some(si);
        }
        let t = &s.spec.target;
        let filter = TargetFilter::new(
            Matrix3::from_diagonal(&Vector3::from(t.principal_inertia_kg_m2())),
            g.target_attitude_noise_rad,
            g.target_rate_process_noise,
        );
        let mut effort_max = [f64::INFINITY; MAX_JOINTS];
        for (i, j) in model.joints().iter().enumerate() {
            effort_max[i] = s
                .spec
                .actuators
                .joint_effort_limit(&j.name, j.limits.effort);
        }
        let nd = model.n_dof();
        let sp = &s.spec.success;
        let grasp = match &g.grasp {
            Some(spec) => Some(Grasp::new(s, spec, &model)?),
            None => None,
        };
        Ok(Gnc {
            last_good: bytemuck::Zeroable::zeroed(),
            replaced_values: 0,
            data: mb::Data::new(&model),
            cfg: mb::Configuration::neutral(&model),
            u: mb::GenVelocity::zeros(&model),
            udot: mb::GenAcceleration::zeros(&model),
            zero: mb::GenAcceleration::zeros(&model),
            jac: DMatrix::zeros(6, nd),
            jm: DMatrix::zeros(6, n),
            jpinv: DMatrix::zeros(n, 6),
            null: DMatrix::zeros(n, n),
            qdd: DVector::zeros(n),
            posture: DVector::zeros(n),
            h: DMatrix::zeros(nd, nd),
            bias: DVector::zeros(nd),
            nav: Nav::new(filter),
            ee,
            base_mode: g.base,
            task: g.task,
            task_gains: gains(g.task_bandwidth_hz, g.damping_ratio),
            base_gains: gains(g.base_bandwidth_hz, 1.0),
            null_gains: gains(g.null_bandwidth_hz, 1.0),
            joint_gains: gains(g.joint_bandwidth_hz, g.damping_ratio),
            dls: g.dls_damping,
            max_pos: g.max_position_error_m,
            max_att: g.max_attitude_error_deg.to_radians(),
            joint_target,
            capture: CaptureTask::new(&t.capture),
            effort_max,
            base_force_max: s.spec.actuators.base_force_max_n.unwrap_or(f64::INFINITY),
            base_torque_max: s.spec.actuators.base_torque_max_nm.unwrap_or(f64::INFINITY),
            period_s: s.spec.run.control_period_ns as f64 * 1e-9,
            hold: None,
            settle: SettleTracker::new(sp.position_m, sp.attitude_deg.to_radians()),
            grasp,
            saturations: 0,
            tracking_since: None,
            ramp_s: g.approach_ramp_s,
            p_des_start: None,
            run_id: String::new(),
            telemetry: Telemetry {
                header: Header::new(Kind::Telemetry, "", n, 0, 0),
                ee_error_axial_m: 0.0,
                ee_error_normal_m: 0.0,
                ee_error_attitude_rad: 0.0,
                settle_time_s: -1.0,
                within_tolerance: 0,
                phase: GncPhase::Unknown as u32,
                target_q_t_to_o: [0.0, 0.0, 0.0, 1.0],
                target_rate_t: [0.0; 3],
                ee_desired_position_o: [0.0; 3],
                ee_desired_q_to_o: [0.0, 0.0, 0.0, 1.0],
            },
            model,
        })
    }
}
