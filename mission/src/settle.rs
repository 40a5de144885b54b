//! The paper's Eq. 7 (*Design of a versatile space manipulator functional engineering
//! simulator for IOS*): the errors are within tolerance from a settle time to the end.

use crate::PoseError;

/// Tracks the paper's Eq. 7: errors within tolerance held from a settle time to the end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettleTracker {
    pub position_tol: f64,
    pub angle_tol: f64,
    /// Time of the last sample out of tolerance [s] (None: never was).
    last_out: Option<f64>,
    /// Time of the first sample [s].
    first: Option<f64>,
    /// Whether the last sample was within tolerance.
    pub within: bool,
}

impl SettleTracker {
    pub fn new(position_tol: f64, angle_tol: f64) -> Self {
        Self {
            position_tol,
            angle_tol,
            last_out: None,
            first: None,
            within: false,
        }
    }

    pub fn update(&mut self, t_s: f64, e: &PoseError) {
        self.first.get_or_insert(t_s);
        self.within = e.position() < self.position_tol && e.angle < self.angle_tol;
        if !self.within {
            self.last_out = Some(t_s);
        }
    }

    /// The settle time [s]: the first sample after the last one out of tolerance; None
    /// while out of tolerance.
    pub fn settle_time(&self, period_s: f64) -> Option<f64> {
        if !self.within {
            return None;
        }
        Some(
            self.last_out
                .map_or(self.first.unwrap_or(0.0), |t| t + period_s),
        )
    }
}
