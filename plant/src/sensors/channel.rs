//! A sensor channel's performance model: white noise, constant bias, bias random walk,
//! quantization, sample rate and latency, with its own random stream.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use spacehil_config::SensorSpec;
use spacehil_interface::MAX_JOINTS;

/// One sample: when it was taken and its (corrupted) values.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub t_ns: i64,
    /// Corrupted values.
    pub v: [f64; MAX_JOINTS],
    /// Exact values carried with the sample (the true attitude an error angle applies to).
    pub exact: [f64; 4],
}

/// A sensor channel of `dims` values.
#[derive(Clone, Debug)]
pub struct Channel {
    spec: SensorSpec,
    pub period_ns: u64,
    dims: usize,
    rng: ChaCha8Rng,
    bias: [f64; MAX_JOINTS],
    /// Samples waiting for their latency to pass, oldest first (fixed capacity).
    ring: Vec<Sample>,
    head: usize,
    len: usize,
    latest: Option<Sample>,
}

impl Channel {
    /// A channel sampled every `period_ns` (the control period when the spec gives no rate).
    pub fn new(spec: &SensorSpec, dims: usize, control_period_ns: u64, rng: ChaCha8Rng) -> Self {
        assert!(dims <= MAX_JOINTS);
        let period_ns = if spec.rate_hz > 0.0 {
            (1e9 / spec.rate_hz).round() as u64
        } else {
            control_period_ns
        };
        let cap = (spec.delay_ns / period_ns) as usize + 2;
        Self {
            spec: spec.clone(),
            period_ns,
            dims,
            rng,
            bias: [spec.bias; MAX_JOINTS],
            ring: vec![
                Sample {
                    t_ns: -1,
                    v: [0.0; MAX_JOINTS],
                    exact: [0.0; 4],
                };
                cap
            ],
            head: 0,
            len: 0,
            latest: None,
        }
    }

    /// Whether a sample is taken at `t_ns`.
    #[inline]
    pub fn due(&self, t_ns: i64) -> bool {
        (t_ns as u64).is_multiple_of(self.period_ns)
    }

    /// The first sample time after `t_ns`.
    #[inline]
    pub fn next_due_after(&self, t_ns: i64) -> i64 {
        ((t_ns as u64 / self.period_ns + 1) * self.period_ns) as i64
    }

    /// Takes a sample of `truth` at `t_ns`, carrying `exact` along unchanged.
    pub fn record(&mut self, t_ns: i64, truth: &[f64], exact: [f64; 4]) {
        debug_assert_eq!(truth.len(), self.dims);
        let s = &self.spec;
        let walk = s.bias_random_walk * (self.period_ns as f64 * 1e-9).sqrt();
        let mut v = [0.0; MAX_JOINTS];
        for i in 0..self.dims {
            if walk > 0.0 {
                let n: f64 = self.rng.sample(StandardNormal);
                self.bias[i] += walk * n;
            }
            let noise: f64 = if s.noise_std > 0.0 {
                s.noise_std * self.rng.sample::<f64, _>(StandardNormal)
            } else {
                0.0
            };
            let mut x = truth[i] + self.bias[i] + noise;
            if s.quantization > 0.0 {
                x = (x / s.quantization).round() * s.quantization;
            }
            v[i] = x;
        }
        if self.len == self.ring.len() {
            // Cannot happen with the capacity chosen in `new`; drop the oldest if it does.
            self.head = (self.head + 1) % self.ring.len();
            self.len -= 1;
        }
        let idx = (self.head + self.len) % self.ring.len();
        self.ring[idx] = Sample { t_ns, v, exact };
        self.len += 1;
    }

    /// The newest sample whose latency has passed at `t_ns`, if any.
    pub fn available(&mut self, t_ns: i64) -> Option<&Sample> {
        while self.len > 0 {
            let s = self.ring[self.head];
            if s.t_ns + self.spec.delay_ns as i64 <= t_ns {
                self.latest = Some(s);
                self.head = (self.head + 1) % self.ring.len();
                self.len -= 1;
            } else {
                break;
            }
        }
        self.latest.as_ref()
    }
}
