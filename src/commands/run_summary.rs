//! The summary `spacehil run` prints at the end of a run.

use spacehil_mission::{ContactSummary, GraspSummary, IntegrationSummary, RunSummary};

/// A run's summary for the terminal: how it ended, its errors and Eq. 7, flexibility and
/// contact and the capture phase when the scenario has them.
pub fn print_summary(run_id: &str, v: &RunSummary) {
    let (sim, wall) = (v.sim_s, v.wall_s);
    println!("run {run_id}: {}", v.end);
    println!(
        "  ticks      {}/{} ({sim:.2} s simulated in {wall:.2} s wall, {:.1}x real time)",
        v.ticks_done,
        v.ticks_total,
        if wall > 0.0 { sim / wall } else { 0.0 }
    );
    println!(
        "  faults     {} rejected commands, {} deadline misses; {} limit events",
        v.rejected_commands, v.deadline_misses, v.limit_events
    );
    for f in &v.faults {
        println!("  injected   {f}");
    }
    for i in &v.intruders {
        println!("  intruder   {i}");
    }
    if let Some(t) = &v.timing {
        println!(
            "  response   {} (Measurement out to Command in, {} ticks)",
            t.response, t.response.count
        );
        if let Some(w) = &t.wake_late {
            println!(
                "  wake-up    late by {w} (the bench clock, {} ticks)",
                w.count
            );
        }
    }
    if v.ticks_done == 0 {
        println!("  stream digest {:016x}", v.stream_digest);
        return;
    }
    let fe = &v.final_error;
    println!(
        "  final error axial {:+.4} m, normal {:.4} m, attitude {:.3} deg (true)",
        fe.axial_m, fe.normal_m, fe.attitude_deg
    );
    match v.settle_time_s {
        Some(t) => println!("  settled at {t:.2} s"),
        None => println!("  not settled (errors out of tolerance at the end)"),
    }
    let verdict = if v.success { "PASS" } else { "FAIL" };
    match &v.grasp {
        None => println!(
            "  Eq. 7 (e_pos < tolerance and e_att < tolerance from the settle time on): {verdict}"
        ),
        Some(_) => println!(
            "  success (Eq. 7 and the capture criteria of [success]: grasp held, stack rate): \
             {verdict}"
        ),
    }
    println!("  stream digest {:016x}", v.stream_digest);
    if let Some(i) = &v.integration {
        print_integration(i);
    }
    let ee = &v.ee_position_o;
    println!(
        "  end-effector at [{:.4}, {:.4}, {:.4}] m in O",
        ee[0], ee[1], ee[2]
    );
    if !v.flex.is_empty() {
        for l in &v.flex {
            println!(
                "  flexible   {}: peak tip deflection {:.3} mm, tip rotation {:.4} deg, elastic energy {:.3e} J",
                l.link,
                l.peak_tip_deflection_m * 1e3,
                l.peak_tip_rotation_rad.to_degrees(),
                l.peak_elastic_energy_j
            );
        }
        let o = &v.ee_flex_offset;
        println!(
            "  flexibility moved the end-effector from the rigid arm's pose by {:.3} mm at most \
             ({:.3} mm rms), {:.4} deg",
            o.peak_m * 1e3,
            o.rms_m * 1e3,
            o.peak_deg
        );
    }
    if let Some(c) = &v.contact {
        print_contact(c);
    }
    if let Some(g) = &v.grasp {
        print_grasp(g);
    }
}

fn print_grasp(g: &GraspSummary) {
    match g.grasp_s {
        None => println!("  capture    no grasp (the fingers never all touched the target)"),
        Some(t) => {
            let detected = g.detected_s.map_or_else(
                || "not seen (no telemetry: run with --log)".to_string(),
                |d| format!("{d:.2} s"),
            );
            println!(
                "  capture    every finger on the target at {t:.2} s; grasp detected by the flight \
                 software at {detected}"
            );
            println!(
                "             {} (slip {:.2} mm, {:.2} deg); peak finger force {:.1} N",
                if g.held {
                    "held to the end".to_string()
                } else {
                    format!(
                        "lost: a finger off the target for {} ticks",
                        g.finger_off_ticks
                    )
                },
                g.slip_m * 1e3,
                g.slip_deg,
                g.peak_finger_force_n
            )
        }
    }
    println!(
        "             stack rate at the end {:.3} deg/s (target {:.3}, base {:.3}); peak joint \
         effort {:.0} % of its limit ({})",
        g.stack_rate_deg_s,
        g.target_rate_deg_s,
        g.base_rate_deg_s,
        100.0 * g.peak_effort_fraction,
        g.peak_effort_joint
    );
}

fn print_contact(c: &ContactSummary) {
    let Some(t0) = c.first_contact_s else {
        println!("  contact    none (no pair touched)");
        return;
    };
    println!(
        "  contact    first at {t0:.2} s, {} begins, {:.2} s touching, peak normal force {:.2} N",
        c.begins, c.contact_s, c.peak_normal_force_n
    );
    for p in &c.pairs {
        if p.begins > 0 {
            println!(
                "             {} / {}: {} begins, {:.2} s, peak {:.2} N, max penetration {:.3} mm",
                p.a,
                p.b,
                p.begins,
                p.contact_s,
                p.peak_normal_force_n,
                p.max_penetration_m * 1e3
            );
        }
        if p.cores_overlapped > 0 {
            println!(
                "  warning    {} / {} went deeper than its shapes' rounding (their convex cores overlapped \
                 {} times): the contact is too soft or has too few sub-steps, or the bodies started \
                 inside each other (`spacehil check` says)",
                p.a, p.b, p.cores_overlapped
            );
        }
    }
    if c.ticks_cut_in_truth > 0 {
        println!(
            "  warning    {} ticks had more than {} contact points touching: the truth and the log \
             carry the first {} (in pair order), so the capture metrics and the Foxglove arrows \
             miss the rest (the physics has them all); declare fewer pairs or use model = \"point\"",
            c.ticks_cut_in_truth,
            spacehil_interface::MAX_CONTACTS,
            spacehil_interface::MAX_CONTACTS
        );
    }
    println!(
        "  disturbance to the servicer: impulse {:.3} N s, angular impulse {:.3} N m s \
         about the base CoM; base rate changed by {:.4} deg/s at most",
        c.impulse_n_s, c.angular_impulse_n_m_s, c.base_rate_change_deg_s
    );
    println!(
        "  target pushed to {:.2} mm/s by contact",
        c.target_speed_m_s * 1e3
    );
}

/// The adaptive integrator's statistics: steps, rejections, the extreme steps and the
/// end-effector's estimated error.
fn print_integration(i: &IntegrationSummary) {
    println!(
        "  integrator {}: {} steps ({} rejected), {} derivative evaluations, steps {:.3} to {:.3} ms (the smallest at {:.3} s)",
        i.method,
        i.steps,
        i.rejected,
        i.evaluations,
        i.smallest_step_s * 1e3,
        i.largest_step_s * 1e3,
        i.smallest_step_at_s
    );
    if i.forced > 0 {
        println!(
            "             warning: {} steps at the smallest step (1 us) were beyond the tolerance: \
             the scenario is stiffer than an explicit step can follow there (raise \
             run.tolerance, or integrator = \"rk4\" with a small dt_ns)",
            i.forced
        );
    }
    if i.fixed_periods > 0 {
        println!(
            "             {} control periods at the fixed step (contact near)",
            i.fixed_periods
        );
    }
    println!(
        "             end-effector error estimate {:.1e} m, {:.1e} rad (its order: README, Integration)",
        i.ee_error_estimate_m, i.ee_error_estimate_rad
    );
    if let Some(r) = &i.reference {
        println!(
            "             against the reference at a tenth of the tolerance: {:.1e} m, {:.1e} rad at the end, {:.1e} m, {:.1e} rad at most",
            r.end_m, r.end_rad, r.largest_m, r.largest_rad
        );
    }
}
