//! `spacehil bench recorder`: the cost of recording.

use super::*;

/// `spacehil bench recorder`: the recorder's write path (ordering, CDR, frame transforms,
/// zstd chunks) on the messages of a real in-process run of the scenario.
pub fn recorder(scenario: &Path, as_json: bool, repeats: usize) -> Result<()> {
    let s = spacehil_config::Scenario::from_file(scenario)?;
    let mut opts = spacehil_runtime::NodeOptions::in_process("bench", &s);
    opts.require_recorder = true;
    let t = Instant::now();
    let run = spacehil_runtime::run_in_process(&s, &mut opts, None, true, &mut |_, _| {})
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let sim_wall = t.elapsed().as_secs_f64();
    if let Some(e) = run.error {
        return Err(anyhow::anyhow!("{e}"));
    }
    let port = run.kept.expect("kept");
    let hello = port.hello.expect("handshake done");
    let dir = std::env::temp_dir().join(format!("spacehil-bench-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let file = dir.join("bench.mcap");
    let meta = spacehil_recorder::writer::run_metadata(&hello, &s, "bench", &Default::default());
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let mut w = spacehil_recorder::LogWriter::create(
            Some(&file),
            &s,
            &hello,
            &meta,
            spacehil_recorder::LogOptions::default(),
        )
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        for k in 0..port.truths.len() {
            w.push_measurement(port.measurements[k]);
            w.push_truth(port.truths[k]);
            if let Some(c) = port.commands.get(k) {
                w.push_command(*c);
            }
            if let Some(te) = port.telemetry.get(k) {
                w.push_telemetry(*te);
            }
            w.release_below(k as u64)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        let end = spacehil_interface::End {
            header: spacehil_interface::Header::new(
                spacehil_interface::Kind::End,
                "",
                hello.header.n as usize,
                port.truths.len() as u64 - 1,
                0,
            ),
            reason: 0,
            _pad: 0,
            text: spacehil_interface::name_bytes("completed"),
        };
        last = Some(w.finish(&end).map_err(|e| anyhow::anyhow!("{e}"))?);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let secs = times[times.len() / 2];
    let summary = last.expect("one repeat");
    let file_bytes = std::fs::metadata(&file)?.len();
    let _ = std::fs::remove_dir_all(&dir);
    let ticks = port.truths.len() as f64;
    let out = json!({
        "scenario": scenario.display().to_string(),
        "ticks": port.truths.len(),
        "messages": summary.messages,
        "payload_bytes": summary.payload_bytes,
        "file_bytes": file_bytes,
        "write_s": secs,
        "messages_per_s": summary.messages as f64 / secs,
        "payload_mb_per_s": summary.payload_bytes as f64 / secs / 1e6,
        "us_per_tick": secs / ticks * 1e6,
        "in_process_run_s": sim_wall,
        "recorder_over_run": secs / sim_wall,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "recorder write path on {} ticks of {} (median of {repeats}):",
            port.truths.len(),
            scenario.display()
        );
        println!(
            "  {} messages, {:.1} MB of payload -> {:.1} MB file, in {:.3} s",
            summary.messages,
            summary.payload_bytes as f64 / 1e6,
            file_bytes as f64 / 1e6,
            secs
        );
        println!(
            "  {:.0} messages/s, {:.1} MB/s of payload, {:.1} us per tick",
            summary.messages as f64 / secs,
            summary.payload_bytes as f64 / secs / 1e6,
            secs / ticks * 1e6
        );
        println!(
            "  the in-process run itself took {sim_wall:.3} s: recording costs {:.2} x its CPU time (on another core)",
            secs / sim_wall
        );
    }
    Ok(())
}
