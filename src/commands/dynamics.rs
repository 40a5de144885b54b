//! `spacehil dynamics`: every kinematic and dynamic quantity at one state, as JSON.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use nalgebra::{DMatrix, DVector, Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde_json::{json, Map, Value};
use spacehil_multibody as mb;

/// The inputs read from a state file.
pub struct StateInput {
    pub q: mb::Configuration,
    pub u: mb::GenVelocity,
    pub tau: mb::GenForce,
    pub udot: mb::GenAcceleration,
}

const KEYS: [&str; 9] = [
    "R0",
    "quat_wxyz",
    "r0",
    "qm",
    "u0",
    "um",
    "tau",
    "udot_id",
    "base_link_origin",
];

fn numbers(
    file: &str,
    obj: &Map<String, Value>,
    key: &str,
    len: usize,
    what: &str,
) -> Result<Option<Vec<f64>>> {
    let Some(v) = obj.get(key) else {
        return Ok(None);
    };
    let arr = v.as_array().ok_or_else(|| {
        anyhow!("{file}: key \"{key}\": expected an array of {len} numbers ({what})")
    })?;
    if arr.len() != len {
        bail!(
            "{file}: key \"{key}\": expected {len} numbers ({what}), got {}",
            arr.len()
        );
    }
    arr.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64().filter(|f| f.is_finite()).ok_or_else(|| {
                anyhow!("{file}: key \"{key}\"[{i}]: expected a finite number, got {x}")
            })
        })
        .collect::<Result<Vec<f64>>>()
        .map(Some)
}

fn required(v: Option<Vec<f64>>, file: &str, key: &str) -> Result<Vec<f64>> {
    v.ok_or_else(|| anyhow!("{file}: missing key \"{key}\""))
}

/// Reads and validates a state file against the model.
pub fn read_state(model: &mb::Model, path: &Path) -> Result<StateInput> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{file}: cannot read the state file"))?;
    let value: Value = serde_json::from_str(&text)
        .map_err(|e| anyhow!("{file}:{}: not valid JSON: {e}", e.line()))?;
    let obj = value.as_object().ok_or_else(|| {
        anyhow!("{file}: expected a JSON object with keys R0 or quat_wxyz, r0, qm, u0, um")
    })?;
    for k in obj.keys() {
        if !KEYS.contains(&k.as_str()) {
            bail!(
                "{file}: unknown key \"{k}\"; expected one of {}",
                KEYS.join(", ")
            );
        }
    }
    let n = model.n_joints();
    let order = model.joint_names().collect::<Vec<_>>().join(", ");
    let joint_what = format!("joint order: {order}");
    let rot = match (obj.get("R0"), obj.get("quat_wxyz")) {
        (Some(r), _) => {
            let rows = r
                .as_array()
                .filter(|a| a.len() == 3)
                .ok_or_else(|| anyhow!("{file}: key \"R0\": expected 3 rows of 3 numbers"))?;
            let mut m = Matrix3::zeros();
            for (i, row) in rows.iter().enumerate() {
                let row = row.as_array().filter(|a| a.len() == 3).ok_or_else(|| {
                    anyhow!("{file}: key \"R0\"[{i}]: expected a row of 3 numbers")
                })?;
                for (j, x) in row.iter().enumerate() {
                    m[(i, j)] = x.as_f64().filter(|f| f.is_finite()).ok_or_else(|| {
                        anyhow!("{file}: key \"R0\"[{i}][{j}]: expected a finite number, got {x}")
                    })?;
                }
            }
            let ortho = (m * m.transpose() - Matrix3::identity()).amax();
            if ortho > 1e-9 || m.determinant() <= 0.0 {
                bail!(
                    "{file}: key \"R0\": not a rotation matrix (|R R^T - I| = {ortho:.3e}, det = {:.6}); \
                     expected an orthonormal matrix with det +1",
                    m.determinant()
                );
            }
            m
        }
        (None, Some(_)) => {
            let q = required(
                numbers(&file, obj, "quat_wxyz", 4, "w, x, y, z")?,
                &file,
                "quat_wxyz",
            )?;
            let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > 1e-9 {
                bail!("{file}: key \"quat_wxyz\": norm is {norm}; expected a unit quaternion");
            }
            UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
                .to_rotation_matrix()
                .into_inner()
        }
        (None, None) => {
            bail!("{file}: missing key \"R0\" (or \"quat_wxyz\") for the base attitude")
        }
    };
    let r0 = required(numbers(&file, obj, "r0", 3, "base CoM in I")?, &file, "r0")?;
    let qm = required(numbers(&file, obj, "qm", n, &joint_what)?, &file, "qm")?;
    let u0 = required(
        numbers(&file, obj, "u0", 6, "omega_B; r0_dot_I")?,
        &file,
        "u0",
    )?;
    let um = required(numbers(&file, obj, "um", n, &joint_what)?, &file, "um")?;
    let tau =
        numbers(&file, obj, "tau", 6 + n, "n_B; f_I; joint efforts")?.unwrap_or(vec![0.0; 6 + n]);
    let udot = numbers(&file, obj, "udot_id", 6 + n, "u_dot for inverse dynamics")?
        .unwrap_or(vec![0.0; 6 + n]);
    numbers(&file, obj, "base_link_origin", 3, "informative, ignored")?;
    let mut u = u0;
    u.extend(um);
    Ok(StateInput {
        q: mb::Configuration {
            base_com_inertial: Vector3::from_column_slice(&r0),
            rot_base_to_inertial: rot,
            joint_positions: DVector::from_vec(qm),
        },
        u: mb::GenVelocity::from_slice(&u),
        tau: mb::GenForce::from_slice(&tau),
        udot: mb::GenAcceleration::from_slice(&udot),
    })
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::from(
        (0..m.nrows())
            .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect::<Vec<f64>>())
            .collect::<Vec<_>>(),
    )
}

fn rows3(m: &Matrix3<f64>) -> Value {
    Value::from(
        (0..3)
            .map(|r| vec![m[(r, 0)], m[(r, 1)], m[(r, 2)]])
            .collect::<Vec<_>>(),
    )
}

fn twist(t: &mb::spatial::Motion) -> Vec<f64> {
    t.ang.iter().chain(t.lin.iter()).copied().collect()
}

pub fn run(urdf: &Path, state: &Path, jacobian_links: &[String]) -> Result<()> {
    let m = mb::Model::from_urdf_file(urdf)?;
    let s = read_state(&m, state)?;
    for name in jacobian_links {
        if m.link_id(name).is_none() {
            let known: Vec<&str> = m.links().iter().map(|l| l.name.as_str()).collect();
            bail!(
                "--link {name}: no such link; links are {}",
                known.join(", ")
            );
        }
    }
    let mut d = mb::Data::new(&m);
    let all = mb::quantities(&m, &mut d, &s.q, &s.u, &s.tau, &s.udot);
    let mom = &all.momentum;
    mb::forward_kinematics(&m, &mut d, &s.q);
    mb::velocities(&m, &mut d, &s.u);
    let mut links = Map::new();
    let mut jac = DMatrix::zeros(6, m.n_dof());
    for (i, l) in m.links().iter().enumerate() {
        let id = mb::LinkId(i);
        let (rot, pos) = mb::link_pose(&m, &d, id);
        let mut entry = json!({
            "position": pos.as_slice(),
            "R": rows3(&rot),
            "twist": twist(&mb::link_twist(&m, &d, id)),
            "com": mb::link_com(&m, &d, id).as_slice(),
            "com_twist": twist(&mb::link_com_twist(&m, &d, id)),
        });
        if jacobian_links.contains(&l.name) {
            mb::link_jacobian(&m, &d, id, &mut jac);
            entry["J"] = rows(&jac);
        }
        links.insert(l.name.clone(), entry);
    }
    let out = json!({
        "joint_order": m.joint_names().collect::<Vec<_>>(),
        "H": rows(&all.h),
        "C": rows(&all.c),
        "C_u": all.c_u,
        "udot_fd": all.udot_fd,
        "tau_id": all.tau_id,
        "kinetic_energy": mom.kinetic_energy,
        "momentum": {"P": mom.linear.as_slice(), "L": mom.angular_about_origin.as_slice()},
        "system_com": mom.com.as_slice(),
        "links": links,
    });
    println!("{}", serde_json::to_string(&out)?);
    Ok(())
}
