"""Cross-check against MuJoCo: the exported MJCF's inverse dynamics (mj_inverse), projected onto
the actuated joints with MuJoCo's own constraint Jacobian, equals the package's torques.

For a closed chain, MuJoCo's generalized force ``qfrc_inverse`` holds the actuator forces and
the loop-closure forces together: ``qfrc_inverse = S_a u + J_cᵀ λ`` with ``J_c`` the rows of
``efc_J`` that belong to the ``connect`` equalities. With ``N`` a basis of the null space of
``J_c`` (the closed chain's admissible velocities), ``Nᵀ qfrc_inverse = Nᵀ S_a u`` no longer
contains λ, so whatever (soft) constraint force MuJoCo put into ``qfrc_inverse`` drops out.
The actuator efforts (torques on hinges, forces in N on slides: the same projection) are the
minimum-norm solution of that system with the guides held (as the package splits redundant
actuation), then the guide forces follow from the full system.

Every leg kind is exported: an RRR leg's joints are ``legK_theta`` and ``legK_elbow``, the other
kinds' ``legK_q1``, ``legK_q2``, ``legK_q3`` after their joint coordinates q (the package's
``q``), each an increment from the written pose; the joint the ``connect`` closure stands for
(the platform revolute; an RRP leg's revolute at M) is not written.
"""

from pathlib import Path

import numpy as np
import pytest

import pkm_harness as pk

mujoco = pytest.importorskip("mujoco")

SCENARIOS = pk.bundled()
REPO = Path(__file__).resolve().parents[2]


def wrap(a):
    """Angles to (-π, π]."""
    return np.arctan2(np.sin(a), np.cos(a))


def null_space(j, rtol=1e-12):
    """Orthonormal basis (columns) of the null space of ``j``."""
    if j.shape[0] == 0:
        return np.eye(j.shape[1])
    _, s, vt = np.linalg.svd(j)
    rank = int(np.sum(s > rtol * s[0])) if s.size else 0
    return vt[rank:].T


def closure_joint(kind):
    """Index of the leg joint the export's ``connect`` closure stands for."""
    return 1 if kind == "RRP" else 2


def joint_names(sc, k):
    """Leg ``k``'s (0-based) written MJCF joints: {coordinate index j: joint name}."""
    kind = sc.leg_kinds[k]
    if kind == "RRR":
        names = {0: f"leg{k + 1}_theta", 1: f"leg{k + 1}_elbow"}
    else:
        names = {j: f"leg{k + 1}_q{j + 1}" for j in range(3)}
    names.pop(closure_joint(kind), None)
    return names


class Exported:
    """The exported MJCF loaded in MuJoCo, with the joint addresses of every leg."""

    def __init__(self, sc, pose):
        self.sc = sc
        self.pose = np.asarray(pose, dtype=float)
        xml = sc.to_mjcf((pose[0], pose[1], np.degrees(pose[2])))
        self.m = mujoco.MjModel.from_xml_string(xml)
        self.d = mujoco.MjData(self.m)
        self.q0 = sc.inverse_kinematics(self.pose[None, :])["q"][0]
        dof = lambda name: int(self.m.jnt_dofadr[self.m.joint(name).id])
        n = sc.n_legs
        # (leg, coordinate, dof address, is an angle) of every written leg joint.
        self.joints = [
            (k, j, dof(name), sc.leg_kinds[k][j] == "R")
            for k in range(n)
            for j, name in joint_names(sc, k).items()
        ]
        self.guide = [dof(f"leg{k + 1}_guide") for k in sc.guided]
        self.platform = [dof(f"platform_{c}") for c in ("x", "y", "phi")]
        at = {(k, j): a for k, j, a, _ in self.joints}
        self.act = [at[(k, j)] for k, j in enumerate(sc.actuated_joints) if j is not None]
        # Each leg's motor drives the joint of its actuated coordinate.
        motors = [self.m.actuator(f"leg{k + 1}_motor") for k in range(n) if sc.actuated[k]]
        assert [int(self.m.jnt_dofadr[a.trnid[0]]) for a in motors] == self.act
        assert self.m.nq == self.m.nv == 3 * n + 3 - n + len(self.guide)

    def set_state(self, state, ik, i):
        """Sets qpos, qvel, qacc from the analytic model's joint coordinates at row ``i``."""
        qpos, qvel, qacc = (np.zeros(self.m.nv) for _ in range(3))
        for k, j, a, angle in self.joints:
            dq = ik["q"][i, k, j] - self.q0[k, j]
            qpos[a] = wrap(dq) if angle else dq
            qvel[a] = ik["q_dot"][i, k, j]
            qacc[a] = ik["q_ddot"][i, k, j]
        qpos[self.platform] = state[0:3] - self.pose
        qvel[self.platform] = state[3:6]
        qacc[self.platform] = state[6:9]
        self.d.qpos[:], self.d.qvel[:], self.d.qacc[:] = qpos, qvel, qacc

    def constraint_jacobian(self):
        """The ``connect`` rows of MuJoCo's constraint Jacobian, and their position errors."""
        m, d = self.m, self.d
        rows = np.asarray(d.efc_type[: d.nefc]) == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        j = np.asarray(d.efc_J).reshape(-1)[: d.nefc * m.nv].reshape(d.nefc, m.nv)
        return j[rows], np.asarray(d.efc_pos[: d.nefc])[rows]

    def actuator_forces(self):
        """mj_inverse, then the projection: (actuator efforts, guide forces, closure error,
        velocity-closure error, residual of the projected system)."""
        m, d = self.m, self.d
        mujoco.mj_inverse(m, d)
        f = np.array(d.qfrc_inverse)
        jc, gap = self.constraint_jacobian()
        nv = m.nv
        sel = lambda idx: np.eye(nv)[:, idx]
        s_tau, s_guide = sel(self.act), sel(self.guide)
        # Actuator efforts with the guides held: minimum norm, as the package splits them.
        held = np.vstack([jc, s_guide.T]) if self.guide else jc
        n0 = null_space(held)
        tau = np.linalg.pinv(n0.T @ s_tau) @ (n0.T @ f)
        # Guide forces from the full closed chain.
        n = null_space(jc)
        rest = f - s_tau @ tau
        guide = np.linalg.lstsq(n.T @ s_guide, n.T @ rest, rcond=None)[0] if self.guide else np.zeros(0)
        residual = np.linalg.norm(n.T @ (rest - s_guide @ guide)) / max(np.linalg.norm(f), 1e-300)
        vgap = np.abs(jc @ d.qvel).max()
        return tau, guide, np.abs(gap).max(), vgap, residual


def trajectory_states(sc, count=120, seed=7):
    """Trajectory samples spread over the whole path, boundaries included."""
    t = sc.trajectory()
    st = t["states"]
    rng = np.random.default_rng(seed)
    idx = np.unique(np.concatenate([
        np.linspace(0, len(st) - 1, count // 2).astype(int),
        rng.integers(0, len(st), count // 2),
        np.flatnonzero(t["boundary"])[:10],
    ]))
    return st[idx]


def stressed_states(sc, count=40, seed=11):
    """Poses along the path with large random velocities and accelerations (any state is a
    valid input to inverse dynamics), so that every velocity term is exercised."""
    st = trajectory_states(sc, count, seed)[:count].copy()
    rng = np.random.default_rng(seed)
    st[:, 3:6] = rng.normal(0.0, [0.5, 0.5, 1.0], size=(len(st), 3))
    st[:, 6:9] = rng.normal(0.0, [3.0, 3.0, 6.0], size=(len(st), 3))
    return st


def cross_check(sc, states):
    """Max relative error of MuJoCo's projected actuator efforts (torques or forces) and guide
    forces against the package."""
    ex = Exported(sc, trajectory_states(sc, 2)[0][:3])
    ours = sc.inverse_dynamics(states)
    ik = sc.inverse_kinematics(states)
    act = [k for k in range(sc.n_legs) if sc.actuated[k]]
    err_tau, err_guide, worst_gap, worst_res = 0.0, 0.0, 0.0, 0.0
    scale_tau = np.abs(ours["tau"][:, act]).max()
    scale_guide = np.abs(ours["guide_force"]).max() if sc.guided else 1.0
    for i in range(len(states)):
        ex.set_state(states[i], ik, i)
        tau, guide, gap, vgap, res = ex.actuator_forces()
        err_tau = max(err_tau, np.abs(tau - ours["tau"][i, act]).max() / scale_tau)
        if sc.guided:
            err_guide = max(err_guide, np.abs(guide - ours["guide_force"][i]).max() / scale_guide)
        worst_gap = max(worst_gap, gap, vgap)
        worst_res = max(worst_res, res)
    return err_tau, err_guide, worst_gap, worst_res, len(states)


def variants():
    """Every bundled scenario; the (P)RRR+2RRR also with its guide moved off-line."""
    out = [(name, None) for name in SCENARIOS]
    out += [("prrr_2rrr", d) for d in (-0.3, 0.2)]
    return out


@pytest.mark.parametrize("name,delta", variants())
def test_projected_mj_inverse_matches_package_torques(name, delta):
    sc = pk.load(name)
    if delta is not None:
        sc = sc.with_guide_offset(delta)
    states = np.vstack([trajectory_states(sc), stressed_states(sc)])
    err_tau, err_guide, gap, res, n = cross_check(sc, states)
    print(f"{name} δ={delta}: {n} states, effort rel. max error {err_tau:.3e}, "
          f"guide force {err_guide:.3e}, closure {gap:.1e}, projected residual {res:.1e}")
    assert n >= 100
    assert gap < 1e-10, "the state set in MuJoCo does not close the loops"
    assert res < 1e-9, "qfrc_inverse is not actuator + constraint forces"
    assert err_tau <= 1e-9
    assert err_guide <= 1e-9


def test_gravity_is_exported(tmp_path):
    """A vertical machine (gravity in the plane): MuJoCo's projected torques still agree."""
    text = (REPO / "scenarios" / "prrr_2rrr.toml").read_text()
    assert "gravity = [0.0, 0.0]" in text
    path = tmp_path / "vertical.toml"
    path.write_text(text.replace("gravity = [0.0, 0.0]", "gravity = [0.0, -9.81]"))
    sc = pk.load(path)
    states = np.vstack([trajectory_states(sc, 40), stressed_states(sc, 10)])
    err_tau, err_guide, gap, _, _ = cross_check(sc, states)
    assert gap < 1e-10
    assert err_tau <= 1e-9 and err_guide <= 1e-9


def test_raw_qfrc_inverse_is_not_the_torque():
    """Without the projection the comparison fails: the raw qfrc_inverse on the actuated joints
    differs from the actuator torques of a closed chain."""
    sc = pk.load("3rrr")
    states = stressed_states(sc, 5)
    ex = Exported(sc, states[0][:3])
    ik = sc.inverse_kinematics(states)
    ours = sc.inverse_dynamics(states)
    ex.set_state(states[0], ik, 0)
    mujoco.mj_inverse(ex.m, ex.d)
    raw = np.array(ex.d.qfrc_inverse)[ex.act]
    assert np.abs(raw - ours["tau"][0]).max() > 1e-3 * np.abs(ours["tau"][0]).max()


@pytest.mark.parametrize("name", SCENARIOS)
def test_exported_mjcf_loads_and_closes(name, tmp_path):
    """The exported file loads in MuJoCo, has one closure per leg, contacts off, and at qpos = 0
    every loop is closed."""
    sc = pk.load(name)
    path = sc.export_mjcf(tmp_path / f"{name}.xml")
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert m.neq == sc.n_legs
    assert m.nu == sum(sc.actuated) + len(sc.guided)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert d.nefc == 3 * sc.n_legs
    assert np.abs(d.efc_pos[: d.nefc]).max() < 1e-12


def rrp_scenario(tmp_path):
    """The 3RRR with RRP legs (no bundled machine has them): each platform joint slides in a
    block on a rail through B̄ pointing away from the platform's centre, swept at φ = 0°, 10°
    where the rails stay within the links' reach."""
    import re

    text = (REPO / "scenarios" / "3rrr.toml").read_text()
    rails = iter(["[0.8660254038, 0.5]", "[-0.8660254038, 0.5]", "[0.0, -1.0]"])
    legs = text.index("[[legs]]")
    slider = lambda _: (f'actuated = true\njoints = "RRP"\n[legs.slider]\n'
                        f"direction = {next(rails)}\nstroke = [-1.0, 1.0]\n")
    text = text[:legs] + re.sub(r"actuated = true\n", slider, text[legs:], count=3)
    text = re.sub(r"paper_column = [^\n]*\n", "", text).replace('name = "3rrr"', 'name = "3rrp"')
    grid = "phi_deg = [0, 10, 20, 30, 45, 60, 70, 80, 90]"
    assert grid in text
    path = tmp_path / "3rrp.toml"
    path.write_text(text.replace(grid, "phi_deg = [0, 10]"))
    sc = pk.load(path)
    assert sc.leg_kinds == ["RRP"] * 3 and sc.actuated_joints == [0] * 3
    return sc


def test_rrp_legs_match_mujoco(tmp_path):
    """RRP legs (the block a child of the platform, closed at the revolute M): the file loads
    and closes, and MuJoCo's projected torques equal the package's."""
    sc = rrp_scenario(tmp_path)
    m = mujoco.MjModel.from_xml_string(sc.to_mjcf())
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert m.neq == 3 and m.nu == 3 and d.nefc == 9
    assert np.abs(d.efc_pos[: d.nefc]).max() < 1e-12
    states = np.vstack([trajectory_states(sc), stressed_states(sc)])
    err_tau, _, gap, res, n = cross_check(sc, states)
    print(f"3rrp: {n} states, effort rel. max error {err_tau:.3e}, closure {gap:.1e}, "
          f"projected residual {res:.1e}")
    assert n >= 100
    assert gap < 1e-10 and res < 1e-9
    assert err_tau <= 1e-9
