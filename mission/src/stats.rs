//! The run's statistics, observed on the Truth stream: the plant's node and the recorder
//! feed it the same messages, so the verdict they report is one.

use spacehil_config::Scenario;
use spacehil_interface::{Event, EventKind, GncPhase, Telemetry, Truth};

use crate::grasp::GraspStats;
use crate::summary::{
    ContactSummary, FaultReport, FinalError, FlexOffset, FlexSummary, SERIES_PERIOD_NS,
};
use crate::{PoseError, RunSummary, SettleTracker};

/// Statistics over a run's Truth messages. Allocates only in [`RunStats::new`].
#[derive(Clone, Debug)]
pub struct RunStats {
    settle: SettleTracker,
    settle_by_s: f64,
    period_s: f64,
    series_every: u64,
    /// The summary so far (the fields the Truth stream gives).
    summary: RunSummary,
    /// Running maxima in radians (the summary shows degrees).
    peak_ee_flex_offset_rad: f64,
    base_rate_change_rad_s: f64,
    ee_flex_offset_sq_sum: f64,
    /// Base rate in B at the first tick after a contact began.
    base_rate_at_contact: Option<[f64; 3]>,
    /// Contact from the Event stream (plant-step resolution): pairs touching now, since
    /// when any pair touches [ns], the time any pair touched before that [ns], and the
    /// first touch [ns].
    touching_pairs: u32,
    touching_since_ns: i64,
    touched_ns: i64,
    first_touch_ns: Option<i64>,
    /// The capture phase (`[gnc.grasp]`) and its criteria in `[success]`.
    grasp: Option<GraspStats>,
    need_grasp: bool,
    max_stack_rate_deg_s: Option<f64>,
    /// The adaptive integrator's statistics, from their events at the end.
    integration: Option<crate::IntegrationSummary>,
}

fn norm3(v: &[f64]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl RunStats {
    /// Statistics of a run of `ticks_total` ticks of `scenario`, whose robot has
    /// `n_joints` joints.
    pub fn new(scenario: &Scenario, ticks_total: u64, n_joints: usize) -> Self {
        let run = &scenario.spec.run;
        let sp = &scenario.spec.success;
        let series_every = (SERIES_PERIOD_NS / run.control_period_ns).max(1);
        Self {
            settle: SettleTracker::new(sp.position_m, sp.attitude_deg.to_radians()),
            settle_by_s: sp.settle_by_s,
            period_s: run.control_period_ns as f64 * 1e-9,
            series_every,
            summary: RunSummary {
                ticks_total,
                // Allocated here, once: observing only writes into them.
                error_series: Vec::with_capacity((ticks_total / series_every + 2) as usize),
                peak_joint_effort: vec![0.0; n_joints],
                flex: scenario
                    .spec
                    .flex
                    .iter()
                    .map(|f| FlexSummary {
                        link: f.link.clone(),
                        ..Default::default()
                    })
                    .collect(),
                contact: scenario
                    .spec
                    .contact
                    .as_ref()
                    .map(|_| ContactSummary::default()),
                faults: scenario
                    .spec
                    .faults
                    .iter()
                    .map(|f| FaultReport {
                        fault: f.describe(),
                        ..Default::default()
                    })
                    .collect(),
                ..Default::default()
            },
            peak_ee_flex_offset_rad: 0.0,
            base_rate_change_rad_s: 0.0,
            ee_flex_offset_sq_sum: 0.0,
            base_rate_at_contact: None,
            touching_pairs: 0,
            touching_since_ns: 0,
            touched_ns: 0,
            first_touch_ns: None,
            grasp: GraspStats::new(scenario),
            need_grasp: sp.grasp_held,
            max_stack_rate_deg_s: sp.stack_rate_deg_s,
            integration: None,
        }
    }

    /// One tick's truth; the error series samples it every [`SERIES_PERIOD_NS`].
    pub fn observe(&mut self, t: &Truth) {
        self.observe_sampled(t, t.header.tick.is_multiple_of(self.series_every));
    }

    /// The last tick's truth (always sampled).
    pub fn observe_last(&mut self, t: &Truth) {
        self.observe_sampled(t, true);
    }

    fn observe_sampled(&mut self, t: &Truth, sample: bool) {
        let t_s = t.header.t_ns as f64 * 1e-9;
        let e = PoseError {
            axial: t.ee_error_axial_m,
            normal: t.ee_error_normal_m,
            angle: t.ee_error_attitude_rad,
        };
        self.settle.update(t_s, &e);
        let s = &mut self.summary;
        for (p, e) in s.peak_joint_effort.iter_mut().zip(&t.joint_effort_applied) {
            *p = p.max(e.abs());
        }
        for i in 0..3 {
            s.peak_base_force_n = s.peak_base_force_n.max(t.base_force_applied_b[i].abs());
            s.peak_base_torque_nm = s.peak_base_torque_nm.max(t.base_torque_applied_b[i].abs());
        }
        for (f, fs) in s.flex.iter_mut().enumerate() {
            let d = norm3(&t.flex_tip_deflection_m[3 * f..3 * f + 3]);
            let r = norm3(&t.flex_tip_rotation_rad[3 * f..3 * f + 3]);
            fs.peak_tip_deflection_m = fs.peak_tip_deflection_m.max(d);
            fs.peak_tip_rotation_rad = fs.peak_tip_rotation_rad.max(r);
            fs.peak_elastic_energy_j = fs.peak_elastic_energy_j.max(t.flex_elastic_energy_j[f]);
        }
        s.ee_flex_offset.peak_m = s.ee_flex_offset.peak_m.max(t.ee_flex_offset_m);
        self.peak_ee_flex_offset_rad = self.peak_ee_flex_offset_rad.max(t.ee_flex_offset_rad);
        self.ee_flex_offset_sq_sum += t.ee_flex_offset_m * t.ee_flex_offset_m;
        if let Some(cs) = &mut s.contact {
            cs.peak_normal_force_n = cs.peak_normal_force_n.max(t.contact_peak_normal_force_n);
            if t.contact_begins > 0 {
                let w0 = *self.base_rate_at_contact.get_or_insert(t.base_rate_b);
                let w = t.base_rate_b;
                let d = ((w[0] - w0[0]).powi(2) + (w[1] - w0[1]).powi(2) + (w[2] - w0[2]).powi(2))
                    .sqrt();
                self.base_rate_change_rad_s = self.base_rate_change_rad_s.max(d);
            }
        }
        if let Some(g) = &mut self.grasp {
            g.observe(t);
        }
        if sample {
            s.error_series
                .push([t_s, e.axial, e.normal, e.angle.to_degrees()]);
        }
    }

    /// The summary of a run that never ticked.
    pub fn unstarted(&self) -> RunSummary {
        self.summary.clone()
    }

    /// Eq. 7's settle time so far [s] (None while out of tolerance).
    pub fn settle_time_s(&self) -> Option<f64> {
        self.settle.settle_time(self.period_s)
    }

    /// Eq. 7: settled by `success.settle_by_s` and within tolerance since, in a run that
    /// `completed`; with `success.grasp_held` and `success.stack_rate_deg_s`, the grasp
    /// held to the end and the stack's rate below that there too.
    pub fn success(&self, completed: bool) -> bool {
        let eq7 = completed && self.settle_time_s().is_some_and(|t| t <= self.settle_by_s);
        let g = self.grasp.as_ref().map(|g| g.summary(&[]));
        let held = !self.need_grasp || g.as_ref().is_some_and(|g| g.held);
        let still = self
            .max_stack_rate_deg_s
            .is_none_or(|max| g.as_ref().is_some_and(|g| g.stack_rate_deg_s < max));
        eq7 && held && still
    }

    /// A contact or fault event, or the integrator's statistics at the end (others are
    /// ignored):
    /// the Event stream times contact at the plant's step, as the plant's own statistics
    /// do.
    pub fn observe_event(&mut self, e: &Event) {
        let t = e.header.t_ns;
        if e.kind == EventKind::IntegrationStats as u32 {
            self.integration
                .get_or_insert_with(Default::default)
                .observe(e);
        } else if e.kind == EventKind::ContactBegin as u32 {
            self.first_touch_ns.get_or_insert(t);
            if self.touching_pairs == 0 {
                self.touching_since_ns = t;
            }
            self.touching_pairs += 1;
        } else if e.kind == EventKind::FaultBegin as u32 || e.kind == EventKind::FaultEnd as u32 {
            self.observe_fault(e);
        } else if e.kind == EventKind::ContactEnd as u32 && self.touching_pairs > 0 {
            self.touching_pairs -= 1;
            if self.touching_pairs == 0 {
                self.touched_ns += t - self.touching_since_ns;
            }
        }
    }

    /// A fault's begin or end (other events are ignored): when it was active.
    pub fn observe_fault(&mut self, e: &Event) {
        let t_s = e.header.t_ns as f64 * 1e-9;
        if let Some(f) = self.summary.faults.get_mut(e.index as usize) {
            if e.kind == EventKind::FaultBegin as u32 {
                f.began_s = Some(t_s);
            } else if e.kind == EventKind::FaultEnd as u32 {
                f.ended_s = Some(t_s);
            }
        }
    }

    /// When every finger touched the target so far [s] (None: not yet, or no capture phase).
    pub fn grasp_s(&self) -> Option<f64> {
        self.grasp.as_ref().and_then(GraspStats::grasp_s)
    }

    /// The flight software's telemetry: its phase (the grasp it detected).
    pub fn observe_telemetry(&mut self, t: &Telemetry) {
        if let Some(g) = &mut self.grasp {
            let phase = GncPhase::from_u32(t.phase).unwrap_or(GncPhase::Unknown);
            g.observe_phase(t.header.t_ns, phase);
        }
    }

    /// From the contact events observed: the time any pair touched up to `t_ns` [s], and
    /// the first touch [s].
    pub fn contact_from_events(&self, t_ns: i64) -> (f64, Option<f64>) {
        let open = if self.touching_pairs > 0 {
            t_ns - self.touching_since_ns
        } else {
            0
        };
        (
            (self.touched_ns + open) as f64 * 1e-9,
            self.first_touch_ns.map(|t| t as f64 * 1e-9),
        )
    }

    /// The summary of the ticks observed, its final values from `last` (the current
    /// truth, observed or not), with the verdict for a run that `completed`.
    pub fn summary(&self, last: &Truth, completed: bool) -> RunSummary {
        let mut s = self.summary.clone();
        s.completed = completed;
        s.final_error = FinalError {
            axial_m: last.ee_error_axial_m,
            normal_m: last.ee_error_normal_m,
            attitude_deg: last.ee_error_attitude_rad.to_degrees(),
        };
        s.ticks_done = last.header.tick;
        s.sim_s = last.header.t_ns as f64 * 1e-9;
        s.limit_events = last.limit_events;
        s.ee_position_o = last.ee_position_o;
        // Every tick up to the current one has been observed.
        s.ee_flex_offset = FlexOffset {
            peak_m: s.ee_flex_offset.peak_m,
            rms_m: (self.ee_flex_offset_sq_sum / (last.header.tick + 1) as f64).sqrt(),
            peak_deg: self.peak_ee_flex_offset_rad.to_degrees(),
        };
        if let Some(cs) = &mut s.contact {
            cs.base_rate_change_deg_s = self.base_rate_change_rad_s.to_degrees();
            cs.target_speed_m_s = norm3(&last.target_velocity_o);
            cs.begins = last.contact_begins;
        }
        s.grasp = self.grasp.as_ref().map(|g| g.summary(&s.peak_joint_effort));
        s.integration.clone_from(&self.integration);
        if completed {
            s.settle_time_s = self.settle_time_s();
            s.success = self.success(true);
        }
        s
    }
}
