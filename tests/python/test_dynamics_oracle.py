"""`spacehil dynamics` against Pinocchio on random robots nobody here hand-checked:
several arms on the base, branches mid-chain, revolute / continuous / prismatic / fixed
joints, general axes, a base whose inertial frame is rotated and offset.

Pinocchio's free-flyer sits at the base_link origin with q = [p_L; quat_xyzw(R_L); qm] and
v = [v_L; omega_L] in the base_link frame (linear first). SPART's coordinates are
u = [omega_B; r0_dot_I; um] about the base CoM, with B the base inertial frame. The maps
between the two are written out below; every quantity must agree within 1e-9 of its scale.
"""

import json
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SPACEHIL_BIN", os.path.join(ROOT, "target", "release", "spacehil"))
REL = 1e-9


def rpy_matrix(r, p, y):
    return pin.rpy.rpyToMatrix(r, p, y)


def f3(v):
    return " ".join(repr(float(x)) for x in v)


def inertial(rng, mass, com_z=(0.0, 0.3)):
    a, b = rng.uniform(0.02, 0.5, 2)
    c = rng.uniform(abs(a - b) + 0.01, a + b)
    rot = rpy_matrix(*rng.uniform(-1.5, 1.5, 3))
    i = rot @ np.diag([a, b, c]) @ rot.T
    com = [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(*com_z)]
    rpy = rng.uniform(-0.5, 0.5, 3)
    mass, i = float(mass), [[float(x) for x in row] for row in i]
    return (
        f'<inertial><origin xyz="{f3(com)}" rpy="{f3(rpy)}"/><mass value="{mass!r}"/>'
        f'<inertia ixx="{i[0][0]!r}" ixy="{i[0][1]!r}" ixz="{i[0][2]!r}" iyy="{i[1][1]!r}" '
        f'iyz="{i[1][2]!r}" izz="{i[2][2]!r}"/></inertial>'
    )


def random_robot(seed, n_links, armature=False):
    """A random tree robot; with `armature`, its moving joints get spacehil's
    `<dynamics armature="...">` (drawn from a stream of their own: the robot is the same)."""
    rng = np.random.default_rng(seed)
    rotor = np.random.default_rng(10**6 + seed)
    links = [f'<link name="base">{inertial(rng, 300.0, (-0.2, 0.2))}</link>']
    joints = []
    massless = [False]
    for i in range(1, n_links + 1):
        parent = 0 if rng.random() < 0.3 else int(rng.integers(0, i))
        kind = ["revolute", "continuous", "prismatic", "fixed"][int(rng.integers(0, 4))]
        choice = int(rng.integers(0, 4))
        axis = [[0, 0, 1], [0, 1, 0], [1, 0, 0]][choice] if choice < 3 else rng.uniform(-2, 2, 3)
        is_massless = kind == "fixed" and rng.random() < 0.3 and not massless[parent]
        massless.append(is_massless)
        body = "" if is_massless else inertial(rng, float(rng.uniform(1.0, 20.0)))
        links.append(f'<link name="l{i}">{body}</link>')
        pname = "base" if parent == 0 else f"l{parent}"
        limit = '<limit lower="-2" upper="2" effort="100" velocity="3"/>' if kind in ("revolute", "prismatic") else ""
        if armature and kind != "fixed":
            limit += f'<dynamics damping="0" armature="{float(rotor.uniform(0.0, 3.0))!r}"/>'
        joints.append(
            f'<joint name="j{i}" type="{kind}"><parent link="{pname}"/><child link="l{i}"/>'
            f'<origin xyz="{f3(rng.uniform(-0.5, 0.5, 3))}" rpy="{f3(rng.uniform(-1, 1, 3))}"/>'
            f'<axis xyz="{f3(axis)}"/>{limit}</joint>'
        )
    return f'<?xml version="1.0"?>\n<robot name="r{seed}">\n' + "\n".join(links + joints) + "\n</robot>\n"


def set_armature(model, urdf_text):
    """Pinocchio's `armature` from the URDF's `<dynamics armature>` (its parser ignores it)."""
    for j in ET.fromstring(urdf_text).findall("joint"):
        d = j.find("dynamics")
        if d is not None and d.get("armature") is not None:
            jid = model.getJointId(j.get("name"))
            model.armature[model.joints[jid].idx_v] = float(d.get("armature"))


def skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


class Mapping:
    """SPART state <-> Pinocchio state for one robot and one configuration."""

    def __init__(self, model, urdf_text, joint_order, R0, r0, qm):
        self.model = model
        # Base inertial frame in the base_link frame, from the URDF itself.
        root = ET.fromstring(urdf_text)
        b = [l for l in root.findall("link") if l.get("name") == "base"][0]
        o = b.find("inertial/origin")
        self.c = np.array([float(x) for x in o.get("xyz").split()])
        self.R_in = rpy_matrix(*[float(x) for x in o.get("rpy").split()])
        self.R0, self.r0 = R0, r0
        self.R_L = R0 @ self.R_in.T
        self.p_L = r0 - self.R_L @ self.c
        n = len(joint_order)
        self.n = n
        # Pinocchio joint index -> (idx_q, idx_v, nq) and our coordinate index.
        self.pin_joints = []
        for jid in range(2, model.njoints):
            name = model.names[jid]
            j = model.joints[jid]
            self.pin_joints.append((joint_order.index(name), j.idx_q, j.idx_v, j.nq))
        q = pin.neutral(model)
        q[:3] = self.p_L
        q[3:7] = pin.Quaternion(self.R_L).coeffs()
        for k, iq, _, nq in self.pin_joints:
            if nq == 2:  # continuous: (cos, sin)
                q[iq], q[iq + 1] = np.cos(qm[k]), np.sin(qm[k])
            else:
                q[iq] = qm[k]
        self.q = q
        # v_pin = T u
        T = np.zeros((model.nv, 6 + n))
        d = self.p_L - r0
        T[0:3, 3:6] = self.R_L.T
        T[0:3, 0:3] = -self.R_L.T @ skew(d) @ R0
        T[3:6, 0:3] = self.R_in
        for k, _, iv, _ in self.pin_joints:
            T[iv, 6 + k] = 1.0
        self.T = T

    def v(self, u):
        return self.T @ u

    def a_pin(self, u, udot):
        """Pinocchio's ddq for SPART's u_dot at velocity u."""
        w_B, w_dot_B = u[0:3], udot[0:3]
        w_I, w_dot_I = self.R0 @ w_B, self.R0 @ w_dot_B
        d = self.p_L - self.r0
        p_ddot = udot[3:6] + np.cross(w_dot_I, d) + np.cross(w_I, np.cross(w_I, d))
        v = self.v(u)
        a = np.zeros(self.model.nv)
        a[0:3] = self.R_L.T @ p_ddot - np.cross(v[3:6], v[0:3])
        a[3:6] = self.R_in @ w_dot_B
        for k, _, iv, _ in self.pin_joints:
            a[iv] = udot[6 + k]
        return a

    def udot(self, u, a):
        """SPART's u_dot from Pinocchio's ddq at velocity u."""
        v = self.v(u)
        w_dot_B = self.R_in.T @ a[3:6]
        w_I, w_dot_I = self.R0 @ u[0:3], self.R0 @ w_dot_B
        d = self.p_L - self.r0
        p_ddot = self.R_L @ (a[0:3] + np.cross(v[3:6], v[0:3]))
        out = np.zeros(6 + self.n)
        out[0:3] = w_dot_B
        out[3:6] = p_ddot - np.cross(w_dot_I, d) - np.cross(w_I, np.cross(w_I, d))
        for k, _, iv, _ in self.pin_joints:
            out[6 + k] = a[iv]
        return out

    def tau_pin(self, tau):
        """Pinocchio's tau (f_L, n_L at the base_link origin, then joints) for SPART's tau."""
        n_I, f_I = self.R0 @ tau[0:3], tau[3:6]
        out = np.zeros(self.model.nv)
        out[0:3] = self.R_L.T @ f_I
        out[3:6] = self.R_L.T @ (n_I + np.cross(self.r0 - self.p_L, f_I))
        for k, _, iv, _ in self.pin_joints:
            out[iv] = tau[6 + k]
        return out


def random_state(rng, n):
    """A random state of a robot with n joints: R0, r0, qm, u, tau and the u_dot for ID."""
    R0 = pin.rpy.rpyToMatrix(*rng.uniform(-3, 3, 3))
    r0 = rng.uniform(-2, 2, 3)
    qm = rng.uniform(-1.5, 1.5, n)
    u = rng.uniform(-1, 1, 6 + n)
    tau = rng.uniform(-50, 50, 6 + n)
    udot = rng.uniform(-2, 2, 6 + n)
    return R0, r0, qm, u, tau, udot


def write_state(tmp, R0, r0, qm, u, tau, udot):
    """The state file `spacehil dynamics --state` reads, in `tmp`."""
    state = {"R0": R0.tolist(), "r0": r0.tolist(), "qm": qm.tolist(), "u0": u[:6].tolist(),
             "um": u[6:].tolist(), "tau": tau.tolist(), "udot_id": udot.tolist()}
    path = os.path.join(tmp, "state.json")
    with open(path, "w") as f:
        json.dump(state, f)
    return path


def close(name, got, want, scale=None):
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = max(1.0, np.abs(want).max()) if scale is None else scale
    err = np.abs(got - want).max()
    assert err <= REL * scale, f"{name}: max error {err:.3e} at scale {scale:.3e}"


def check_dynamics(out, model, data, mp, u, tau, udot):
    """H, C, C u, ID, FD, kinetic energy, CoM and momentum of `out` (keys as `spacehil
    dynamics` prints them, P and L at the top level) against Pinocchio's."""
    n = mp.n
    q, v = mp.q, mp.v(u)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    H = mp.T.T @ M @ mp.T
    close("H", out["H"], H, np.abs(H).max())
    cu = mp.T.T @ pin.rnea(model, data, q, v, mp.a_pin(u, np.zeros(6 + n)))
    close("C_u", out["C_u"], cu)
    close("C u", np.asarray(out["C"]) @ u, cu)
    close("tau_id", out["tau_id"], mp.T.T @ pin.rnea(model, data, q, v, mp.a_pin(u, udot)))
    a = pin.aba(model, data, q, v, mp.tau_pin(tau))
    close("udot_fd", out["udot_fd"], mp.udot(u, a))
    # 0.5 v^T M v: with armature it holds the rotors' spin energy too (Pinocchio 4's
    # computeKineticEnergy leaves out the armature of its "unaligned" joints).
    ke = 0.5 * v @ M @ v
    close("kinetic energy", [out["kinetic_energy"]], [ke], max(1.0, ke))
    com = pin.centerOfMass(model, data, q, v)
    close("system CoM", out["system_com"], com)
    hg = pin.computeCentroidalMomentum(model, data, q, v)
    close("P", out["P"], hg.linear)
    close("L", out["L"], hg.angular + np.cross(com, hg.linear))


@pytest.mark.parametrize("seed", range(24))
def test_random_robot_matches_pinocchio(seed):
    rng = np.random.default_rng(1000 + seed)
    text = random_robot(seed, 3 + seed % 9)
    with tempfile.TemporaryDirectory() as tmp:
        urdf = os.path.join(tmp, "robot.urdf")
        with open(urdf, "w") as f:
            f.write(text)
        info = json.loads(subprocess.run([BIN, "model", urdf, "--json"], check=True, capture_output=True, text=True).stdout)
        order = info["joint_order"]
        n = len(order)
        R0, r0, qm, u, tau, udot_id = random_state(rng, n)
        spath = write_state(tmp, R0, r0, qm, u, tau, udot_id)
        names = [l["name"] for l in info["links"]]
        cmd = [BIN, "dynamics", urdf, "--state", spath]
        for nm in names:
            cmd += ["--link", nm]
        out = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
        out.update(out["momentum"])
        model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    mp = Mapping(model, text, order, R0, r0, qm)
    q, v = mp.q, mp.v(u)

    check_dynamics(out, model, data, mp, u, tau, udot_id)

    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    for nm in names:
        fid = model.getFrameId(nm, pin.BODY)
        placement = data.oMf[fid]
        link = out["links"][nm]
        close(f"{nm} position", link["position"], placement.translation)
        close(f"{nm} R", link["R"], placement.rotation)
        vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        close(f"{nm} twist", link["twist"], np.concatenate([vel.angular, vel.linear]))
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        J = np.vstack([J[3:6], J[0:3]]) @ mp.T
        close(f"{nm} J", link["J"], J)


def test_reference_servicer_through_the_cli():
    """The shared reference cases through the command line, all 20."""
    ref_path = os.path.join(ROOT, "multibody", "tests", "data", "servicer_7dof.json")
    urdf = os.path.join(ROOT, "multibody", "tests", "data", "servicer_7dof.urdf")
    ref = json.load(open(ref_path))
    with tempfile.TemporaryDirectory() as tmp:
        for case in ref["cases"]:
            spath = os.path.join(tmp, "s.json")
            json.dump(case["inputs"], open(spath, "w"))
            out = json.loads(subprocess.run([BIN, "dynamics", urdf, "--state", spath, "--link", "ee_link"],
                                            check=True, capture_output=True, text=True).stdout)
            o, sc = case["outputs"], case["scale"]
            close("H", out["H"], o["H"], sc["H"])
            close("C", out["C"], o["C"])
            close("C_u", out["C_u"], o["C_u"], sc["C_u"])
            close("udot_fd", out["udot_fd"], o["udot_fd"], sc["udot"])
            close("tau_id", out["tau_id"], o["tau_id"], sc["tau_id"])
            ee = out["links"]["ee_link"]
            close("ee position", ee["position"], o["ee"]["position"])
            close("ee R", ee["R"], o["ee"]["R"])
            close("ee twist", ee["twist"], o["ee"]["twist"])
            close("ee J", ee["J"], o["ee"]["J"])
            for i, nm in enumerate(ref["robot"]["link_names"]):
                close(f"rL {nm}", out["links"][nm]["com"], np.asarray(o["rL"])[:, i])
                close(f"tL {nm}", out["links"][nm]["com_twist"], np.asarray(o["tL"])[:, i])
            close("KE", [out["kinetic_energy"]], [o["kinetic_energy"]], max(1.0, o["kinetic_energy"]))
            close("P", out["momentum"]["P"], o["momentum"]["P"])
            close("L", out["momentum"]["L"], o["momentum"]["L"])
            close("com", out["system_com"], o["system_com"])


@pytest.mark.parametrize("seed", range(12))
def test_armature_matches_pinocchio(seed):
    """Reflected rotor inertia: H, C u, FD, ID and the kinetic energy (the rotors' spin
    energy included) against Pinocchio's with its `model.armature`."""
    rng = np.random.default_rng(3000 + seed)
    text = random_robot(seed, 3 + seed % 9, armature=True)
    assert "armature" in text
    with tempfile.TemporaryDirectory() as tmp:
        urdf = os.path.join(tmp, "robot.urdf")
        with open(urdf, "w") as f:
            f.write(text)
        info = json.loads(subprocess.run([BIN, "model", urdf, "--json"], check=True, capture_output=True, text=True).stdout)
        order = info["joint_order"]
        n = len(order)
        R0, r0, qm, u, tau, udot = random_state(rng, n)
        spath = write_state(tmp, R0, r0, qm, u, tau, udot)
        out = json.loads(subprocess.run([BIN, "dynamics", urdf, "--state", spath], check=True,
                                        capture_output=True, text=True).stdout)
        out.update(out["momentum"])
        model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    set_armature(model, text)
    assert model.armature[6:].max() > 0
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    mp = Mapping(model, text, order, R0, r0, qm)
    check_dynamics(out, model, data, mp, u, tau, udot)
