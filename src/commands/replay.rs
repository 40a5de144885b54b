//! `spacehil replay gnc` and `spacehil replay plant`: a log as a regression test (the
//! replay itself is `spacehil_conformance::replay`); the comparison printed as a table or
//! JSON, and a replay that differs is an error.

use std::path::Path;
use std::time::Duration;

use anyhow::{anyhow, Result};
use serde_json::json;
use spacehil_conformance::replay::{self, Comparison, Flight, Loaded};

fn load(file: &Path) -> Result<Loaded> {
    let loaded = replay::load(file)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(loaded)
}

fn finish(file: &Path, cmp: &Comparison, what: &str, as_json: bool) -> Result<()> {
    if as_json {
        let fields: Vec<_> = cmp
            .fields
            .iter()
            .map(|f| {
                json!({"field": f.field, "max_abs": if f.max_abs.is_nan() { None } else { Some(f.max_abs) },
                       "first_tick": f.first_tick, "ticks": f.ticks_differing})
            })
            .collect();
        println!(
            "{}",
            json!({"identical": cmp.identical(), "compared": cmp.compared,
                   "first_tick": cmp.first_tick(), "fields": fields, "missing": cmp.missing})
        );
    } else {
        print!("{what}: {}", cmp.report());
    }
    if cmp.identical() {
        Ok(())
    } else {
        let f = file.display();
        Err(match cmp.first_tick() {
            Some(t) => anyhow!("{f}: {what} differs from the log (first at tick {t})"),
            None => anyhow!(
                "{f}: {what} do not match the log: {} (a damaged or cut-short log, or one \
                 from another build)",
                if cmp.missing.is_empty() {
                    "fields differ".to_string()
                } else {
                    cmp.missing.join("; ")
                }
            ),
        })
    }
}

/// `spacehil replay gnc`.
pub fn gnc(
    file: &Path,
    gnc_cmd: Option<&str>,
    tolerance: f64,
    peer_timeout_ms: u64,
    as_json: bool,
) -> Result<()> {
    let loaded = load(file)?;
    let exe = std::env::current_exe()?;
    let flight = match gnc_cmd {
        Some(line) => Flight::Command(line),
        None => Flight::Ours { spacehil_exe: &exe },
    };
    let timeout = Duration::from_millis(peer_timeout_ms);
    let cmp = replay::gnc(&loaded, flight, tolerance, timeout)?;
    finish(file, &cmp, "commands", as_json)
}

/// `spacehil replay plant`.
pub fn plant(file: &Path, tolerance: f64, as_json: bool) -> Result<()> {
    let loaded = load(file)?;
    let r = replay::plant(&loaded, tolerance)?;
    if let Some((logged_end, e)) = &r.stopped_as_logged {
        eprintln!("the plant stopped as the logged run did ({logged_end}): {e}");
    }
    finish(file, &r.comparison, "truth and measurements", as_json)
}
