//! The Foxglove view of a run: every URDF link frame, the target, the capture frame and
//! the desired end-effector pose as `foxglove.FrameTransforms` (parent frame `O`), and the
//! robot's visual geometry, the target cylinder and axes for both frames as a
//! `foxglove.SceneUpdate` whose entities are locked to those frames.

use std::path::Path;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use spacehil_config::Scenario;
use spacehil_interface::{Truth, CONTACT_BODY_TARGET, MAX_CONTACTS};
use spacehil_multibody::{self as mb, Configuration, Data, LinkId, Model};

use crate::error::RecordError;
use crate::json::Json;

/// The root frame: the simulation frame O (in free fall where the target's CoM starts,
/// inertial axes).
pub const ROOT_FRAME: &str = "O";
pub const TARGET_FRAME: &str = "target";
pub const CAPTURE_FRAME: &str = "capture";
pub const DESIRED_FRAME: &str = "ee_desired";

/// Builds the visualisation messages of one run.
pub struct Scene {
    model: Model,
    data: Data,
    q: Configuration,
    links: Vec<(LinkId, String)>,
    capture_position_t: [f64; 3],
    capture_q_t: [f64; 4],
    /// The fingers' links (`[gnc.grasp]`): their contacts drawn apart, and the grasp.
    fingers: Vec<u32>,
    /// The SceneUpdate without its timestamps: entities, in order.
    entities: Vec<Entity>,
    json: Json,
    /// Warnings met while building (a mesh that could not be read, say).
    pub warnings: Vec<String>,
}

/// One visual primitive in a frame.
#[derive(Clone, Debug)]
enum Shape {
    Cube([f64; 3]),
    Cylinder {
        diameter: f64,
        length: f64,
    },
    Sphere(f64),
    Model {
        media_type: String,
        data_b64: String,
        scale: [f64; 3],
    },
    Arrow {
        length: f64,
        diameter: f64,
    },
}

#[derive(Clone, Debug)]
struct Primitive {
    position: [f64; 3],
    q: [f64; 4],
    shape: Shape,
    color: [f64; 4],
    /// A mesh drawn in `color` rather than its own (to make it see-through).
    override_color: bool,
}

#[derive(Clone, Debug)]
struct Entity {
    id: String,
    frame: String,
    primitives: Vec<Primitive>,
}

fn quat_xyzw(r: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    [q.i, q.j, q.k, q.w]
}

fn rpy_quat(rpy: [f64; 3]) -> [f64; 4] {
    let q = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
    [q.i, q.j, q.k, q.w]
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                out.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The colours of a frame's x, y, z arrows: red, green, blue.
const RGB: [[f64; 4]; 3] = [
    [1.0, 0.2, 0.2, 1.0],
    [0.2, 0.9, 0.2, 1.0],
    [0.2, 0.4, 1.0, 1.0],
];
/// The grasp's axes, told apart from every other frame's: magenta, yellow, cyan.
const GRASP_COLOURS: [[f64; 4]; 3] = [
    [1.0, 0.2, 0.9, 1.0],
    [1.0, 0.9, 0.1, 1.0],
    [0.1, 0.95, 0.95, 1.0],
];
/// The opacity of what contact arrows would hide in (the end-effector, the fingers, the
/// target's features) in a scenario with `[contact]`.
pub const SEE_THROUGH_ALPHA: f64 = 0.4;

/// Arrows along x, y, z of a frame, coloured `colours`.
fn axes(length: f64, colours: [[f64; 4]; 3]) -> Vec<Primitive> {
    let h = std::f64::consts::FRAC_PI_2;
    [[0.0, 0.0, 0.0], [0.0, 0.0, h], [0.0, -h, 0.0]]
        .into_iter()
        .zip(colours)
        .map(|(rpy, color)| Primitive {
            position: [0.0; 3],
            q: rpy_quat(rpy),
            shape: Shape::Arrow {
                length,
                diameter: length * 0.06,
            },
            color,
            override_color: false,
        })
        .collect()
}

/// Makes the primitives of `entity` see-through (at most [`SEE_THROUGH_ALPHA`] opaque).
fn see_through(entity: &mut Entity) {
    for p in &mut entity.primitives {
        p.color[3] = p.color[3].min(SEE_THROUGH_ALPHA);
        if let Shape::Model { .. } = p.shape {
            p.override_color = true;
        }
    }
}

fn mesh_media_type(file: &str) -> Option<&'static str> {
    let ext = Path::new(file).extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "stl" => Some("model/stl"),
        "obj" => Some("model/obj"),
        "dae" => Some("model/vnd.collada+xml"),
        "glb" => Some("model/gltf-binary"),
        _ => None,
    }
}

fn link_entities(urdf: &Path, warnings: &mut Vec<String>) -> Result<Vec<Entity>, String> {
    let robot =
        urdf_rs::read_file(urdf).map_err(|e| format!("{}: cannot read: {e}", urdf.display()))?;
    let dir = urdf.parent().unwrap_or(Path::new("."));
    let named_color = |name: &str| {
        robot
            .materials
            .iter()
            .find(|m| m.name == name)
            .and_then(|m| m.color.as_ref())
            .map(|c| c.rgba.0)
    };
    let mut entities = Vec::new();
    for link in &robot.links {
        let mut primitives = Vec::new();
        for v in &link.visual {
            let color = v
                .material
                .as_ref()
                .and_then(|m| {
                    m.color
                        .as_ref()
                        .map(|c| c.rgba.0)
                        .or_else(|| named_color(&m.name))
                })
                .unwrap_or([0.7, 0.7, 0.75, 1.0]);
            let shape = match &v.geometry {
                urdf_rs::Geometry::Box { size } => Shape::Cube(size.0),
                urdf_rs::Geometry::Cylinder { radius, length }
                | urdf_rs::Geometry::Capsule { radius, length } => Shape::Cylinder {
                    diameter: 2.0 * radius,
                    length: *length,
                },
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere(2.0 * radius),
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let media = mesh_media_type(filename);
                    let read = spacehil_multibody::asset_path(dir, filename)
                        .map_err(|e| e.to_string())
                        .and_then(|p| {
                            std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))
                        });
                    match (read, media) {
                        (Ok(bytes), Some(media_type)) => Shape::Model {
                            media_type: media_type.to_string(),
                            data_b64: base64(&bytes),
                            scale: scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]),
                        },
                        (Err(e), _) => {
                            warnings.push(format!("link {}: mesh not shown: {e}", link.name));
                            continue;
                        }
                        (_, None) => {
                            warnings.push(format!(
                                "link {}: mesh {filename} not shown: expected .stl, .obj, .dae or .glb",
                                link.name
                            ));
                            continue;
                        }
                    }
                }
            };
            primitives.push(Primitive {
                position: v.origin.xyz.0,
                q: rpy_quat(v.origin.rpy.0),
                shape,
                color,
                override_color: false,
            });
        }
        if !primitives.is_empty() {
            entities.push(Entity {
                id: format!("link/{}", link.name),
                frame: link.name.clone(),
                primitives,
            });
        }
    }
    Ok(entities)
}

/// The target's collision features (`[[target.features]]`) as visuals.
fn feature_primitives(scenario: &Scenario, warnings: &mut Vec<String>) -> Vec<Primitive> {
    use spacehil_config::ShapeKind;
    let mut out = Vec::new();
    for f in &scenario.spec.target.features {
        let shape = match f.shape {
            ShapeKind::Box => Shape::Cube(f.size_m.unwrap_or([0.0; 3])),
            ShapeKind::Cylinder => Shape::Cylinder {
                diameter: 2.0 * f.radius_m.unwrap_or(0.0),
                length: f.length_m.unwrap_or(0.0),
            },
            ShapeKind::Sphere => Shape::Sphere(2.0 * f.radius_m.unwrap_or(0.0)),
            ShapeKind::Mesh => {
                let file = f.mesh.clone().unwrap_or_default();
                let dir = scenario.path.parent().unwrap_or(Path::new("."));
                let read = spacehil_multibody::asset_path(dir, &file)
                    .map_err(|e| e.to_string())
                    .and_then(|p| std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display())));
                match (read, mesh_media_type(&file)) {
                    (Ok(bytes), Some(media_type)) => Shape::Model {
                        media_type: media_type.to_string(),
                        data_b64: base64(&bytes),
                        scale: f.scale,
                    },
                    _ => {
                        warnings.push(format!("target feature {}: mesh {file} not shown", f.name));
                        continue;
                    }
                }
            }
        };
        let deg = f.rpy_deg.map(f64::to_radians);
        out.push(Primitive {
            position: f.position_m,
            q: rpy_quat(deg),
            shape,
            color: [0.55, 0.4, 0.15, 1.0],
            override_color: false,
        });
    }
    out
}

impl Scene {
    /// The scene of `scenario`'s robot and target.
    pub fn new(scenario: &Scenario) -> Result<Scene, RecordError> {
        let model = Model::from_urdf_file(&scenario.robot_path)
            .map_err(|e| RecordError::Scene(e.to_string()))?;
        let mut warnings = Vec::new();
        let mut entities =
            link_entities(&scenario.robot_path, &mut warnings).map_err(RecordError::Scene)?;
        let tgt = &scenario.spec.target;
        let cap = &tgt.capture;
        let deg = |v: [f64; 3]| [v[0].to_radians(), v[1].to_radians(), v[2].to_radians()];
        let capture_q_t = rpy_quat(deg(cap.rpy_deg));
        entities.push(Entity {
            id: "target".into(),
            frame: TARGET_FRAME.into(),
            primitives: vec![Primitive {
                position: [0.0; 3],
                q: [0.0, 0.0, 0.0, 1.0],
                shape: Shape::Cylinder {
                    diameter: 2.0 * tgt.radius_m,
                    length: tgt.length_m,
                },
                color: [0.85, 0.65, 0.2, 0.8],
                override_color: false,
            }],
        });
        entities.push(Entity {
            id: "target_features".into(),
            frame: TARGET_FRAME.into(),
            primitives: feature_primitives(scenario, &mut warnings),
        });
        let size = tgt.radius_m.max(0.2) * 0.5;
        entities.push(Entity {
            id: "capture".into(),
            frame: CAPTURE_FRAME.into(),
            primitives: axes(size, RGB),
        });
        entities.push(Entity {
            id: "ee_desired".into(),
            frame: DESIRED_FRAME.into(),
            primitives: axes(size * 0.6, RGB),
        });
        let links = model
            .links()
            .iter()
            .enumerate()
            .map(|(i, l)| (LinkId(i), l.name.clone()))
            .collect();
        let fingers = scenario
            .spec
            .gnc
            .grasp
            .iter()
            .flat_map(|g| &g.fingers)
            .filter_map(|name| Some(model.joint(model.joint_id(name)?).child_link.0 as u32))
            .collect::<Vec<u32>>();
        if scenario.spec.contact.is_some() {
            // Contact arrows have their heads at the contact point: inside what touches.
            let ee = scenario
                .spec
                .servicer
                .end_effector
                .as_deref()
                .unwrap_or("ee_link");
            let mut clear = vec!["target_features".to_string(), format!("link/{ee}")];
            for &f in &fingers {
                clear.push(format!("link/{}", model.link(LinkId(f as usize)).name));
            }
            for e in entities.iter_mut().filter(|e| clear.contains(&e.id)) {
                see_through(e);
            }
        }
        Ok(Scene {
            data: Data::new(&model),
            q: Configuration::neutral(&model),
            model,
            links,
            capture_position_t: cap.position_m,
            capture_q_t,
            fingers,
            entities,
            json: Json::default(),
            warnings,
        })
    }

    fn transform(&mut self, t_ns: i64, parent: &str, child: &str, p: [f64; 3], q: [f64; 4]) {
        let j = &mut self.json;
        j.open();
        j.time("timestamp", t_ns);
        j.string("parent_frame_id", parent);
        j.string("child_frame_id", child);
        j.vec3("translation", p);
        j.quat("rotation", q);
        j.close();
    }

    /// `foxglove.FrameTransforms` JSON for a Truth sample at `t_ns`.
    pub fn frame_transforms(&mut self, truth: &Truth, t_ns: i64) -> &[u8] {
        let n = truth.header.n as usize;
        let qb = truth.base_q_b_to_o;
        let rot =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qb[3], qb[0], qb[1], qb[2]));
        self.q.rot_base_to_inertial = *rot.to_rotation_matrix().matrix();
        self.q.base_com_inertial = Vector3::from(truth.base_position_o);
        let m = self.q.joint_positions.len().min(n);
        self.q.joint_positions.as_mut_slice()[..m].copy_from_slice(&truth.joint_position[..m]);
        mb::forward_kinematics(&self.model, &mut self.data, &self.q);
        self.json.clear();
        self.json.open();
        self.json.array_key("transforms");
        self.transform(
            t_ns,
            ROOT_FRAME,
            TARGET_FRAME,
            truth.target_position_o,
            truth.target_q_t_to_o,
        );
        let (cp, cq) = (self.capture_position_t, self.capture_q_t);
        self.transform(t_ns, TARGET_FRAME, CAPTURE_FRAME, cp, cq);
        let (dp, dq) = (truth.ee_desired_position_o, truth.ee_desired_q_to_o);
        self.transform(t_ns, ROOT_FRAME, DESIRED_FRAME, dp, dq);
        for i in 0..self.links.len() {
            let (r, p) = mb::link_pose(&self.model, &self.data, self.links[i].0);
            let q = quat_xyzw(&r);
            let name = std::mem::take(&mut self.links[i].1);
            self.transform(t_ns, ROOT_FRAME, &name, [p.x, p.y, p.z], q);
            self.links[i].1 = name;
        }
        self.json.close_array();
        self.json.close();
        self.json.buf.as_bytes()
    }

    /// `foxglove.SceneUpdate` JSON of every entity, stamped `t_ns`.
    pub fn scene_update(&mut self, t_ns: i64) -> &[u8] {
        write_update(&mut self.json, &self.entities, t_ns, 0, true)
    }

    /// `foxglove.SceneUpdate` JSON of the contact forces of a Truth sample (None when
    /// nothing touches): an arrow per contact in O along the force on body b, its head at
    /// the contact point (it pushes b; the shaft stands out of a), red, 10 cm per newton (10
    /// cm to 1 m long, 2.5 cm thick, so that it shows beyond the touching bodies); a finger's
    /// green, 1 cm per newton (5 to 50 cm, 1 cm thick). While every finger touches the
    /// target, the grasp's axes too: at the mean of the fingers' contact points, along the
    /// end-effector's. All live `lifetime_ns`, so they vanish when contact ends.
    pub fn contact_update(&mut self, truth: &Truth, t_ns: i64, lifetime_ns: i64) -> Option<&[u8]> {
        let n = (truth.n_contacts as usize).min(MAX_CONTACTS);
        if n == 0 {
            return None;
        }
        let mut primitives = Vec::with_capacity(n);
        let mut touching = vec![false; self.fingers.len()];
        let (mut grasp_sum, mut grasp_n) = (Vector3::zeros(), 0.0);
        for i in 0..n {
            let f = Vector3::from_column_slice(&truth.contact_force_o[3 * i..3 * i + 3]);
            let p = Vector3::from_column_slice(&truth.contact_point_o[3 * i..3 * i + 3]);
            let finger = self.fingers.iter().position(|&l| {
                truth.contact_body_b[i] == CONTACT_BODY_TARGET && truth.contact_body_a[i] == l
            });
            if let Some(k) = finger {
                touching[k] = true;
                grasp_sum += p;
                grasp_n += 1.0;
            }
            let magnitude = f.norm();
            if magnitude == 0.0 {
                continue;
            }
            let q = UnitQuaternion::rotation_between(&Vector3::x(), &f).unwrap_or_else(|| {
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
            });
            let (length, diameter, color) = match finger {
                None => (
                    (0.1 * magnitude).clamp(0.1, 1.0),
                    0.025,
                    [1.0, 0.15, 0.0, 1.0],
                ),
                Some(_) => (
                    (0.01 * magnitude).clamp(0.05, 0.5),
                    0.01,
                    [0.1, 0.8, 0.25, 1.0],
                ),
            };
            let tail = p - f * (length / magnitude);
            primitives.push(Primitive {
                position: [tail.x, tail.y, tail.z],
                q: [q.i, q.j, q.k, q.w],
                shape: Shape::Arrow { length, diameter },
                color,
                override_color: false,
            });
        }
        let mut entities = vec![Entity {
            id: "contact_forces".into(),
            frame: ROOT_FRAME.into(),
            primitives,
        }];
        if !touching.is_empty() && touching.iter().all(|&t| t) {
            let centre = grasp_sum / grasp_n;
            let q = truth.ee_q_to_o;
            let ee =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
            let mut grasp = axes(0.2, GRASP_COLOURS);
            for a in &mut grasp {
                let qa = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    a.q[3], a.q[0], a.q[1], a.q[2],
                ));
                let r = ee * qa;
                a.q = [r.i, r.j, r.k, r.w];
                a.position = [centre.x, centre.y, centre.z];
            }
            entities.push(Entity {
                id: "grasp".into(),
                frame: ROOT_FRAME.into(),
                primitives: grasp,
            });
        }
        Some(write_update(
            &mut self.json,
            &entities,
            t_ns,
            lifetime_ns,
            false,
        ))
    }

    /// The frames the transforms name, root first.
    pub fn frames(&self) -> Vec<String> {
        let mut f = vec![
            ROOT_FRAME.to_string(),
            TARGET_FRAME.into(),
            CAPTURE_FRAME.into(),
            DESIRED_FRAME.into(),
        ];
        f.extend(self.links.iter().map(|(_, n)| n.clone()));
        f
    }
}

/// A `foxglove.SceneUpdate` of `entities` (no deletions), into `j`.
fn write_update<'a>(
    j: &'a mut Json,
    entities: &[Entity],
    t_ns: i64,
    lifetime_ns: i64,
    frame_locked: bool,
) -> &'a [u8] {
    j.clear();
    j.open();
    j.array_key("deletions");
    j.close_array();
    j.array_key("entities");
    for e in entities {
        write_entity(j, e, t_ns, lifetime_ns, frame_locked);
    }
    j.close_array();
    j.close();
    j.buf.as_bytes()
}

/// One `foxglove.SceneEntity`.
fn write_entity(j: &mut Json, e: &Entity, t_ns: i64, lifetime_ns: i64, frame_locked: bool) {
    j.open();
    j.time("timestamp", t_ns);
    j.string("frame_id", &e.frame);
    j.string("id", &e.id);
    j.time("lifetime", lifetime_ns);
    j.bool("frame_locked", frame_locked);
    j.array_key("metadata");
    j.close_array();
    for kind in ["arrows", "cubes", "spheres", "cylinders", "models"] {
        j.array_key(kind);
        for p in &e.primitives {
            let matches = matches!(
                (kind, &p.shape),
                ("arrows", Shape::Arrow { .. })
                    | ("cubes", Shape::Cube(_))
                    | ("spheres", Shape::Sphere(_))
                    | ("cylinders", Shape::Cylinder { .. })
                    | ("models", Shape::Model { .. })
            );
            if !matches {
                continue;
            }
            j.open();
            j.pose(p.position, p.q);
            match &p.shape {
                Shape::Cube(s) => j.vec3("size", *s),
                Shape::Sphere(d) => j.vec3("size", [*d; 3]),
                Shape::Cylinder { diameter, length } => {
                    j.vec3("size", [*diameter, *diameter, *length]);
                    j.num("bottom_scale", 1.0);
                    j.num("top_scale", 1.0);
                }
                Shape::Arrow { length, diameter } => {
                    j.num("shaft_length", length * 0.8);
                    j.num("shaft_diameter", *diameter);
                    j.num("head_length", length * 0.2);
                    j.num("head_diameter", diameter * 2.0);
                }
                Shape::Model {
                    media_type,
                    data_b64,
                    scale,
                } => {
                    j.vec3("scale", *scale);
                    j.bool("override_color", p.override_color);
                    j.string("url", "");
                    j.string("media_type", media_type);
                    j.string("data", data_b64);
                }
            }
            j.color("color", p.color);
            j.close();
        }
        j.close_array();
    }
    j.close();
}

#[cfg(test)]
mod tests {
    use super::base64;

    #[test]
    fn base64_pads() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }
}
