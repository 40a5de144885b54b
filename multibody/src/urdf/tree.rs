//! The kinematic tree of a URDF: each joint's parent and child, one root, no cycles, and
//! the links in depth-first order (children in document order).

use std::collections::HashMap;

use super::check::{check_joint_kind, check_joint_values};
use super::{joint_err, link_err, Scan};
use crate::error::{ModelError, ModelErrorKind as K, Subject};

/// The links' tree, by URDF index.
pub(super) struct Tree {
    /// The joint whose child each link is (None for the root).
    pub(super) parent_joint_of: Vec<Option<usize>>,
    /// The root (base) link.
    pub(super) root: usize,
    /// Links in depth-first order from the root.
    pub(super) order: Vec<usize>,
}

impl Tree {
    pub(super) fn new(
        robot: &urdf_rs::Robot,
        scan: &Scan,
        link_index: &HashMap<&str, usize>,
    ) -> Result<Tree, ModelError> {
        let (parent_joint_of, children_of) = wire_joints(robot, scan, link_index)?;
        let root = one_root(robot, scan, &parent_joint_of, &children_of)?;
        let order = depth_first(robot, scan, link_index, &children_of, root)?;
        Ok(Tree {
            parent_joint_of,
            root,
            order,
        })
    }
}

/// Each link's parent joint and each link's child joints, checking every joint.
#[allow(clippy::type_complexity)]
fn wire_joints(
    robot: &urdf_rs::Robot,
    scan: &Scan,
    link_index: &HashMap<&str, usize>,
) -> Result<(Vec<Option<usize>>, Vec<Vec<usize>>), ModelError> {
    let mut parent_joint_of: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children_of: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        check_joint_kind(scan, j)?;
        let name = &j.name;
        let link = |end: &str, link: &str| {
            link_index.get(link).copied().ok_or_else(|| {
                joint_err(
                    scan,
                    K::UnknownLink,
                    name,
                    format!("{end} link \"{link}\" is not defined"),
                )
            })
        };
        let p = link("parent", &j.parent.link)?;
        let c = link("child", &j.child.link)?;
        check_joint_values(scan, j)?;
        if p == c {
            return Err(joint_err(
                scan,
                K::Cycle,
                name,
                format!("connects link \"{}\" to itself", j.parent.link),
            ));
        }
        if let Some(prev) = parent_joint_of[c] {
            return Err(link_err(
                scan,
                K::TwoParents,
                &j.child.link,
                format!(
                    "has two parent joints, \"{}\" and \"{}\"; a kinematic tree gives each link one parent",
                    robot.joints[prev].name, name
                ),
            ));
        }
        parent_joint_of[c] = Some(ji);
        children_of[p].push(ji);
    }
    Ok((parent_joint_of, children_of))
}

/// The one link without a parent joint.
fn one_root(
    robot: &urdf_rs::Robot,
    scan: &Scan,
    parent_joint_of: &[Option<usize>],
    children_of: &[Vec<usize>],
) -> Result<usize, ModelError> {
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint_of[i].is_none())
        .collect();
    if roots.is_empty() {
        return Err(ModelError::new(
            K::Cycle,
            Subject::Robot,
            "every link has a parent joint, so the joints form a cycle; expected one root (base) link",
        ));
    }
    if roots.len() > 1 {
        let connected: Vec<usize> = roots
            .iter()
            .copied()
            .filter(|&r| !children_of[r].is_empty())
            .collect();
        let isolated: Vec<usize> = roots
            .iter()
            .copied()
            .filter(|&r| children_of[r].is_empty())
            .collect();
        if connected.len() <= 1 {
            let l = &robot.links[isolated[if connected.is_empty() { 1 } else { 0 }]].name;
            return Err(link_err(
                scan,
                K::Unreachable,
                l,
                "is not connected to the tree by any joint; every link except the base must be \
                 the child of a joint",
            ));
        }
        let names: Vec<String> = roots
            .iter()
            .map(|&r| format!("\"{}\"", robot.links[r].name))
            .collect();
        return Err(link_err(
            scan,
            K::SeveralRoots,
            &robot.links[roots[1]].name,
            format!(
                "the robot has several root links ({}); expected one base link from which every \
                 other link hangs",
                names.join(", ")
            ),
        ));
    }
    Ok(roots[0])
}

/// The links in depth-first order from `root`; a link not reached lies on a cycle.
fn depth_first(
    robot: &urdf_rs::Robot,
    scan: &Scan,
    link_index: &HashMap<&str, usize>,
    children_of: &[Vec<usize>],
    root: usize,
) -> Result<Vec<usize>, ModelError> {
    let mut order: Vec<usize> = Vec::with_capacity(robot.links.len());
    let mut stack = vec![root];
    let mut seen = vec![false; robot.links.len()];
    while let Some(l) = stack.pop() {
        seen[l] = true;
        order.push(l);
        for &ji in children_of[l].iter().rev() {
            let c = link_index[robot.joints[ji].child.link.as_str()];
            stack.push(c);
        }
    }
    if let Some(u) = (0..robot.links.len()).find(|&i| !seen[i]) {
        return Err(link_err(
            scan,
            K::Cycle,
            &robot.links[u].name,
            "lies on a cycle of joints that does not reach the base; a kinematic tree has no cycles",
        ));
    }

    Ok(order)
}
