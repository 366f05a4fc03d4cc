"""Frames by name (issue 10, item 4): ``robot.fk(q, frame=...)`` and ``robot.jacobian(q,
frame=...)`` for every link and joint of the description, merged and locked ones included.

Oracles: Pinocchio's ``framesForwardKinematics`` and ``getFrameJacobian(...,
LOCAL_WORLD_ALIGNED)`` on the same URDF (the Panda reduced by ``buildReducedModel`` with its
fingers and a path joint locked; the IRB 140), and for a DH table the product of the standard
DH link transforms written out here, with a central-difference Jacobian.
"""

from __future__ import annotations

import gc
import tomllib
import warnings
import weakref
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from irb140_fast._fastcall import Kernel
from support.panda import panda_urdf
from support.paths import DATA
from support.tolerances import KINEMATICS_TOL, assert_close

import irb140_fast as irb
from irb140_fast.robot import DEFAULT_URDF

N_STATES = 20
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _panda_urdf() -> Path:
    return panda_urdf()


PANDA = _panda_urdf()


class PinFrames:
    """Pinocchio's model of ``urdf`` reduced by ``lock`` (joint → value), in our joint order."""

    def __init__(self, urdf: Path, lock: dict[str, float], names: list[str]) -> None:
        full = pin.buildModelFromUrdf(str(urdf))
        q_ref = pin.neutral(full)
        ids = [full.getJointId(name) for name in lock]
        for name, i in zip(lock, ids):
            q_ref[full.joints[i].idx_q] = lock[name]
        self.model = pin.buildReducedModel(full, ids, q_ref) if ids else full
        self.data = self.model.createData()
        joints = [self.model.joints[self.model.getJointId(name)] for name in names]
        assert all(j.nq == 1 and j.nv == 1 for j in joints) and self.model.nv == len(names)
        self.v = np.array([j.idx_v for j in joints])

    def names(self) -> set[str]:
        return {f.name for f in self.model.frames}

    def pose_and_jacobian(self, q: np.ndarray, frame: str) -> tuple[np.ndarray, np.ndarray]:
        qp = np.empty(self.model.nq)
        qp[self.v] = q
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.framesForwardKinematics(self.model, self.data, qp)
        fid = self.model.getFrameId(frame)
        assert fid < len(self.model.frames), frame
        jac = pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
        return self.data.oMf[fid].homogeneous.copy(), jac[:, self.v]


def _check_frames(robot: irb.Robot, ref: PinFrames, frames: list[str]) -> None:
    qs = robot.random_configuration(N_STATES, rng=np.random.default_rng(7))
    for name in frames:
        want = [ref.pose_and_jacobian(q, name) for q in qs]
        poses, jacs = np.array([w[0] for w in want]), np.array([w[1] for w in want])
        for k, q in enumerate(qs):  # single states
            assert_close(robot.fk(q, frame=name), poses[k], KINEMATICS_TOL, what=f"fk {name}")
            assert_close(robot.jacobian(q, frame=name), jacs[k], KINEMATICS_TOL,
                         what=f"jacobian {name}")
        # batches: the same numbers
        assert_close(robot.fk(qs, frame=name), poses, KINEMATICS_TOL, batch=True,
                     what=f"fk batch {name}")
        assert_close(robot.jacobian(qs, frame=name), jacs, KINEMATICS_TOL, batch=True,
                     what=f"jacobian batch {name}")


# case -> (tool, locked argument, every lock as Pinocchio is given it)
PANDA_CASES = {
    "hand, fingers open": ("panda_hand", {FINGERS[0]: 0.04},
                           {FINGERS[0]: 0.04, FINGERS[1]: 0.04}),  # joint2 <mimic>s joint1
    "link8, joint 4 locked": ("panda_link8", {"panda_joint4": -1.5, FINGERS[0]: 0.01},
                              {"panda_joint4": -1.5, FINGERS[0]: 0.01, FINGERS[1]: 0.01}),
}
# the base, links on the path, a locked path joint and the link it moved, links merged by
# fixed joints beyond the tool, the locked fingers (links and joints), a fixed joint
PANDA_FRAMES = ["panda_link0", "panda_link1", "panda_joint2", "panda_link4", "panda_joint4",
                "panda_link5", "panda_link7", "panda_joint8", "panda_link8", "panda_hand",
                "panda_hand_joint", "panda_leftfinger", "panda_rightfinger", FINGERS[0],
                FINGERS[1]]


@pytest.fixture(scope="module", params=list(PANDA_CASES))
def panda(request) -> tuple[irb.Robot, PinFrames]:
    tool, locked, pin_lock = PANDA_CASES[request.param]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = irb.Robot.from_urdf(PANDA, tool=tool, locked=locked)
    return robot, PinFrames(PANDA, pin_lock, robot.joint_names)


def test_panda_frames_match_pinocchio(panda):
    robot, ref = panda
    _check_frames(robot, ref, PANDA_FRAMES)


def test_panda_lists_every_link_and_joint(panda):
    """Every frame Pinocchio builds from the file (links and joints, merged and locked ones
    included; not its 'universe') is one of robot.frames, and "tool" is the tool."""
    robot, ref = panda
    assert ref.names() - {"universe"} <= set(robot.frames)
    assert "tool" in robot.frames
    q = robot.random_configuration(rng=np.random.default_rng(3))
    assert np.array_equal(robot.fk(q, frame="tool"), robot.fk(q))
    assert np.array_equal(robot.jacobian(q, frame="tool"), robot.jacobian(q))


def test_irb140_frames_match_pinocchio():
    robot = irb.IRB140()
    ref = PinFrames(DEFAULT_URDF, {}, robot.joint_names)
    assert ref.names() - {"universe"} <= set(robot.frames)
    _check_frames(robot, ref, sorted(ref.names() - {"universe"}))


def test_unknown_frame_lists_the_names():
    robot = irb.IRB140()
    q = np.zeros(robot.n)
    for call in (robot.fk, robot.jacobian):
        with pytest.raises(ValueError, match=r"no frame 'link_7'.*'link_6'.*'tool0'"):
            call(q, frame="link_7")
        with pytest.raises(ValueError, match="no frame 3"):
            call(q, frame=3)


# A DH table: link k's frame is the product of the standard DH transforms A_1 ... A_k ------

def _dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


def _numeric_jacobian(robot: irb.Robot, q: np.ndarray, frame: str, h: float = 1e-6):
    """Central differences of the frame pose: linear dp/dq, angular vee(dR Rᵀ)."""
    cols = []
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = h
        tp, tm = robot.fk(q + e, frame=frame), robot.fk(q - e, frame=frame)
        dp = (tp[:3, 3] - tm[:3, 3]) / (2 * h)
        w = (tp[:3, :3] - tm[:3, :3]) / (2 * h) @ robot.fk(q, frame=frame)[:3, :3].T
        cols.append(np.concatenate([dp, [w[2, 1], w[0, 2], w[1, 0]]]))
    return np.array(cols).T


def test_dh_frames_are_the_dh_products():
    path = DATA / "puma560_standard.toml"
    table = tomllib.loads(path.read_text())["link"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", irb.ModelWarning)  # the table's own warnings
        robot = irb.Robot.from_dh(path)
    names = [f"link{k + 1}" for k in range(robot.n)]
    assert set(names + robot.joint_names + ["tool", "base"]) <= set(robot.frames)
    rng = np.random.default_rng(11)
    for q in robot.random_configuration(N_STATES, rng=rng):
        t = np.eye(4)
        assert_close(robot.fk(q, frame="base"), t, KINEMATICS_TOL, what="base")
        for k, row in enumerate(table):
            t = t @ _dh_transform(q[k] + row["offset"], row["d"], row["a"], row["alpha"])
            assert_close(robot.fk(q, frame=names[k]), t, KINEMATICS_TOL, what=names[k])
        assert_close(robot.fk(q), t, KINEMATICS_TOL, what="tool = last DH frame")
    q = robot.random_configuration(rng=rng)
    for frame in names[1:4] + robot.joint_names[2:3]:
        jac = robot.jacobian(q, frame=frame)
        assert_close(jac, _numeric_jacobian(robot, q, frame), 1e-8, what=frame)
        k = int(frame[-1]) - 1  # joints after the frame's body do not move it
        assert not jac[:, k + 1:].any()


def test_frame_calls_keep_the_direct_path():
    """fk/jacobian without a frame stay the fastcall kernels; a frame (by keyword or
    position) goes to the named-frame path; argument errors stay the kernel's; a Robot is
    still freed (the kernel → method → robot cycle is visible to the garbage collector)."""
    robot = irb.IRB140()
    q = robot.random_configuration(rng=np.random.default_rng(5))
    assert isinstance(robot.fk, Kernel) and isinstance(robot.jacobian, Kernel)
    by_name = robot.fk(q, frame="link_3")
    assert np.array_equal(robot.fk(q, "link_3"), by_name)
    assert np.array_equal(robot.fk(q=q, frame="link_3"), by_name)
    assert np.array_equal(robot.fk(q, frame=None), robot.fk(q))
    assert np.array_equal(robot.jacobian(q, "joint_2"), robot.jacobian(q, frame="joint_2"))
    with pytest.raises(TypeError, match="expected 1 array argument"):
        robot.fk()
    with pytest.raises(TypeError):
        robot.fk(q, "link_3", "extra")
    ref = weakref.ref(robot)
    del robot
    gc.collect()
    assert ref() is None
