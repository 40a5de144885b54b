//! `spacehil bench bridge`: the lockstep loop over iceoryx2 against in-process.

use super::*;

pub fn bridge(scenario: &Path, ticks: u64, as_json: bool, spin_us: u64) -> Result<()> {
    use spacehil_bridge::ipc::WaitPolicy;
    use spacehil_bridge::ports::{InProcessPort, IpcPlantPort, PlantPort};
    use std::time::Duration;
    let s = spacehil_config::Scenario::from_file(scenario)?;
    let mut plant = spacehil_plant::Plant::new(&s)?;
    let model = spacehil_multibody::Model::from_urdf_file(&s.robot_path)?;
    let run_id = spacehil_runtime::fresh_run_id();
    plant.set_run_id(&run_id);
    let policy = WaitPolicy {
        spin: Duration::from_micros(spin_us),
        stall_timeout: Duration::from_secs(2),
    };
    let secret = spacehil_bridge::auth::RunSecret::generate()?;
    let mut port = IpcPlantPort::new(&run_id, policy, None, Some(secret.clone()))?;
    let mut peer_cmd = std::process::Command::new(std::env::current_exe()?);
    spacehil_runtime::supervisor::participant(&mut peer_cmd, &secret);
    let mut peer = peer_cmd
        .args([
            "gnc",
            "--scenario",
            &scenario.display().to_string(),
            "--run-id",
            &run_id,
        ])
        .args(["--spin-us", &spin_us.to_string(), "--echo"])
        .spawn()?;
    let mut hello = spacehil_interface::Hello {
        header: spacehil_interface::Header::new(
            spacehil_interface::Kind::Hello,
            &run_id,
            model.n_joints(),
            0,
            0,
        ),
        layout_hash: spacehil_interface::layout_hash(),
        dt_ns: s.spec.run.dt_ns,
        control_period_ns: s.spec.run.control_period_ns,
        ticks,
        seed: 0,
        pid: std::process::id(),
        realtime: 0,
        command_latency_ticks: 0,
        flags: 0,
        auth: 0,
        joint_names: [[0; 32]; spacehil_interface::MAX_JOINTS],
    };
    for (i, j) in model.joints().iter().enumerate() {
        hello.joint_names[i] = spacehil_interface::name_bytes(&j.name);
    }
    port.handshake(&hello, false, Duration::from_secs(10))?;
    let mut m = *plant.measurement();
    let t = *plant.truth();
    let mut rtt = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        m.header.tick = k;
        let t0 = Instant::now();
        port.publish(&m, &t, &[])?;
        let c = port.command(Instant::now() + Duration::from_secs(2))?;
        rtt.push(t0.elapsed().as_nanos() as f64);
        anyhow::ensure!(
            c.is_some_and(|c| c.header.tick == k),
            "echo lost at tick {k}"
        );
    }
    let end = spacehil_interface::End {
        header: spacehil_interface::Header::new(
            spacehil_interface::Kind::End,
            &run_id,
            model.n_joints(),
            ticks,
            0,
        ),
        reason: 0,
        _pad: 0,
        text: [0; 128],
    };
    port.end(&end)?;
    let _ = peer.wait();
    let mut inproc = InProcessPort::new(spacehil_gnc::pd_hold::PdHold::new(&model), &run_id);
    inproc.handshake(&hello, false, Duration::from_secs(1))?;
    let mut rtt_in = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        m.header.tick = k;
        let t0 = Instant::now();
        inproc.publish(&m, &t, &[])?;
        black_box(inproc.command(Instant::now())?);
        rtt_in.push(t0.elapsed().as_nanos() as f64);
    }
    rtt.sort_by(f64::total_cmp);
    rtt_in.sort_by(f64::total_cmp);
    let (med, p99) = (percentile(&rtt, 0.5), percentile(&rtt, 0.99));
    let (med_in, p99_in) = (percentile(&rtt_in, 0.5), percentile(&rtt_in, 0.99));
    if as_json {
        let out = json!({"ticks": ticks, "ipc_median_ns": med, "ipc_p99_ns": p99, "inprocess_median_ns": med_in, "inprocess_p99_ns": p99_in});
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("round trip per tick (Measurement + Truth out, Command back), {ticks} ticks:");
        println!(
            "  iceoryx2, two processes     median {:>9.1} us   p99 {:>9.1} us",
            med * 1e-3,
            p99 * 1e-3
        );
        println!(
            "  in-process                  median {:>9.1} us   p99 {:>9.1} us",
            med_in * 1e-3,
            p99_in * 1e-3
        );
    }
    Ok(())
}
