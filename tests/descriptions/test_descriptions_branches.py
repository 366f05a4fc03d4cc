"""Robot descriptions as users have them (issue 10, items 1, 2, 3, 5).

Grippers and branches: the unmodified Franka Panda of ``example-robot-data`` (a test extra)
loads with its fingers locked and matches Pinocchio's ``buildReducedModel`` of the same file
(dynamics to 1e-9, kinematics to 1e-10, over random states) at two tools, and with a joint on
the path locked too. Tool names are checked, links that move no mass warn, DH tables take a
tool transform and name their file in every error.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import re
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation
from support.figures import count
from support.oracles.newton_euler import from_chain
from support.paths import DATA
from support.tolerances import DYNAMICS_RTOL, KINEMATICS_TOL, assert_close
from test_descriptions import MALFORMED_TOML, MALFORMED_URDF

import irb140_fast as irb
from irb140_fast.description import load_dh, load_urdf
from irb140_fast.robot import DEFAULT_URDF

N_STATES = 200
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _panda_urdf() -> Path:
    """The Panda URDF inside the example-robot-data wheel (installed by the test extra)."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        raise RuntimeError("example-robot-data is not installed: pip install '.[test]'") from None
    (path,) = [f for f in files if str(f).endswith("panda_description/urdf/panda.urdf")]
    return Path(path.locate())


PANDA = _panda_urdf()
PANDA_TEXT = PANDA.read_text()


# Pinocchio's reduced model: the independent reference ----------------------------------------

class Reduced:
    """``pin.buildReducedModel`` of a URDF with ``lock`` (joint name → value), evaluated in
    our joint order (matched by name, whatever order Pinocchio keeps)."""

    def __init__(self, urdf: Path, lock: dict[str, float], names: list[str], tool: str):
        full = pin.buildModelFromUrdf(str(urdf))
        q_ref = pin.neutral(full)
        ids = [full.getJointId(name) for name in lock]
        for name, i in zip(lock, ids):
            q_ref[full.joints[i].idx_q] = lock[name]
        self.model = pin.buildReducedModel(full, ids, q_ref)
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(tool)
        joints = [self.model.joints[self.model.getJointId(name)] for name in names]
        assert all(j.nq == 1 and j.nv == 1 for j in joints), "revolute/prismatic only"
        assert self.model.nv == len(names), "the reduced model has other joints than ours"
        self.v = np.array([j.idx_v for j in joints])  # our joint k is Pinocchio's v[k]

    def _pin(self, x: np.ndarray) -> np.ndarray:
        out = np.empty(self.model.nv)
        out[self.v] = x
        return out

    def _ours(self, y: np.ndarray) -> np.ndarray:
        return y[self.v] if y.ndim == 1 else y[np.ix_(self.v, self.v)]

    def friction(self, qd: np.ndarray) -> np.ndarray:
        """Pinocchio keeps the URDF's damping/friction but leaves them out of rnea/aba."""
        d = self._ours(self.model.damping)
        f = self._ours(self.model.friction)
        return d * qd + f * np.sign(qd)

    def inverse_dynamics(self, q, qd, qdd):
        tau = pin.rnea(self.model, self.data, self._pin(q), self._pin(qd), self._pin(qdd))
        return self._ours(tau) + self.friction(qd)

    def mass_matrix(self, q):
        m = pin.crba(self.model, self.data, self._pin(q))
        return self._ours(np.triu(m) + np.triu(m, 1).T)

    def gravity(self, q):
        return self._ours(pin.computeGeneralizedGravity(self.model, self.data, self._pin(q)))

    def nle(self, q, qd):
        return self._ours(pin.nonLinearEffects(self.model, self.data, self._pin(q),
                                               self._pin(qd)))

    def coriolis(self, q, qd):
        c = pin.computeCoriolisMatrix(self.model, self.data, self._pin(q), self._pin(qd))
        return self._ours(np.asarray(c))

    def forward_dynamics(self, q, qd, tau):
        tau_pin = self._pin(tau - self.friction(qd))
        return self._ours(pin.aba(self.model, self.data, self._pin(q), self._pin(qd), tau_pin))

    def fk(self, q):
        pin.framesForwardKinematics(self.model, self.data, self._pin(q))
        return self.data.oMf[self.frame].homogeneous.copy()

    def jacobian(self, q):
        j = pin.computeFrameJacobian(self.model, self.data, self._pin(q), self.frame,
                                     pin.LOCAL_WORLD_ALIGNED)
        return np.asarray(j)[:, self.v]


KERNELS = {  # name -> (inputs, tolerance)
    "inverse_dynamics": (("q", "qd", "qdd"), DYNAMICS_RTOL),
    "mass_matrix": (("q",), DYNAMICS_RTOL),
    "gravity": (("q",), DYNAMICS_RTOL),
    "nle": (("q", "qd"), DYNAMICS_RTOL),
    "coriolis": (("q", "qd"), DYNAMICS_RTOL),
    "forward_dynamics": (("q", "qd", "tau"), DYNAMICS_RTOL),
    "fk": (("q",), KINEMATICS_TOL),
    "jacobian": (("q",), KINEMATICS_TOL),
}

# case -> (tool, locked argument, every lock as Pinocchio is given it, joints left)
CASES = {
    "link8, fingers closed": ("panda_link8", None, {FINGERS[0]: 0.0, FINGERS[1]: 0.0}, 7),
    "hand, fingers open": ("panda_hand", {FINGERS[0]: 0.04},
                           {FINGERS[0]: 0.04, FINGERS[1]: 0.04}, 7),  # joint2 <mimic>s 1
    "hand, joint 4 locked": ("panda_hand", {"panda_joint4": -1.5, FINGERS[0]: 0.01},
                             {"panda_joint4": -1.5, FINGERS[0]: 0.01, FINGERS[1]: 0.01}, 6),
}


@pytest.fixture(scope="module", params=list(CASES))
def panda(request):
    """(our compiled robot, Pinocchio's reduced model, random states) for one case."""
    tool, locked, pin_lock, n = CASES[request.param]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the Panda is a clean description
        robot = irb.Robot.from_urdf(PANDA, tool=tool, locked=locked)
    count("robots compiled")
    assert robot.n == n and robot.chain.tool_name == tool
    assert dict(robot.chain.locked) == pin_lock  # every lock recorded, mimic included
    ref = Reduced(PANDA, pin_lock, robot.joint_names, tool)
    rng = np.random.default_rng(20261215)
    lim = robot.joint_limits
    states = {"q": rng.uniform(lim[:, 0], lim[:, 1], (N_STATES, n)),
              "qd": rng.normal(size=(N_STATES, n)), "qdd": rng.normal(size=(N_STATES, n)),
              "tau": rng.normal(size=(N_STATES, n))}
    return robot, ref, states


@pytest.mark.parametrize("kernel", list(KERNELS))
def test_panda_matches_pinocchio_reduced_model(panda, kernel):
    robot, ref, states = panda
    ins, tol = KERNELS[kernel]
    args = [states[a] for a in ins]
    got = getattr(robot, kernel)(*args)
    expected = np.array([getattr(ref, kernel)(*row) for row in zip(*args, strict=True)])
    assert_close(got, expected, tol, batch=True, what=f"{kernel} vs buildReducedModel")
    count("random states compared", N_STATES)


def test_panda_joint_order_is_pinocchios(panda):
    """On a serial path both keep base-to-tool order (the comparison maps by name anyway)."""
    robot, ref, _ = panda
    assert list(ref.v) == list(range(robot.n))
    assert [ref.model.names[i] for i in range(1, ref.model.njoints)] == robot.joint_names


# Locks: what is recorded, and what is refused ------------------------------------------------

_BRANCH = ('<link name="extra"><inertial><origin xyz="0.05 0.02 0.1" rpy="0 0 0"/>'
           '<mass value="1.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" '
           'izz="0.015"/></inertial></link><joint name="j_extra" type="revolute">'
           '<origin xyz="0.1 0 0.05" rpy="0 0.3 0"/><parent link="link_3"/>'
           '<child link="extra"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>')
IRB_TEXT = DEFAULT_URDF.read_text()


def _irb_with(xml: str) -> str:
    return IRB_TEXT.replace('<link name="tool0"/>', '<link name="tool0"/>' + xml, 1)


def test_a_locked_branch_is_the_same_as_a_fixed_one():
    """A movable side branch locked at 0 lumps exactly like the same branch made fixed."""
    chain = load_urdf(_irb_with(_BRANCH), tool="tool0")
    fixed = load_urdf(_irb_with(_BRANCH.replace('type="revolute"', 'type="fixed"')),
                      tool="tool0")
    plain = load_urdf(IRB_TEXT, tool="tool0")
    assert chain.locked == (("j_extra", 0.0),) and fixed.locked == ()
    assert chain.joints == fixed.joints and chain.joints != plain.joints
    assert chain.joints[2].mass == pytest.approx(plain.joints[2].mass + 1.5, rel=1e-15)


def test_locks_enter_the_content_hash():
    chain = load_urdf(PANDA, tool="panda_hand")
    assert chain.locked == ((FINGERS[0], 0.0), (FINGERS[1], 0.0))
    assert dataclasses.replace(chain, locked=()).content_hash() != chain.content_hash()
    other = load_urdf(PANDA, tool="panda_hand", locked={FINGERS[0]: 0.02})
    assert other.content_hash() != chain.content_hash()
    # a chain without locks keeps the hash it had before locks existed: the prebuilt IRB 140
    # (generated before) still passes its constructor's check against the compiled hash
    assert irb.IRB140().chain.locked == ()


def test_default_locks_follow_mimic_and_explicit_values_win():
    chain = load_urdf(PANDA, tool="panda_hand", locked={FINGERS[0]: 0.03, FINGERS[1]: 0.01})
    assert chain.locked == ((FINGERS[0], 0.03), (FINGERS[1], 0.01))
    chain = load_urdf(PANDA, tool="panda_hand", locked={FINGERS[0]: 0.03})
    assert chain.locked == ((FINGERS[0], 0.03), (FINGERS[1], 0.03))


BAD_LOCKS = [
    ({"panda_fingr_joint1": 0.01}, r"locked joint 'panda_fingr_joint1' names no joint; the "
                                   r"movable joints are \['panda_joint1'.*'panda_finger_joint2'"),
    ({"panda_joint8": 0.0}, r"locked joint 'panda_joint8' is a fixed joint"),
    ({FINGERS[0]: 0.05}, r"joint 'panda_finger_joint1' cannot be locked at 0.05: outside its "
                         r"limits \[0.0, 0.04\]"),
    ({FINGERS[0]: float("nan")}, r"locked joint 'panda_finger_joint1': value must be a finite"),
    ({FINGERS[0]: "open"}, r"locked joint 'panda_finger_joint1': value must be a finite"),
    ({FINGERS[0]: True}, r"locked joint 'panda_finger_joint1': value must be a finite"),
    ([(FINGERS[0], 0.01)], r"locked must map joint names to values, got list"),
    ({f"panda_joint{k}": 0.0 for k in range(1, 8) if k != 4} | {"panda_joint4": -1.0},
     r"no movable joint between the root and the tool link"),
]


@pytest.mark.parametrize("locked, message", BAD_LOCKS, ids=[m[:40] for _, m in BAD_LOCKS])
def test_bad_locks_are_errors_naming_the_joint_and_file(locked, message):
    with pytest.raises(irb.ModelError, match=message) as info:
        load_urdf(PANDA, tool="panda_hand", locked=locked)
    assert str(PANDA) in str(info.value)
    count("malformed descriptions tried")


def test_a_default_lock_outside_the_limits_says_how_to_choose():
    text = _irb_with(_BRANCH.replace('lower="-1" upper="1"', 'lower="0.5" upper="1"'))
    with pytest.raises(irb.ModelError, match=r"joint 'j_extra' cannot be locked at 0.0 \(the "
                       r"default lock value; pass locked=\{'j_extra': value\}.*\[0.5, 1.0\]"):
        load_urdf(text, tool="tool0")
    assert load_urdf(text, tool="tool0", locked={"j_extra": 0.7}).locked == (("j_extra", 0.7),)


# Tool names ---------------------------------------------------------------------------------

def test_a_mistyped_tool_lists_the_links():
    for load in (load_urdf, irb.Robot.from_urdf):  # (the constructor fails before compiling)
        with pytest.raises(irb.ModelError, match=r"tool 'panda_hnd' names no link; did you "
                           r"mean 'panda_hand'\? the links are \['panda_link0', 'panda_link1'"
                           r".*'panda_rightfinger'\]"):
            load(PANDA, tool="panda_hnd")
    with pytest.raises(irb.ModelError, match=r"tool 'tool0' names no link; the links are"):
        load_urdf(PANDA, tool="tool0")  # the old silent fallback to the deepest link
    count("malformed descriptions tried", 3)


def test_no_tool_means_the_deepest_link():
    """Depth counts joints from the root; the Panda's deepest links (10 joints: hand_tcp,
    then the two fingers) tie, and the first in the file wins."""
    assert load_urdf(PANDA).tool_name == "panda_hand_tcp"
    assert load_urdf(IRB_TEXT).tool_name == "tool0"
    tcp = load_urdf(PANDA, tool="panda_hand_tcp")
    assert load_urdf(PANDA).content_hash() == tcp.content_hash()


# Links that move no mass -------------------------------------------------------------------

def _strip_inertials(text: str, links: list[str] | None = None) -> str:
    """Remove <inertial> from the named links (all if None): a kinematics-only URDF."""
    def strip(m: re.Match) -> str:
        if links is None or m.group(1) in links:
            return re.sub(r"<inertial>.*?</inertial>", "", m.group(0), flags=re.S)
        return m.group(0)
    return re.sub(r'<link name="([^"]+)">.*?</link>', strip, text, flags=re.S)


def test_a_urdf_without_inertials_warns_naming_the_links():
    """The issue's iiwa case (example-robot-data 6.0.0 ships no iiwa): M ≡ 0 without masses.
    The Panda with every <inertial> removed warns once, naming its moving links."""
    text = _strip_inertials(PANDA_TEXT)
    with pytest.warns(irb.ModelWarning) as record:
        chain = load_urdf(text, tool="panda_link8")
    (w,) = [w for w in record if "mass matrix is singular" in str(w.message)]
    msg = str(w.message)
    for k in range(1, 8):
        assert f"'panda_link{k}'" in msg and f"'panda_joint{k}'" in msg
    assert "no <inertial> element" in msg
    assert np.all(from_chain(chain).mass_matrix(np.zeros(7)) == 0)  # why it warns
    with pytest.raises(irb.ModelError, match=r"panda_link7.*mass matrix is singular.*"
                                             r"rejected because strict=True"):
        load_urdf(text, tool="panda_link8", strict=True)


def test_only_the_joints_that_move_nothing_are_named():
    """Links 6..7 and the hand without <inertial>: joint 7 moves nothing (M is singular);
    a massless link 3 with massive links after it leaves M regular, so no warning."""
    tail = ["panda_link7", "panda_link8", "panda_hand", "panda_hand_tcp", "panda_leftfinger",
            "panda_rightfinger"]
    with pytest.warns(irb.ModelWarning, match=r"joints \['panda_joint7'\] \(\['panda_link7',"):
        load_urdf(_strip_inertials(PANDA_TEXT, tail), tool="panda_hand")
    middle = _strip_inertials(PANDA_TEXT, ["panda_link3"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        chain = load_urdf(middle, tool="panda_hand")
    assert np.linalg.cond(from_chain(chain).mass_matrix(np.full(7, 0.3))) < 1e8


# Errors name the file ------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["urdf", "toml"])
def test_every_malformed_file_error_names_the_file(tmp_path, kind):
    cases = MALFORMED_URDF if kind == "urdf" else MALFORMED_TOML
    load = load_urdf if kind == "urdf" else load_dh
    for k, (case, text, message) in enumerate(cases):
        path = tmp_path / f"case{k}.{kind}"
        path.write_text(text)
        with pytest.raises(irb.ModelError, match=message) as info:
            load(path)
        assert str(path) in str(info.value), (case, str(info.value))
    count("malformed descriptions tried", len(cases))


# DH tables -------------------------------------------------------------------------------------

SCARA = (DATA / "scara_modified.toml").read_text()


def _with_top(line: str) -> str:
    return line + "\n" + SCARA


def test_dh_tool_transform_moves_the_tool_frame():
    """fk with ``tool = {xyz, rpy}`` is fk of the bare table times the URDF-convention
    transform (scipy's extrinsic xyz Euler angles are roll-pitch-yaw)."""
    xyz, rpy = [0.01, -0.02, 0.15], [0.3, -0.2, 1.1]
    bare = from_chain(load_dh(SCARA))
    tool = load_dh(_with_top(f"tool = {{xyz = {xyz}, rpy = {rpy}, name = 'gripper'}}"))
    assert tool.tool_name == "gripper" and load_dh(SCARA).tool_name == "link4"
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    t[:3, 3] = xyz
    q = np.random.default_rng(3).uniform(-1, 1, (20, 4))
    for row in q:
        assert_close(from_chain(tool).fk(row), bare.fk(row) @ t, KINEMATICS_TOL, what="fk")


BAD_DH = [
    ("unknown top-level key", _with_top("colour = 'red'"),
     r"unknown top-level key\(s\) \['colour'\]; expected \['convention', 'gravity', 'link', "
     r"'name', 'tool'\]"),
    ("tool not a table", _with_top("tool = [0, 0, 1]"), r"tool: expected a table"),
    ("tool unknown key", _with_top("tool = {xyz = [0, 0, 1], rpy = [0, 0, 0], scale = 2}"),
     r"tool: unknown key\(s\) \['scale'\]"),
    ("tool xyz of 2", _with_top("tool = {xyz = [0, 1]}"), r"tool: xyz: expected a list of 3"),
    ("tool rpy NaN", _with_top("tool = {rpy = [0, nan, 0]}"), r"tool: rpy: is NaN"),
]


@pytest.mark.parametrize("case, text, message", BAD_DH, ids=[c[0] for c in BAD_DH])
def test_bad_dh_tables_name_the_file(tmp_path, case, text, message):
    path = tmp_path / "robot.dh"
    path.write_text(text)
    with pytest.raises(irb.ModelError, match=re.escape(str(path)) + r": .*" + message):
        load_dh(path)
    with pytest.raises(irb.ModelError, match=r"<toml string>: .*" + message):
        load_dh(text)
    count("malformed descriptions tried")


def test_a_dh_path_is_a_path_whatever_its_suffix(tmp_path, monkeypatch):
    for name in ("robot.dh", "robot", "a=b.toml", "robot.txt"):
        path = tmp_path / name
        path.write_text(SCARA)
        assert load_dh(str(path)).source == str(path)
        assert load_dh(path).n == 4
    monkeypatch.chdir(tmp_path)
    assert load_dh("robot.dh").source == "robot.dh"  # relative, no directory part
    for missing in ("missing.dh", "missing", "a=c.toml"):
        with pytest.raises(irb.ModelError, match=rf"cannot read DH table '{missing}'"):
            load_dh(missing)
