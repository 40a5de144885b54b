//! The capture phase's truth metrics (with `[gnc.grasp]`): when every finger touches the
//! target, whether it kept touching, how far the handle slipped in the hand, the fingers'
//! forces, the joints' peak efforts against their limits, and the stack's rate at the end.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use spacehil_config::Scenario;
use spacehil_interface::{GncPhase, Truth, CONTACT_BODY_TARGET, MAX_CONTACTS};
use spacehil_multibody as mb;

/// At most this many fingers are tracked.
const MAX_FINGERS: usize = 4;

/// Every finger touching for this long makes the grasp [s].
pub const GRASP_CONFIRM_S: f64 = 0.5;

/// The capture phase over a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GraspSummary {
    /// When every finger touched the target, staying so for [`GRASP_CONFIRM_S`] [s].
    pub grasp_s: Option<f64>,
    /// When the flight software reported the grasp detected (its Telemetry phase turning
    /// to Grasped) [s]; None where it never did, or where no telemetry was observed (the
    /// plant's process sees none: a run with a recorder, or in one process, has it).
    #[serde(default)]
    pub detected_s: Option<f64>,
    /// Every finger kept touching from the grasp to the end.
    pub held: bool,
    /// Ticks after the grasp with a finger off the target.
    pub finger_off_ticks: u64,
    /// Largest displacement of the capture point in the end-effector frame since the
    /// grasp [m], and largest rotation of the target relative to the end-effector [deg]
    /// (contact compliance, and slip).
    #[serde(deserialize_with = "crate::summary::real")]
    pub slip_m: f64,
    #[serde(deserialize_with = "crate::summary::real")]
    pub slip_deg: f64,
    /// Largest normal force of one finger on the target [N] (its points summed).
    pub peak_finger_force_n: f64,
    /// The joint whose peak effort came closest to its limit, and that fraction.
    pub peak_effort_joint: String,
    pub peak_effort_fraction: f64,
    /// The target's and the base's angular rates at the end [deg/s]; the stack's is the
    /// larger (they turn as one once detumbled).
    #[serde(deserialize_with = "crate::summary::real")]
    pub target_rate_deg_s: f64,
    #[serde(deserialize_with = "crate::summary::real")]
    pub base_rate_deg_s: f64,
    #[serde(deserialize_with = "crate::summary::real")]
    pub stack_rate_deg_s: f64,
}

/// Tracks the capture phase on the Truth stream. Allocates only in [`GraspStats::new`].
#[derive(Clone, Debug)]
pub struct GraspStats {
    finger_links: [u32; MAX_FINGERS],
    n_fingers: usize,
    effort_limit: Vec<f64>,
    joint_names: Vec<String>,
    capture_point_t: Vector3<f64>,
    all_touching_since_ns: Option<i64>,
    /// The capture point in the end-effector frame and the target's attitude relative to
    /// the end-effector, at the grasp.
    at_grasp_ee: Option<(Vector3<f64>, UnitQuaternion<f64>)>,
    summary: GraspSummary,
}

fn rot(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

impl GraspStats {
    /// The capture phase of `scenario`, None without `[gnc.grasp]` or where its robot or
    /// fingers cannot be resolved (the plant and the flight software report those).
    pub fn new(scenario: &Scenario) -> Option<GraspStats> {
        let spec = scenario.spec.gnc.grasp.as_ref()?;
        let model = mb::Model::from_urdf_file(&scenario.robot_path).ok()?;
        let mut finger_links = [u32::MAX; MAX_FINGERS];
        for (slot, name) in finger_links.iter_mut().zip(&spec.fingers) {
            *slot = model.joint(model.joint_id(name)?).child_link.0 as u32;
        }
        let act = &scenario.spec.actuators;
        Some(GraspStats {
            finger_links,
            n_fingers: spec.fingers.len().min(MAX_FINGERS),
            effort_limit: model
                .joints()
                .iter()
                .map(|j| act.joint_effort_limit(&j.name, j.limits.effort))
                .collect(),
            joint_names: model.joint_names().map(str::to_string).collect(),
            capture_point_t: Vector3::from(scenario.spec.target.capture.position_m),
            all_touching_since_ns: None,
            at_grasp_ee: None,
            summary: GraspSummary::default(),
        })
    }

    /// One tick's truth.
    pub fn observe(&mut self, t: &Truth) {
        let mut force = [0.0; MAX_FINGERS];
        let mut touching = [false; MAX_FINGERS];
        let n = (t.n_contacts as usize).min(MAX_CONTACTS);
        for i in 0..n {
            let (a, b) = (t.contact_body_a[i], t.contact_body_b[i]);
            let finger = if b == CONTACT_BODY_TARGET { a } else { b };
            if a != CONTACT_BODY_TARGET && b != CONTACT_BODY_TARGET {
                continue;
            }
            if let Some(f) = self.finger_links[..self.n_fingers]
                .iter()
                .position(|&l| l == finger)
            {
                let normal = Vector3::from_column_slice(&t.contact_normal_o[3 * i..3 * i + 3]);
                let fo = Vector3::from_column_slice(&t.contact_force_o[3 * i..3 * i + 3]);
                force[f] += fo.dot(&normal).abs();
                touching[f] = true;
            }
        }
        let s = &mut self.summary;
        for f in force {
            s.peak_finger_force_n = s.peak_finger_force_n.max(f);
        }
        let all = touching[..self.n_fingers].iter().all(|&x| x);
        let t_ns = t.header.t_ns;
        let (ee_rot, target_rot) = (rot(&t.ee_q_to_o), rot(&t.target_q_t_to_o));
        let p_ee = ee_rot.inverse()
            * (Vector3::from(t.target_position_o) + target_rot * self.capture_point_t
                - Vector3::from(t.ee_position_o));
        let target_in_ee = ee_rot.inverse() * target_rot;
        match (s.grasp_s, all) {
            (None, true) => {
                let since = *self.all_touching_since_ns.get_or_insert(t_ns);
                if (t_ns - since) as f64 * 1e-9 >= GRASP_CONFIRM_S {
                    s.grasp_s = Some(since as f64 * 1e-9);
                    s.held = true;
                    self.at_grasp_ee = Some((p_ee, target_in_ee));
                }
            }
            (None, false) => self.all_touching_since_ns = None,
            (Some(_), false) => {
                s.held = false;
                s.finger_off_ticks += 1;
            }
            (Some(_), true) => {}
        }
        if let Some((p0, q0)) = self.at_grasp_ee {
            s.slip_m = s.slip_m.max((p_ee - p0).norm());
            s.slip_deg = s.slip_deg.max(target_in_ee.angle_to(&q0).to_degrees());
        }
        s.target_rate_deg_s = Vector3::from(t.target_rate_t).norm().to_degrees();
        s.base_rate_deg_s = Vector3::from(t.base_rate_b).norm().to_degrees();
        s.stack_rate_deg_s = s.target_rate_deg_s.max(s.base_rate_deg_s);
    }

    /// When every finger touched the target so far [s] (see [`GraspSummary::grasp_s`]).
    pub fn grasp_s(&self) -> Option<f64> {
        self.summary.grasp_s
    }

    /// The flight software's phase at `t_ns` (from its Telemetry): the first Grasped is
    /// the grasp it detected.
    pub fn observe_phase(&mut self, t_ns: i64, phase: GncPhase) {
        if phase == GncPhase::Grasped && self.summary.detected_s.is_none() {
            self.summary.detected_s = Some(t_ns as f64 * 1e-9);
        }
    }

    /// The summary, with the joints' peak efforts (`peak_joint_effort`, interface order).
    pub fn summary(&self, peak_joint_effort: &[f64]) -> GraspSummary {
        let mut s = self.summary.clone();
        for (i, (p, l)) in peak_joint_effort.iter().zip(&self.effort_limit).enumerate() {
            let fraction = p / l;
            if fraction > s.peak_effort_fraction {
                s.peak_effort_fraction = fraction;
                s.peak_effort_joint = self.joint_names[i].clone();
            }
        }
        s
    }
}
