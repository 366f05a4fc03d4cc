"""The compiler's output: committed, fresh, deterministic, warning-free, and faithful.

Golden-file check in SymForce's manner (set IRB140_FAST_UPDATE_GENERATED=1 to rewrite), and
the generated C checked against evaluating the same sympy programs with Python's math module
through sympy's own printer (so the C printer is tested by an independent one).
"""

from __future__ import annotations

import difflib
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from irb140_fast.codegen.emit import write
from irb140_fast.codegen.kernels import KERNELS
from irb140_fast.codegen.program import Program, live_assignments
from irb140_fast.codegen.symbols import Symbols
from sympy.printing.pycode import PythonCodePrinter

import irb140_fast as irb
from irb140_fast.description import load_urdf
from irb140_fast.robot import DEFAULT_URDF

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "generated" / "irb140"
CSRC = Path(irb.__file__).parent / "csrc"


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("regen") / "irb140"
    write(load_urdf(DEFAULT_URDF), out, "irb140")
    return out


def test_committed_code_is_fresh(regenerated: Path) -> None:
    if os.environ.get("IRB140_FAST_UPDATE_GENERATED") == "1":
        shutil.rmtree(COMMITTED, ignore_errors=True)
        shutil.copytree(regenerated, COMMITTED)
    names = sorted(p.name for p in regenerated.iterdir())
    assert names == sorted(p.name for p in COMMITTED.iterdir())
    for name in names:
        new, old = (regenerated / name).read_text(), (COMMITTED / name).read_text()
        diff = "".join(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                            f"committed/{name}", f"regenerated/{name}"))
        assert not diff, f"generated/irb140 is stale; run `make generate`:\n{diff[:4000]}"


def test_generation_is_deterministic_across_hash_seeds(tmp_path: Path) -> None:
    script = ("import sys; from pathlib import Path; from irb140_fast.codegen.emit import write;"
              "from irb140_fast.description import load_urdf; from irb140_fast.robot import "
              "DEFAULT_URDF; write(load_urdf(DEFAULT_URDF), Path(sys.argv[1]), 'irb140')")
    for seed in ("1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-c", script, str(tmp_path / seed)], check=True, env=env)
    for f in (tmp_path / "1").iterdir():
        assert f.read_bytes() == (tmp_path / "12345" / f.name).read_bytes(), f.name


def test_banner_and_manifest(regenerated: Path) -> None:
    chain = load_urdf(DEFAULT_URDF)
    for name in ("irb140.c", "irb140.h"):
        head = (regenerated / name).read_text()[:400]
        assert "Do NOT modify by hand" in head and chain.content_hash() in head
    manifest = json.loads((regenerated / "manifest.json").read_text())
    assert manifest["chain_sha256"] == chain.content_hash()
    assert manifest["generator"]["sympy"] == sp.__version__
    for k in KERNELS:
        ops = manifest["kernels"][k.name]
        assert ops["total"] == sum(v for key, v in ops.items() if key != "total") > 0


def test_generated_c_compiles_without_warnings(regenerated: Path, tmp_path: Path) -> None:
    cc = shutil.which("gcc") or shutil.which("cc")
    for src in sorted(regenerated.glob("*.c")):
        result = subprocess.run(
            [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", str(src),
             f"-I{regenerated}", f"-I{CSRC}", "-o", str(tmp_path / (src.stem + ".o"))],
            capture_output=True, text=True)
        assert result.returncode == 0, result.stderr


def _python_kernel(kernel_name: str, chain: irb.Chain):
    """Evaluate a kernel's program with sympy's Python printer and the math module."""
    kernel = next(k for k in KERNELS if k.name == kernel_name)
    prog = Program()
    syms = Symbols.make(chain.n)
    outputs = [e for out in kernel.build(prog, chain, syms) for e in out]
    live = live_assignments(prog, outputs)
    rename = {s: sp.Symbol(s.name.replace("[", "_").replace("]", "")) for group in
              (syms.q, syms.qd, syms.qdd, syms.tau, syms.theta) for s in group}
    printer = PythonCodePrinter({"fully_qualified_modules": True})
    lines = [f"{sym.name} = {printer.doprint(sp.sympify(e).xreplace(rename))}"
             for sym, e in live]
    lines.append("out = [" + ", ".join(printer.doprint(sp.sympify(e).xreplace(rename))
                                       for e in outputs) + "]")
    code = compile("\n".join(lines), kernel_name, "exec")

    def run(**arrays: np.ndarray) -> np.ndarray:
        env = {"math": math}
        for name, values in arrays.items():
            env.update({f"{name}_{i}": float(v) for i, v in enumerate(values)})
        exec(code, env)  # noqa: S102 - our own generated program
        return np.array(env["out"], dtype=float)
    return run


@pytest.mark.parametrize("kernel", ["fk", "jacobian", "rnea", "mass_matrix", "coriolis",
                                    "gravity", "nle", "forward_dynamics", "jdot_qdot",
                                    "regressor"])
def test_c_matches_python_evaluation_of_the_program(kernel: str) -> None:
    robot = irb.IRB140()
    run = _python_kernel(kernel, robot.chain)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = robot.random_configuration(rng=rng)
        qd, qdd, tau = rng.normal(size=(3, 6)) * [[2.0], [5.0], [50.0]]
        args = {"fk": (q,), "jacobian": (q,), "mass_matrix": (q,), "gravity": (q,),
                "rnea": (q, qd, qdd), "coriolis": (q, qd), "nle": (q, qd),
                "forward_dynamics": (q, qd, tau), "jdot_qdot": (q, qd),
                "regressor": (q, qd, qdd)}[kernel]
        names = {"rnea": ("q", "qd", "qdd"), "forward_dynamics": ("q", "qd", "tau"),
                 "regressor": ("q", "qd", "qdd")}.get(kernel, ("q", "qd")[:len(args)])
        expected = run(theta=robot.theta, **dict(zip(names, args)))
        method = {"rnea": robot.inverse_dynamics}.get(kernel) or getattr(robot, kernel)
        got = np.ravel(method(*args))
        scale = max(1.0, float(np.abs(expected).max()))
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * scale)


def test_fk_over_the_whole_angle_range() -> None:
    """Angles at and near multiples of π/2 and up to 1e6 rad: the kernels' trigonometry
    against Pinocchio's, to 2e-15 absolute."""
    pin = pytest.importorskip("pinocchio")
    robot = irb.IRB140()
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF))
    data = model.createData()
    tool = model.getFrameId("tool0")
    rng = np.random.default_rng(11)
    k = rng.integers(-60000, 60000, size=(400, 6))
    special = k * (np.pi / 2) + rng.choice([0.0, 1e-9, -1e-9, np.pi / 4, -np.pi / 4],
                                            size=(400, 6))
    wide = rng.uniform(-1.0, 1.0, size=(400, 6)) * 10.0 ** rng.integers(-8, 7, size=(400, 1))
    for q in np.vstack([special, wide]):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(robot.fk(q), data.oMf[tool].homogeneous, rtol=0,
                                   atol=2e-15)
