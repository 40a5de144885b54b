//! `spacehil model`: the kinematic tree of a URDF.

use std::path::Path;

use anyhow::Result;
use serde_json::json;
use spacehil_multibody::Model;

pub fn run(urdf: &Path, as_json: bool) -> Result<()> {
    let m = Model::from_urdf_file(urdf)?;
    if as_json {
        let links: Vec<_> = m
            .links()
            .iter()
            .map(|l| {
                json!({
                    "name": l.name,
                    "parent": l.parent.map(|p| m.link(p).name.clone()),
                    "joint": l.parent_joint,
                    "joint_type": if l.parent.is_some() { Some(l.joint_type.as_str()) } else { None },
                    "mass": l.mass,
                    "com": l.com_in_link.as_slice(),
                })
            })
            .collect();
        let joints: Vec<_> = m
            .joints()
            .iter()
            .enumerate()
            .map(|(i, j)| {
                json!({
                    "index": i,
                    "name": j.name,
                    "type": j.joint_type.as_str(),
                    "axis": j.axis.as_slice(),
                    "parent": m.link(j.parent_link).name,
                    "child": m.link(j.child_link).name,
                    "lower": finite(j.limits.lower),
                    "upper": finite(j.limits.upper),
                    "effort": finite(j.limits.effort),
                    "velocity": finite(j.limits.velocity),
                    "armature": j.armature,
                })
            })
            .collect();
        let out = json!({
            "name": m.name(),
            "base": m.base().name,
            "n_joints": m.n_joints(),
            "n_dof": m.n_dof(),
            "total_mass": m.total_mass(),
            "joint_order": m.joint_names().collect::<Vec<_>>(),
            "links": links,
            "joints": joints,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "robot \"{}\": {} links, {} joint coordinates, 6 + {} = {} DOF (floating base), total mass {:.6} kg",
        m.name(),
        m.links().len(),
        m.n_joints(),
        m.n_joints(),
        m.n_dof(),
        m.total_mass()
    );
    println!();
    println!("tree (depth-first from the base, children in URDF order):");
    for (i, l) in m.links().iter().enumerate() {
        let depth = depth_of(&m, i);
        let indent = "  ".repeat(depth);
        let joint = match (&l.parent_joint, l.joint) {
            (None, _) => "floating base, 6 DOF".to_string(),
            (Some(j), Some(id)) => {
                let jt = m.joint(id);
                format!(
                    "<- {j} ({}, axis [{:.4}, {:.4}, {:.4}], q[{}])",
                    jt.joint_type.as_str(),
                    jt.axis.x,
                    jt.axis.y,
                    jt.axis.z,
                    id.0
                )
            }
            (Some(j), None) => format!("<- {j} (fixed)"),
        };
        println!("  {indent}{}  {:.4} kg  {joint}", l.name, l.mass);
    }
    println!();
    println!("joint order (qm, um, taum):");
    for (i, j) in m.joints().iter().enumerate() {
        println!(
            "  {i:>2}  {:<20} {:<10} limits [{}, {}]  effort {}  velocity {}",
            j.name,
            j.joint_type.as_str(),
            j.limits.lower,
            j.limits.upper,
            j.limits.effort,
            j.limits.velocity
        );
        if j.armature > 0.0 {
            println!("      armature (reflected rotor inertia) {}", j.armature);
        }
    }
    Ok(())
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn depth_of(m: &Model, mut i: usize) -> usize {
    let mut d = 0;
    while let Some(p) = m.links()[i].parent {
        i = p.0;
        d += 1;
    }
    d
}
