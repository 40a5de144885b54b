//! `spacehil check`: validate a scenario and its robot, and say what it sets up.

use std::path::Path;

use anyhow::Result;
use spacehil_config::Scenario;
use spacehil_plant::Plant;

use super::human::{duration_ns, significant};

pub fn run(path: &Path) -> Result<()> {
    let s = Scenario::from_file(path)?;
    let plant = Plant::new(&s)?;
    // The flight software too: its own robot and its [gnc] table.
    let gnc = spacehil_gnc::Gnc::new(&s).map_err(|e| anyhow::anyhow!("gnc: {e}"))?;
    let r = &s.spec.run;
    let m = plant.robot();
    println!("{}: ok", path.display());
    println!(
        "  robot      {} ({}): {} joints, {:.1} kg",
        s.robot_path.display(),
        m.name(),
        m.n_joints(),
        m.total_mass()
    );
    println!(
        "  time       plant step {}, control period {} ({} steps), {} s = {} ticks, seed {}",
        duration_ns(r.dt_ns),
        duration_ns(r.control_period_ns),
        s.steps_per_control(),
        significant(r.duration_s, 6),
        s.control_ticks(),
        r.seed
    );
    print_flex(&plant);
    print_integrator(&plant, r);
    println!("  gnc        {}", gnc.describe());
    let tr = plant.truth();
    println!(
        "  orbit      radius {:.1} km, rate {:.4e} rad/s, orbital dynamics {}",
        tr.orbit_radius_m * 1e-3,
        tr.orbit_theta_rate_rad_s,
        if s.spec.orbit.dynamics { "on" } else { "off" }
    );
    println!(
        "  servicer   base at [{:.3}, {:.3}, {:.3}] m, end-effector at [{:.3}, {:.3}, {:.3}] m (frame O)",
        tr.base_position_o[0],
        tr.base_position_o[1],
        tr.base_position_o[2],
        tr.ee_position_o[0],
        tr.ee_position_o[1],
        tr.ee_position_o[2]
    );
    let rate: Vec<String> = tr
        .target_rate_t
        .iter()
        .map(|w| format!("{:.3}", w.to_degrees()))
        .collect();
    println!(
        "  target     {:.0} kg cylinder r {} m, L {} m, body rate [{}] deg/s",
        s.spec.target.mass_kg,
        significant(s.spec.target.radius_m, 4),
        significant(s.spec.target.length_m, 4),
        rate.join(", ")
    );
    if let (Some(c), Some(spec)) = (plant.contact(), &s.spec.contact) {
        println!(
            "  contact    {} shapes, {} body pairs ({} shape pairs), {} RK4 sub-steps near contact",
            c.shapes().len(),
            c.pair_names().len(),
            c.n_shape_pairs(),
            c.substeps()
        );
        let names: Vec<String> = c
            .pair_names()
            .iter()
            .map(|(a, b)| format!("{a}/{b}"))
            .collect();
        println!("             pairs: {}", names.join(", "));
        let l = &spec.law;
        let model = match spec.model {
            spacehil_config::ContactModel::Manifold => {
                "manifold: up to 4 points per pair, stick-slip friction"
            }
            spacehil_config::ContactModel::Point => {
                "point: one point per pair, regularised friction"
            }
        };
        println!("             model: {model}");
        println!(
            "             law: k {:.3e} N/m^{}, restitution {}, friction {} static / {} dynamic, v_c {} m/s",
            l.stiffness, l.exponent, l.restitution, l.friction_static, l.friction_dynamic,
            l.critical_velocity_m_s
        );
        if tr.n_contacts > 0 {
            println!(
                "             warning: {} contacts touch at t = 0 (the largest penetration is {:.1} mm); \
                 start the servicer clear of the target",
                tr.n_contacts,
                tr.contact_penetration_m[..tr.n_contacts as usize]
                    .iter()
                    .fold(0.0f64, |a, &b| a.max(b))
                    * 1e3
            );
        }
    }
    if let Some(g) = &s.spec.gnc.grasp {
        println!(
            "  capture    fingers {}: open at {} m, closing at {} m/s with at most {} N each \
             once the approach has ended",
            g.fingers.join(", "),
            g.open_m,
            g.close_speed_m_s,
            g.force_n
        );
        let sp = &s.spec.success;
        let mut wants = vec!["Eq. 7".to_string()];
        if sp.grasp_held {
            wants.push("the grasp held".into());
        }
        if let Some(r) = sp.stack_rate_deg_s {
            wants.push(format!("the stack below {r} deg/s at the end"));
        }
        println!("             success: {}", wants.join(", "));
    }
    if let Some(mc) = &s.spec.montecarlo {
        let runs = mc
            .runs
            .map(|n| format!("{n} runs"))
            .unwrap_or("runs from --runs".into());
        println!("  montecarlo {runs}; disperses:");
        for d in spacehil_config::DISPERSIONS {
            if mc.dispersions.contains_key(d.name) {
                println!("             {}: {}", d.name, d.varies);
            }
        }
    }
    Ok(())
}

/// Each flexible link: its beam and its first modes, as mounted and cantilevered.
fn print_flex(plant: &Plant) {
    for l in plant.flex_links() {
        // The kinds of modes the link has (its elastic coordinates; 0 as mounted where
        // it has none).
        let has = l.mounted_rad_s.map(|w| w > 0.0);
        let hz = |w: &[f64; 4]| {
            let f = |i: usize| significant(w[i] / std::f64::consts::TAU, 4);
            let mut kinds = Vec::new();
            if has[0] || has[1] {
                kinds.push(format!("bending {} / {} Hz", f(0), f(1)));
            }
            if has[2] {
                kinds.push(format!("twist {} Hz", f(2)));
            }
            if has[3] {
                kinds.push(format!("stretch {} Hz", f(3)));
            }
            kinds.join(", ")
        };
        println!(
            "  flexible   {}: {:.3} m beam, {} elements, {:.2} kg/m",
            l.name, l.length_m, l.elements, l.mass_per_length_kg_m
        );
        println!(
            "             first modes as mounted (arm held): {}",
            hz(&l.mounted_rad_s)
        );
        println!(
            "             first modes of the beam alone, cantilevered: {}",
            hz(&l.cantilever_rad_s)
        );
    }
}

/// The integration method, with its tolerances or its damping.
fn print_integrator(plant: &Plant, r: &spacehil_config::RunSpec) {
    let method = match plant.integrator() {
        spacehil_config::Integrator::Rk4 => format!(
            "RK4 at a fixed {} ms",
            significant(r.dt_ns as f64 * 1e-6, 4)
        ),
        spacehil_config::Integrator::DormandPrince
        | spacehil_config::Integrator::BogackiShampine => {
            let t = &r.tolerance;
            let tol = |t: spacehil_config::Tolerance| format!("{:.0e} + {:.0e} |x|", t.abs, t.rel);
            format!(
                "{}, error within position {}, attitude {}, rate {} (RK4 at {} ms while contact is near)",
                plant.adaptive_name().unwrap_or("?"),
                tol(t.position),
                tol(t.attitude),
                tol(t.rate),
                significant(r.dt_ns as f64 * 1e-6, 4)
            )
        }
        spacehil_config::Integrator::GeneralizedAlpha => match r.rho_infinity {
            Some(rho) => format!("generalized-alpha (rho_infinity {})", significant(rho, 3)),
            None => "generalized-alpha (default rho_infinity)".to_string(),
        },
    };
    if plant.flex_links().is_empty() {
        println!("  integrator {method}");
    } else {
        println!(
            "  integrator {method} ({} elastic coordinates)",
            plant.elastic_joints().len()
        );
    }
}
