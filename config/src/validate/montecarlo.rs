//! `[montecarlo]`: the campaign's dispersions.

use crate::{ConfigError, MonteCarloSpec, Scenario, Seg, DISPERSIONS};

impl Scenario {
    pub(super) fn validate_montecarlo(&self, mc: &MonteCarloSpec) -> Result<(), ConfigError> {
        use Seg::Key as K;
        if mc.runs == Some(0) {
            return Err(self.error_at(
                &[K("montecarlo"), K("runs")],
                "is 0; expected at least one run",
            ));
        }
        for (name, dist) in &mc.dispersions {
            let name = name.as_str();
            if !DISPERSIONS.iter().any(|d| d.name == name) {
                let known: Vec<String> = DISPERSIONS
                    .iter()
                    .map(|d| format!("`{}`", d.name))
                    .collect();
                return Err(self.error_at(
                    &[K("montecarlo"), K("dispersions"), K(name)],
                    format!(
                        "unknown field `{name}`, expected one of {} (check the spelling; unknown keys are errors)",
                        known.join(", ")
                    ),
                ));
            }
            let at = |k: &'static str| [K("montecarlo"), K("dispersions"), K(name), K(k)];
            let pair_ok = |p: &[f64; 2]| p.iter().all(|x| x.is_finite()) && p[0] <= p[1];
            match (dist.uniform, dist.normal) {
                (Some(u), None) if !pair_ok(&u) => {
                    return Err(self.error_at(
                        &at("uniform"),
                        format!("is {u:?}; expected [lo, hi] with lo <= hi"),
                    ))
                }
                (None, Some(n)) if !(n.iter().all(|x| x.is_finite()) && n[1] >= 0.0) => {
                    return Err(self.error_at(
                        &at("normal"),
                        format!("is {n:?}; expected [mean, std] with std >= 0"),
                    ))
                }
                (Some(_), None) | (None, Some(_)) => {}
                _ => {
                    return Err(self.error_at(
                        &[K("montecarlo"), K("dispersions"), K(name)],
                        "expected exactly one of uniform = [lo, hi] or normal = [mean, std]",
                    ))
                }
            }
            if let Some(c) = dist.clip {
                if !pair_ok(&c) {
                    return Err(self.error_at(
                        &at("clip"),
                        format!("is {c:?}; expected [lo, hi] with lo <= hi"),
                    ));
                }
            }
        }
        Ok(())
    }
}
