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

#[cfg(test)]
mod tests {
    use super::*;

    fn error(position_m: f64, angle_rad: f64) -> PoseError {
        PoseError {
            axial: position_m,
            normal: 0.0,
            angle: angle_rad,
        }
    }

    const PERIOD: f64 = 0.01;

    #[test]
    fn settled_from_the_first_sample_after_the_last_one_out() {
        let mut s = SettleTracker::new(0.05, 0.1);
        s.update(0.0, &error(0.2, 0.0));
        assert_eq!(s.settle_time(PERIOD), None, "out of tolerance");
        s.update(0.01, &error(0.04, 0.0));
        s.update(0.02, &error(0.06, 0.0));
        s.update(0.03, &error(0.01, 0.01));
        s.update(0.04, &error(0.01, 0.01));
        assert_eq!(s.settle_time(PERIOD), Some(0.02 + PERIOD));
    }

    #[test]
    fn never_out_settles_at_the_first_sample_and_the_bounds_are_strict() {
        let mut s = SettleTracker::new(0.05, 0.1);
        s.update(1.5, &error(0.0, 0.0));
        s.update(1.51, &error(0.049, 0.099));
        assert_eq!(s.settle_time(PERIOD), Some(1.5));
        // On the bound counts as out (Eq. 7: e < tolerance), either error.
        s.update(1.52, &error(0.05, 0.0));
        assert_eq!(s.settle_time(PERIOD), None);
        s.update(1.53, &error(0.0, 0.1));
        assert!(!s.within);
        s.update(1.54, &error(0.0, 0.0));
        assert_eq!(s.settle_time(PERIOD), Some(1.53 + PERIOD));
    }
}
