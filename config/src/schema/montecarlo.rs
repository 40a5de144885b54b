//! `[montecarlo]`: what a campaign disperses, and how.

use std::collections::BTreeMap;

use serde::Deserialize;

/// A campaign: how many runs by default, and what varies from run to run.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloSpec {
    /// Runs when `--runs` is not given.
    #[serde(default)]
    pub runs: Option<u64>,
    /// Campaign seed when `--seed` is not given (default: `run.seed`).
    #[serde(default)]
    pub seed: Option<u64>,
    /// What varies, by dispersion name (the campaign's table lists them and what each
    /// varies); each is drawn independently per run, from its own random stream.
    #[serde(default)]
    pub dispersions: BTreeMap<String, Distribution>,
}

/// A distribution: `{ uniform = [lo, hi] }` or `{ normal = [mean, std] }`, optionally
/// `clip = [lo, hi]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Distribution {
    #[serde(default)]
    pub uniform: Option<[f64; 2]>,
    #[serde(default)]
    pub normal: Option<[f64; 2]>,
    #[serde(default)]
    pub clip: Option<[f64; 2]>,
}
