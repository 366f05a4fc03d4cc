"""The IK compiler beyond the IRB 140: class detection, a general member of the class
(lateral offset, reversed axis 3, tilted axis 6, joint offsets, tilted base, odd tool), a
robot outside the class, and determinism of the emitted C.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from irb140_fast.codegen.emit import ik_declarations, write_ik
from irb140_fast.codegen.ik_class import ik_class_reason, opw_geometry
from irb140_fast.codegen.ik_opw import emit_ik
from support.ik_robots import irb140_chain, offset_wrist_chain, variant_chain
from test_ik_reference import check_against_reference

import irb140_fast as irb
from irb140_fast import ik as ikm

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict[str, irb.Robot]:
    """Compile both robots into a fresh cache (never a stale entry from an older generator).

    The build runs from a directory outside the venv and the cache: runtime builds with
    either below the working directory fail in _cffi_build._rel (reported upstream)."""
    cache, cwd = tmp_path_factory.mktemp("cache"), tmp_path_factory.mktemp("cwd")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("IRB140_FAST_CACHE", str(cache))
        mp.chdir(cwd)
        return {"variant": irb.Robot.from_chain(variant_chain()),
                "offset_wrist": irb.Robot.from_chain(offset_wrist_chain())}


def test_class_detection_names_the_reason() -> None:
    assert ik_class_reason(irb140_chain()) is None
    assert ik_class_reason(variant_chain()) is None
    assert "do not meet in one point" in ik_class_reason(offset_wrist_chain())
    c = irb140_chain()
    js = list(c.joints)
    cases = {
        "axes 2 and 3 are not parallel": (2, dict(axis=(0.0, 0.6, 0.8))),
        "axis 1 is not perpendicular to axis 2": (1, dict(axis=(0.0, 0.6, 0.8))),
        "axis 4 is not perpendicular to axis 5": (4, dict(axis=(0.6, 0.8, 0.0))),
    }
    for why, (k, change) in cases.items():
        bad = list(js)
        bad[k] = dataclasses.replace(js[k], **change)
        assert why in ik_class_reason(dataclasses.replace(c, joints=tuple(bad)))
    assert "has 5 joints" in ik_class_reason(dataclasses.replace(c, joints=tuple(js[:5])))
    prismatic = list(js)
    prismatic[0] = dataclasses.replace(js[0], type="prismatic")
    assert "6R" in ik_class_reason(dataclasses.replace(c, joints=tuple(prismatic)))


def test_extracted_geometry_of_the_irb140() -> None:
    g = opw_geometry(irb140_chain())
    # Table 1: a1 = 70 mm, d1 = 352 mm, a2 = 360 mm, d4 = 380 mm, wrist to flange 65 mm;
    # the URDF's ±65 mm of joints 3 and 4 cancel (b = 0).
    assert g.b == 0.0 and g.s3 == 1.0 and g.beta == 0.0
    assert g.p2 == pytest.approx((0.352, 0.070), abs=1e-15)
    assert g.l2 == pytest.approx(0.360, abs=1e-15) and g.l3 == pytest.approx(0.380, abs=1e-15)
    assert np.linalg.norm(g.w_tool) == pytest.approx(0.065, abs=1e-15)
    g2 = opw_geometry(variant_chain())
    assert g2.b == pytest.approx(0.05) and g2.s3 == -1.0 and g2.beta == pytest.approx(0.3)


def test_emitted_ik_is_deterministic_and_committed() -> None:
    chain = irb140_chain()
    first, second = emit_ik(chain, "irb140"), emit_ik(chain, "irb140")
    assert first == second
    header, source, ops = first
    gen = ROOT / "generated" / "irb140"
    assert (gen / "irb140_ik.h").read_text() == ik_declarations(header, "irb140")
    assert (gen / "irb140_ik.c").read_text() == source
    assert ops["total"] > 0


def test_no_ik_files_outside_the_class(tmp_path: Path) -> None:
    (tmp_path / "r_ik.c").write_text("stale")
    assert write_ik(offset_wrist_chain(), tmp_path, "r") == {}
    assert not (tmp_path / "r_ik.c").exists() and not (tmp_path / "r_ik.h").exists()
    entries = write_ik(variant_chain(), tmp_path, "r")
    assert set(entries) == {"ik"} and (tmp_path / "r_ik.c").exists()


def test_general_member_of_the_class(built: dict) -> None:
    robot = built["variant"]
    rng = np.random.default_rng(3)
    lim = robot.joint_limits
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(20_000, 6))
    T = robot.fk(q)
    sols, status = ikm.solutions(robot, T)
    solved = (status & 3) != ikm.UNREACHABLE
    err = np.abs(robot.fk(sols[solved]) - np.repeat(T[:, None], 8, axis=1)[solved])
    assert err.max() < 1e-10
    gap = np.nan_to_num(np.abs(np.remainder(sols - q[:, None] + np.pi, 2 * np.pi) - np.pi)
                        .max(axis=2), nan=np.inf).min(axis=1)
    regular = np.linalg.svd(robot.jacobian(q), compute_uv=False)[:, -1] > 1e-3
    assert np.all(gap[regular] < 1e-8)
    assert np.abs(robot.ik(T[:500], seed=q[:500]) - q[:500])[regular[:500]].max() < 1e-8
    for k in range(3):
        check_against_reference(robot, T[k], rng)


def test_wrist_singularity_of_the_general_member(built: dict) -> None:
    robot = built["variant"]
    g = opw_geometry(robot.chain)
    q = np.array([0.2, 0.1, -0.3, 0.5, -g.beta - g.offsets[4], 0.3])  # θ5 + β = 0
    T = robot.fk(q)
    seed = np.array([0.0, 0.0, 0.0, 1.3, 0.0, 0.0])
    got = robot.ik(T, seed=seed)
    assert got[3] == pytest.approx(1.3, abs=1e-12)
    assert np.abs(robot.fk(got) - T).max() < 1e-10


def test_robot_outside_the_class(built: dict) -> None:
    robot = built["offset_wrist"]
    assert not ikm.has_closed_form(robot)
    T = robot.fk(np.array([0.2, 0.3, -0.4, 0.5, 0.6, 0.7]))
    with pytest.raises(ikm.IKUnavailableError, match="no closed-form IK: .*do not meet in one "
                                                    "point.*numerical_ik"):
        robot.ik(T, method="closed_form")
    auto = robot.ik(T, seed=np.array([0.25, 0.25, -0.35, 0.45, 0.65, 0.65]))  # numerical
    assert np.abs(robot.fk(auto) - T).max() < 1e-9
    q = ikm.numerical_ik(robot, T, seed=np.array([0.25, 0.25, -0.35, 0.45, 0.65, 0.65]))
    assert np.abs(robot.fk(q) - T).max() < 1e-10
    with pytest.raises(ikm.IKError, match="numerical IK did not converge"):
        far = T.copy()
        far[:3, 3] *= 3
        ikm.numerical_ik(robot, far, max_iter=30)
