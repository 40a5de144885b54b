//! The flight software: navigation -> guidance (motion synchronization) -> computed-torque
//! control, one cycle per measurement, no heap allocation per cycle.
//!
//! Guidance: the desired end-effector frame is the capture frame composed with the standoff
//! (which closes in after `approach.start_s`, if given), moving rigidly with the estimated
//! target: its CoM position and velocity from the relative position fixes, its attitude and
//! rate from the attitude filter (twist `omega x p`, acceleration from Euler's equations
//! with the target's nominal inertia). Control: a task-space PD on the
//! end-effector error (clipped, which bounds the approach speed) plus the desired
//! acceleration gives the task acceleration; damped least squares maps it to joint
//! accelerations, with a posture task in the null space. A flying base holds its initial
//! attitude and follows the capture point's translation (so the arm's reach stays what it
//! was when tracking began); a free-floating base is left free (generalized Jacobian). The
//! computed torque is `tau = H u_dot_ref + C u` on the flight software's own model.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};
use spacehil_config::{BaseMode, Scenario, Seg, TaskMode};
use spacehil_interface::{
    check::replace_non_finite, name_str, Command, GncPhase, Header, Hello, Kind, Measurement,
    Telemetry, MAX_JOINTS,
};
use spacehil_interface::{Controller, Refusal};
use spacehil_multibody as mb;

use crate::grasp::{CycleState, Grasp, Phase};
use crate::nav::{Nav, TargetFilter};

mod from_scenario;
use spacehil_mission::{CaptureTask, PoseError, SettleTracker};

fn clip(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        v
    }
}

/// Rotation vector of `r` (axis * angle).
fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    mb::quaternion_of(r).scaled_axis()
}

fn xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

/// The GNC.
pub struct Gnc {
    model: mb::Model,
    data: mb::Data,
    cfg: mb::Configuration,
    u: mb::GenVelocity,
    udot: mb::GenAcceleration,
    zero: mb::GenAcceleration,
    jac: DMatrix<f64>,
    jm: DMatrix<f64>,
    jpinv: DMatrix<f64>,
    null: DMatrix<f64>,
    qdd: DVector<f64>,
    posture: DVector<f64>,
    h: DMatrix<f64>,
    bias: DVector<f64>,
    nav: Nav,
    ee: mb::LinkId,
    base_mode: BaseMode,
    task: TaskMode,
    /// (kp, kd) of the task, base, null space and joint laws.
    task_gains: (f64, f64),
    base_gains: (f64, f64),
    null_gains: (f64, f64),
    joint_gains: (f64, f64),
    dls: f64,
    max_pos: f64,
    max_att: f64,
    joint_target: [Option<f64>; MAX_JOINTS],
    capture: CaptureTask,
    effort_max: [f64; MAX_JOINTS],
    base_force_max: f64,
    base_torque_max: f64,
    period_s: f64,
    /// Initial base pose and joint positions (held / posture).
    hold: Option<(Vector3<f64>, Matrix3<f64>, [f64; MAX_JOINTS])>,
    settle: SettleTracker,
    /// The capture phase (`[gnc.grasp]`).
    grasp: Option<Grasp>,
    saturations: u64,
    tracking_since: Option<f64>,
    ramp_s: f64,
    p_des_start: Option<Vector3<f64>>,
    run_id: String,
    /// The last measurement with every value finite: what a non-finite value is replaced
    /// by (sensor data validation).
    last_good: Measurement,
    /// Values replaced so far.
    pub replaced_values: u64,
    pub telemetry: Telemetry,
}

/// The model's kinematics at the estimated state, for one cycle.
struct Kinematics {
    /// Base attitude B -> O.
    base_rot: Matrix3<f64>,
    /// The base pose and joints held (the first cycle's).
    r0_hold: Vector3<f64>,
    rot_hold: Matrix3<f64>,
    q_rest: [f64; MAX_JOINTS],
    /// End-effector pose and twist in O, and its bias acceleration (`J_dot u`).
    r_ee: Matrix3<f64>,
    p_ee: Vector3<f64>,
    tw: mb::spatial::Motion,
    jdot_u: mb::spatial::Motion,
}

/// The desired end-effector motion in O, from the estimated target.
struct Guidance {
    target_q: UnitQuaternion<f64>,
    target_w: Vector3<f64>,
    /// The target's angular rate and acceleration in O.
    w_o: Vector3<f64>,
    a_o: Vector3<f64>,
    r_des: Matrix3<f64>,
    p_des: Vector3<f64>,
    v_des: Vector3<f64>,
    acc_des: Vector3<f64>,
    t_s: f64,
    /// Motion synchronization is on (the target is seen and the task asks for it).
    tracking: bool,
}

impl Gnc {
    /// One line for people: the task, the base mode and the flight software's own model.
    pub fn describe(&self) -> String {
        format!(
            "{:?} task, {:?} base; its model {}: {} joints, {:.1} kg, end-effector link \"{}\"",
            self.task,
            self.base_mode,
            self.model.name(),
            self.model.n_joints(),
            self.model.total_mass(),
            self.model.link(self.ee).name
        )
    }

    /// Commands that had to be clipped at an actuator limit so far.
    pub fn saturations(&self) -> u64 {
        self.saturations
    }

    /// The estimated target rate in T [rad/s].
    pub fn target_rate_estimate(&self) -> Vector3<f64> {
        self.nav.target.w
    }

    /// Damped least squares: `jpinv = J^T (J J^T + lambda^2 I)^-1`, `null = I - jpinv J`.
    fn dls(&mut self) {
        let n = self.jm.ncols();
        let mut jjt = Matrix6::<f64>::identity() * (self.dls * self.dls);
        for r in 0..6 {
            for c in 0..6 {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += self.jm[(r, k)] * self.jm[(c, k)];
                }
                jjt[(r, c)] += acc;
            }
        }
        let inv = jjt.try_inverse().unwrap_or_else(Matrix6::zeros);
        for k in 0..n {
            for c in 0..6 {
                let mut acc = 0.0;
                for r in 0..6 {
                    acc += self.jm[(r, k)] * inv[(r, c)];
                }
                self.jpinv[(k, c)] = acc;
            }
        }
        for i in 0..n {
            for j in 0..n {
                let mut acc = 0.0;
                for r in 0..6 {
                    acc += self.jpinv[(i, r)] * self.jm[(r, j)];
                }
                self.null[(i, j)] = if i == j { 1.0 } else { 0.0 } - acc;
            }
        }
    }

    fn cycle(&mut self, m: &Measurement, cmd: &mut Command) {
        let k = self.kinematics(m);
        let g = self.guidance(m);
        // Base: hold the initial pose (flying; its position follows the capture point below).
        let (kb, db) = self.base_gains;
        let e_rot_b = log(&(k.base_rot.transpose() * k.rot_hold));
        let base_ang = e_rot_b * kb - self.nav.base_rate_b * db;
        let mut base_lin =
            (k.r0_hold - self.nav.base_position_o) * kb - self.nav.base_velocity_o * db;
        let (kp, kd) = self.task_gains;
        let e_p = clip(g.p_des - k.p_ee, self.max_pos);
        let e_r = clip(log(&(g.r_des * k.r_ee.transpose())), self.max_att);
        let mut a_ref = Vector6::zeros();
        if g.tracking && self.tracking_since.is_none() {
            self.tracking_since = Some(g.t_s);
        }
        if g.tracking {
            let ang = g.a_o + (g.w_o - k.tw.ang) * kd + e_r * kp;
            let lin = g.acc_des + (g.v_des - k.tw.lin) * kd + e_p * kp;
            // Smooth start: the task acceleration fades in over `ramp_s` (smoothstep).
            let x = ((g.t_s - self.tracking_since.unwrap_or(g.t_s)) / self.ramp_s).clamp(0.0, 1.0);
            let ramp = x * x * (3.0 - 2.0 * x);
            a_ref = Vector6::new(ang.x, ang.y, ang.z, lin.x, lin.y, lin.z) * ramp;
            // Flying base: follow the capture point's translation so the arm's reach stays
            // what it was when tracking began.
            if self.base_mode == BaseMode::Flying {
                let p0 = *self.p_des_start.get_or_insert(g.p_des);
                let r_ref = k.r0_hold + (g.p_des - p0) * ramp;
                base_lin = g.acc_des * ramp
                    + (r_ref - self.nav.base_position_o) * kb
                    + (g.v_des * ramp - self.nav.base_velocity_o) * db;
            }
        }
        self.posture(m, &k.q_rest);
        let u0dot = Vector6::new(
            base_ang.x, base_ang.y, base_ang.z, base_lin.x, base_lin.y, base_lin.z,
        );
        let a_bias = Vector6::new(
            k.jdot_u.ang.x,
            k.jdot_u.ang.y,
            k.jdot_u.ang.z,
            k.jdot_u.lin.x,
            k.jdot_u.lin.y,
            k.jdot_u.lin.z,
        );
        let u0dot = self.accelerations(g.tracking, u0dot, a_ref - a_bias);
        self.computed_torque(&u0dot, &k.base_rot, cmd);
        let e = PoseError::new(&k.r_ee, &k.p_ee, &g.r_des, &g.p_des);
        self.capture_phase(m, &k, &g, &e, cmd);
        self.fill_telemetry(m, &e, &g);
    }

    /// The capture phase (with `[gnc.grasp]`): its finger efforts and, once grasped, the
    /// arm's joint hold and the base's detumble over what the synchronization computed.
    fn capture_phase(
        &mut self,
        m: &Measurement,
        k: &Kinematics,
        g: &Guidance,
        e: &PoseError,
        cmd: &mut Command,
    ) {
        let Some(grasp) = &mut self.grasp else {
            return;
        };
        let target_rot = g.target_q.to_rotation_matrix().into_inner();
        let c = CycleState {
            t_s: g.t_s,
            position_error_m: (e.axial * e.axial + e.normal * e.normal).sqrt(),
            attitude_error_rad: e.angle,
            base_rot: &k.base_rot,
            base_position_o: &self.nav.base_position_o,
            target_position_o: &self.nav.target_position_o,
            target_rot: &target_rot,
        };
        grasp.update(&c, m, self.period_s, &self.model, &self.data);
        grasp.efforts(g.t_s, m, self.model.n_joints(), &self.effort_max, cmd);
        let wrench = grasp.detumble(
            &self.nav.base_rate_b,
            &self.nav.base_velocity_o,
            &k.base_rot,
        );
        if let (Some((force, torque)), BaseMode::Flying) = (wrench, self.base_mode) {
            for a in 0..3 {
                cmd.base_force_b[a] = force[a].clamp(-self.base_force_max, self.base_force_max);
                cmd.base_torque_b[a] = torque[a].clamp(-self.base_torque_max, self.base_torque_max);
            }
        }
    }

    /// Where the capture phase is (None without `[gnc.grasp]`).
    pub fn grasp_phase(&self) -> Option<Phase> {
        self.grasp.as_ref().map(Grasp::phase)
    }

    /// Navigation, then the model's kinematics at the estimated state.
    fn kinematics(&mut self, m: &Measurement) -> Kinematics {
        let n = self.model.n_joints();
        self.nav.update(m, self.period_s);
        let base_rot = self.nav.base_q.to_rotation_matrix().into_inner();
        self.cfg.base_com_inertial = self.nav.base_position_o;
        self.cfg.rot_base_to_inertial = base_rot;
        self.cfg
            .joint_positions
            .as_mut_slice()
            .copy_from_slice(&m.joint_position[..n]);
        self.u.set_base_angular(&self.nav.base_rate_b);
        self.u.set_base_linear(&self.nav.base_velocity_o);
        self.u.joints_mut().copy_from_slice(&m.joint_rate[..n]);
        let (r0_hold, rot_hold, q_rest) =
            *self
                .hold
                .get_or_insert((self.nav.base_position_o, base_rot, m.joint_position));
        let d = &mut self.data;
        mb::forward_kinematics(&self.model, d, &self.cfg);
        mb::velocities(&self.model, d, &self.u);
        mb::accelerations(&self.model, d, &self.zero);
        let (r_ee, p_ee) = mb::link_pose(&self.model, d, self.ee);
        let tw = mb::link_twist(&self.model, d, self.ee);
        let jdot_u = mb::point_acceleration(&self.model, d, self.ee, &Vector3::zeros());
        mb::link_jacobian(&self.model, d, self.ee, &mut self.jac);
        for r in 0..6 {
            for c in 0..n {
                self.jm[(r, c)] = self.jac[(r, 6 + c)];
            }
        }
        Kinematics {
            base_rot,
            r0_hold,
            rot_hold,
            q_rest,
            r_ee,
            p_ee,
            tw,
            jdot_u,
        }
    }

    /// Guidance from the estimated target: the desired end-effector motion in O.
    fn guidance(&self, m: &Measurement) -> Guidance {
        let f = &self.nav.target;
        let (target_q, target_w, initialised) = (f.q, f.w, f.initialised);
        let r_t = target_q.to_rotation_matrix().into_inner();
        let w_o = r_t * target_w;
        let a_o = r_t * f.alpha();
        let r_des = self.capture.desired_rot_o(&r_t);
        let t_s = m.header.t_ns as f64 * 1e-9;
        let arm_o = self.capture.lever_o(&r_t, t_s);
        let p_des = self.nav.target_position_o + arm_o;
        let v_rot = w_o.cross(&arm_o);
        let v_des = self.nav.target_velocity_o + v_rot;
        let acc_des = a_o.cross(&arm_o) + w_o.cross(&v_rot);
        Guidance {
            target_q,
            target_w,
            w_o,
            a_o,
            r_des,
            p_des,
            v_des,
            acc_des,
            t_s,
            tracking: initialised && self.task == TaskMode::MotionSync,
        }
    }

    /// Posture (null space) toward the initial joints, or the joint task.
    fn posture(&mut self, m: &Measurement, q_rest: &[f64; MAX_JOINTS]) {
        let n = self.model.n_joints();
        let (kn, dn) = self.null_gains;
        let (kj, dj) = self.joint_gains;
        for (i, rest) in q_rest.iter().enumerate().take(n) {
            let q = m.joint_position[i];
            let qd = m.joint_rate[i];
            self.posture[i] = match (self.task, self.joint_target[i]) {
                (TaskMode::Joint, Some(t)) => (t - q) * kj - qd * dj,
                (TaskMode::Joint, None) => (rest - q) * kj - qd * dj,
                _ => (rest - q) * kn - qd * dn,
            };
        }
    }

    /// The joint accelerations (into `qdd`) and the base's: the task through the (generalized)
    /// Jacobian while tracking (`task` = reference minus bias acceleration), else the
    /// posture; `u0dot` is the flying base's own law.
    fn accelerations(
        &mut self,
        tracking: bool,
        mut u0dot: Vector6<f64>,
        task: Vector6<f64>,
    ) -> Vector6<f64> {
        let n = self.model.n_joints();
        match (self.base_mode, tracking) {
            (_, false) => {
                // Joint-space law (joint task, or hold before the target is seen).
                self.qdd.copy_from(&self.posture);
                if self.base_mode == BaseMode::FreeFloating {
                    u0dot = self.free_base_accel();
                }
            }
            (BaseMode::Flying, true) => {
                let mut rhs = task;
                for r in 0..6 {
                    for c in 0..6 {
                        rhs[r] -= self.jac[(r, c)] * u0dot[c];
                    }
                }
                self.dls();
                self.project(&rhs);
            }
            (BaseMode::FreeFloating, true) => {
                // Generalized Jacobian J* = Jm - J0 H0^-1 H0m; u0_dot = -H0^-1 (H0m qdd + c0).
                mb::crba(&self.model, &mut self.data, &self.cfg);
                self.h.copy_from(&self.data.h);
                let c =
                    mb::bias_forces(&self.model, &mut self.data, &self.cfg, &self.u, &self.zero);
                self.bias.copy_from(c.as_vector());
                let h0 = self.h.fixed_view::<6, 6>(0, 0).into_owned();
                let h0_inv = h0.try_inverse().unwrap_or_else(Matrix6::zeros);
                let c0 = Vector6::from_iterator(self.bias.iter().take(6).copied());
                let j0 = self.jac.fixed_view::<6, 6>(0, 0).into_owned();
                let j0_h0inv = j0 * h0_inv;
                for r in 0..6 {
                    for col in 0..n {
                        let mut acc = 0.0;
                        for k in 0..6 {
                            acc += j0_h0inv[(r, k)] * self.h[(k, 6 + col)];
                        }
                        self.jm[(r, col)] = self.jac[(r, 6 + col)] - acc;
                    }
                }
                let rhs = task + j0_h0inv * c0;
                self.dls();
                self.project(&rhs);
                u0dot = self.free_base_accel();
            }
        }
        u0dot
    }

    /// Computed torque on the model, `tau = H u_dot_ref + C u`, saturated into `cmd`.
    fn computed_torque(
        &mut self,
        u0dot: &Vector6<f64>,
        base_rot: &Matrix3<f64>,
        cmd: &mut Command,
    ) {
        let n = self.model.n_joints();
        let ud = self.udot.as_mut_slice();
        ud[..6].copy_from_slice(u0dot.as_slice());
        ud[6..].copy_from_slice(self.qdd.as_slice());
        let tau = mb::rnea(
            &self.model,
            &mut self.data,
            &self.cfg,
            &self.u,
            &self.udot,
            None,
        );
        let mut sat = false;
        for i in 0..n {
            let lim = self.effort_max[i];
            let v = tau.joints()[i];
            cmd.joint_effort[i] = v.clamp(-lim, lim);
            sat |= v.abs() > lim;
        }
        if self.base_mode == BaseMode::Flying {
            let nb = tau.base_angular();
            let fb = base_rot.transpose() * tau.base_linear();
            for a in 0..3 {
                cmd.base_torque_b[a] = nb[a].clamp(-self.base_torque_max, self.base_torque_max);
                cmd.base_force_b[a] = fb[a].clamp(-self.base_force_max, self.base_force_max);
                sat |= nb[a].abs() > self.base_torque_max || fb[a].abs() > self.base_force_max;
            }
        } else {
            cmd.base_torque_b = [0.0; 3];
            cmd.base_force_b = [0.0; 3];
        }
        self.saturations += sat as u64;
    }

    /// Telemetry: the estimated errors and Eq. 7 on them.
    fn fill_telemetry(&mut self, m: &Measurement, e: &PoseError, g: &Guidance) {
        if g.tracking {
            self.settle.update(g.t_s, e);
        }
        let phase = self.phase(g);
        let tel = &mut self.telemetry;
        tel.header = Header::new(
            Kind::Telemetry,
            &self.run_id,
            self.model.n_joints(),
            m.header.tick,
            m.header.t_ns,
        );
        tel.ee_error_axial_m = e.axial;
        tel.ee_error_normal_m = e.normal;
        tel.ee_error_attitude_rad = e.angle;
        tel.settle_time_s = self.settle.settle_time(self.period_s).unwrap_or(-1.0);
        tel.within_tolerance = self.settle.within as u32;
        tel.phase = phase as u32;
        tel.target_q_t_to_o = xyzw(&g.target_q);
        tel.target_rate_t = [g.target_w.x, g.target_w.y, g.target_w.z];
        tel.ee_desired_position_o = [g.p_des.x, g.p_des.y, g.p_des.z];
        tel.ee_desired_q_to_o = xyzw(&mb::quaternion_of(&g.r_des));
    }

    /// Where the task is this cycle (Telemetry's phase).
    fn phase(&self, g: &Guidance) -> GncPhase {
        match (self.grasp_phase(), self.task) {
            (Some(Phase::Closing { .. }), _) => GncPhase::Closing,
            (Some(Phase::Grasped { .. }), _) => GncPhase::Grasped,
            (Some(Phase::Missed { .. }), _) => GncPhase::GraspMissed,
            (_, TaskMode::Joint) => GncPhase::JointControl,
            _ if !g.tracking => GncPhase::Initialising,
            _ if self.capture.approaching_at(g.t_s) => GncPhase::Approaching,
            _ => GncPhase::Synchronizing,
        }
    }

    /// `qdd = J# rhs + N posture`.
    fn project(&mut self, rhs: &Vector6<f64>) {
        let n = self.qdd.len();
        for i in 0..n {
            let mut acc = 0.0;
            for r in 0..6 {
                acc += self.jpinv[(i, r)] * rhs[r];
            }
            for j in 0..n {
                acc += self.null[(i, j)] * self.posture[j];
            }
            self.qdd[i] = acc;
        }
    }

    /// Base acceleration of the unactuated base for the current `qdd` (needs `h`, `bias`).
    fn free_base_accel(&mut self) -> Vector6<f64> {
        mb::crba(&self.model, &mut self.data, &self.cfg);
        self.h.copy_from(&self.data.h);
        let c = mb::bias_forces(&self.model, &mut self.data, &self.cfg, &self.u, &self.zero);
        self.bias.copy_from(c.as_vector());
        let h0 = self.h.fixed_view::<6, 6>(0, 0).into_owned();
        let mut rhs = Vector6::from_iterator(self.bias.iter().take(6).copied());
        for r in 0..6 {
            for c in 0..self.qdd.len() {
                rhs[r] += self.h[(r, 6 + c)] * self.qdd[c];
            }
        }
        -(h0.try_inverse().unwrap_or_else(Matrix6::zeros) * rhs)
    }
}

impl Controller for Gnc {
    fn on_hello(&mut self, hello: &Hello) -> Result<(), Refusal> {
        let n = hello.header.n as usize;
        if n != self.model.n_joints() {
            return Err(format!(
                "the plant's robot has {n} joints, the GNC's model {}",
                self.model.n_joints()
            )
            .into());
        }
        for (i, j) in self.model.joints().iter().enumerate() {
            let theirs = name_str(&hello.joint_names[i]);
            if theirs != j.name {
                return Err(format!(
                    "joint {i} is \"{theirs}\" on the plant and \"{}\" in the GNC's model",
                    j.name
                )
                .into());
            }
        }
        self.run_id = name_str(&hello.header.run_id);
        Ok(())
    }

    fn on_measurement(&mut self, m: &Measurement, cmd: &mut Command) {
        let mut screened = *m;
        self.replaced_values += replace_non_finite(&mut screened, &self.last_good) as u64;
        self.last_good = screened;
        self.cycle(&screened, cmd);
    }

    fn telemetry(&self) -> Option<&Telemetry> {
        Some(&self.telemetry)
    }
}
