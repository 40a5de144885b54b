//! `spacehil bench contact`: the cost of contact in a plant step.

use super::*;

/// Plant step cost with contact: the capture scenario closing in early (approach from
/// 14 s at 5 cm/s, touching from ~17 s), in closed loop, against the same scenario
/// without `[contact]`, and touching with one point per pair (`model = "point"`).
pub fn contact(scenario: &Path, as_json: bool) -> Result<()> {
    let base = spacehil_config::Scenario::from_file(scenario)?;
    let substeps = match &base.spec.contact {
        Some(c) => c.substeps,
        None => anyhow::bail!(
            "{}: has no [contact] table to benchmark",
            scenario.display()
        ),
    };
    let mut overrides = std::collections::BTreeMap::new();
    if base.spec.target.capture.approach.is_some() {
        use spacehil_config::Override::Float;
        overrides.insert("target.capture.approach.start_s".to_string(), Float(14.0));
        overrides.insert("target.capture.approach.speed_m_s".to_string(), Float(0.05));
    }
    let with = base.with_overrides(&overrides)?;
    let n_pairs = spacehil_plant::Plant::new(&with)?
        .contact()
        .map_or(0, |c| c.n_shape_pairs());
    let without = spacehil_config::Scenario::from_str_at(&without_contact(&with.text), &with.path)?;
    // Touching from ~17 s; the free phase is 10 s .. 14 s, the same arm motion for both.
    let (free_with, touching) = closed_loop_steps(&with, 10.0, 22.0)?;
    let (free_without, _) = closed_loop_steps(&without, 10.0, 14.0)?;
    let point = spacehil_config::Scenario::from_str_at(&with_point_model(&with.text), &with.path)?;
    let (_, touching_point) = closed_loop_steps(&point, 10.0, 22.0)?;
    let periods = touching.len();
    let (a, b, c) = (median(free_without), median(free_with), median(touching));
    let periods_point = touching_point.len();
    let d = median(touching_point);
    if as_json {
        let out = json!({
            "substeps": substeps,
            "shape_pairs": n_pairs,
            "step_ns_no_contact_model": a,
            "step_ns_contact_model_apart": b,
            "step_ns_touching": c,
            "rk4_step_ns_touching": c / substeps as f64,
            "touching_periods": periods,
            "step_ns_touching_point_model": d,
            "touching_periods_point_model": periods_point,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "plant step in closed loop, {} ({n_pairs} shape pairs checked, {substeps} RK4 sub-steps while touching), median ns:",
            scenario.display()
        );
        println!("  without a contact model            {a:>9.0}");
        println!(
            "  with it, bodies apart              {b:>9.0}   ({:.2} x)",
            b / a
        );
        println!(
            "  touching ({} control periods)      {c:>9.0}   ({:.2} x; per RK4 sub-step {:.0} ns, {:.2} x)",
            periods,
            c / a,
            c / substeps as f64,
            c / substeps as f64 / a
        );
        println!(
            "  touching, one point per pair ({}) {d:>9.0}   ({:.2} x; manifolds cost {:.2} x this)",
            periods_point,
            d / a,
            c / d
        );
    }
    Ok(())
}
