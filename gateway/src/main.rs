//! `spacehil-gateway`: carries one run's flight-computer interface between the bench
//! (plant, recorder) and a flight host (the flight software) over Zenoh, in lockstep or
//! realtime, as `spacehil run --remote-gnc` and `spacehil gateway` use it.

mod flight_host;
mod frame;
mod link;
mod plant_host;

use std::time::Duration;

use clap::Parser;
use spacehil_bridge::auth::RunSecret;
use spacehil_bridge::ipc::{check_run_id, WaitPolicy};

/// Carry a run's interface between two hosts over Zenoh. On the flight host:
/// `spacehil gateway --connect tcp/BENCH:PORT --run-id ID`, then start the flight software
/// there as usual (`spacehil gnc`, an SDK binary, a Python controller) with that run id.
/// The bench side (`--listen`) is started by `spacehil run --remote-gnc`. Both sides need the
/// run's secret in SPACEHIL_RUN_SECRET.
#[derive(Parser, Debug)]
#[command(name = "spacehil-gateway", version)]
struct Cli {
    /// Flight host: the bench's endpoint to connect to (tcp/ADDRESS:PORT).
    #[arg(
        long,
        value_name = "tcp/ADDR:PORT",
        conflicts_with = "listen",
        required_unless_present = "listen"
    )]
    connect: Option<String>,
    /// Bench: the endpoint to listen on (tcp/ADDRESS:PORT); `spacehil run --remote-gnc`
    /// starts this side.
    #[arg(long, value_name = "tcp/ADDR:PORT")]
    listen: Option<String>,
    /// The run id (the bench's `spacehil run` prints it).
    #[arg(long)]
    run_id: String,
    /// How long to wait for the other host, and for the local peer, to join [ms].
    #[arg(long, default_value_t = 120_000)]
    startup_timeout_ms: u64,
    /// The link counts as lost after this long without a frame or heartbeat [ms]
    /// (heartbeats go every 100 ms).
    #[arg(long, default_value_t = 1000)]
    link_timeout_ms: u64,
    /// Flight host: longest a lockstep flight software may owe a command before it counts
    /// as stalled (60 times as long while it is at work) [ms].
    #[arg(long, default_value_t = 1000)]
    peer_timeout_ms: u64,
    /// Busy-wait at most this long before blocking on the local peer [us].
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
}

/// What both sides are run with.
#[derive(Clone, Debug)]
pub struct Options {
    pub run_id: String,
    pub endpoint: String,
    pub secret: Option<RunSecret>,
    pub policy: WaitPolicy,
    pub startup: Duration,
    pub link_timeout: Duration,
}

/// Measurement-out to command-back times on the bench [ns].
#[derive(Default)]
pub struct RoundTrips {
    ns: Vec<u64>,
}

impl RoundTrips {
    pub fn add(&mut self, ns: u64) {
        self.ns.push(ns);
    }

    /// Prints the percentiles for people, and as a `link {json}` line for the launcher.
    pub fn report(&mut self, endpoint: &str) {
        if self.ns.is_empty() {
            return;
        }
        self.ns.sort_unstable();
        let at = |q: f64| self.ns[((self.ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
        let (p50, p99, max) = (at(0.5), at(0.99), at(1.0));
        eprintln!(
            "spacehil-gateway: round trip over {endpoint} (measurement out, command back): \
             p50 {p50:.0} us, p99 {p99:.0} us, max {max:.0} us over {} ticks",
            self.ns.len()
        );
        eprintln!(
            "link {{\"endpoint\":{},\"ticks\":{},\"p50_us\":{p50:.1},\"p99_us\":{p99:.1},\"max_us\":{max:.1}}}",
            serde_json::to_string(endpoint).unwrap_or_default(),
            self.ns.len()
        );
    }
}

/// The first fatal error of any of a side's threads.
#[derive(Default)]
pub struct FirstError(std::sync::Mutex<Option<String>>);

impl FirstError {
    /// Keeps `why` unless an error came first.
    pub fn set(&self, why: String) {
        let mut f = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if f.is_none() {
            *f = Some(why);
        }
    }

    pub fn get(&self) -> Option<String> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// After a fatal error in a helper thread: the main thread notices within a slice and ends
/// the run in order; if it has not within 300 ms (stuck sending on a dead link), the process
/// ends here, saying why.
pub fn exit_if_stuck(finished: &std::sync::atomic::AtomicBool, why: &str) {
    let until = std::time::Instant::now() + Duration::from_millis(300);
    while !finished.load(std::sync::atomic::Ordering::Acquire) && std::time::Instant::now() < until
    {
        std::thread::sleep(Duration::from_millis(2));
    }
    if !finished.load(std::sync::atomic::Ordering::Acquire) {
        eprintln!("spacehil-gateway: {why}");
        std::process::exit(1);
    }
}

fn main() {
    let cli = Cli::parse();
    let out = options(&cli).and_then(|o| {
        if cli.listen.is_some() {
            plant_host::run(&o)
        } else {
            flight_host::run(&o)
        }
    });
    if let Err(e) = out {
        eprintln!("spacehil-gateway: {e}");
        std::process::exit(1);
    }
}

fn options(cli: &Cli) -> Result<Options, String> {
    check_run_id(&cli.run_id).map_err(|e| e.to_string())?;
    let secret = RunSecret::from_env().map_err(|e| e.to_string())?;
    if secret.is_none() {
        eprintln!(
            "spacehil-gateway: warning: no {} here: the link and the run are not \
             authenticated (anyone who reaches the endpoint can take part)",
            spacehil_bridge::auth::SECRET_ENV
        );
    }
    Ok(Options {
        run_id: cli.run_id.clone(),
        endpoint: cli
            .listen
            .clone()
            .or(cli.connect.clone())
            .expect("clap requires one"),
        secret,
        policy: WaitPolicy {
            spin: Duration::from_micros(cli.spin_us),
            stall_timeout: Duration::from_millis(cli.peer_timeout_ms),
        },
        startup: Duration::from_millis(cli.startup_timeout_ms),
        link_timeout: Duration::from_millis(cli.link_timeout_ms),
    })
}
