"""The parameters a sweep can vary, and how one run's values change the nominal set-up.

Names (``j<k>`` is joint / link k, 1-based):

- simulation: ``dt`` (s), ``control_rate`` (Hz), ``duration`` (s), ``noise_q`` (rad),
  ``noise_qd`` (rad/s), ``blowup``, ``integrator``, ``control``; ``noise_seed`` (the
  simulator's noise seed);
- gains of the controller: ``k0``, ``k1``, ``ki`` (every joint);
- initial state: ``q0_offset``, ``qd0_offset`` (added to every joint's start, rad, rad/s),
  ``q0_offset_j<k>``, ``qd0_offset_j<k>`` (one joint);
- plant: ``payload_mass`` (kg at the tool, ``Robot.with_payload``), ``mass_scale`` (every
  link's mass, first moments and inertia: ``inertial_parameters`` × s), ``mass_scale_j<k>``
  (link k only), ``viscous`` (N·m·s/rad), ``coulomb`` (N·m) (every joint's friction);
- controller model (a mismatch: the controller's model differs from the plant): the same
  plant names prefixed ``model_`` (``model_payload_mass``, ``model_mass_scale``, …);
- selection: ``case`` (a case label of the scenario), ``controller`` (a controller name of
  ``irb140_fast.sim.by_name``, run on the case's trajectory and options).

Plant and model variants are new parameter vectors on the same compiled code
(``Robot.with_parameters`` / ``with_payload``): nothing compiles. When the plant varies and
the controller has no model of its own, it keeps the nominal robot (it does not learn the
payload).
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._typing import RobotLike
from ..sim import Controller, Trajectory, by_name
from ..sim.simulate import reference_start
from .distributions import Choice, Design, Distribution, Grid, LogUniform, Normal, Seeds, Uniform

MAX_JOINTS = 16
SIM = {"dt": "positive", "control_rate": "positive", "duration": "positive",
       "noise_q": "nonnegative", "noise_qd": "nonnegative", "blowup": "positive"}
TEXT = {"integrator", "control", "case", "controller"}
GAINS = {"k0", "k1", "ki"}
OFFSETS = {"q0_offset", "qd0_offset"}
PLANT = {"payload_mass": "nonnegative", "mass_scale": "positive", "viscous": "nonnegative",
         "coulomb": "nonnegative"}
PER_JOINT = re.compile(r"^(q0_offset|qd0_offset|mass_scale|model_mass_scale)_j([1-9][0-9]*)$")
NAMES = (sorted(SIM) + sorted(TEXT) + sorted(GAINS) + ["noise_seed"] + sorted(OFFSETS)
         + sorted(PLANT) + ["model_" + p for p in sorted(PLANT)]
         + ["q0_offset_j<k>", "qd0_offset_j<k>", "mass_scale_j<k>", "model_mass_scale_j<k>"])


def _bound(name: str) -> str | None:
    """"positive", "nonnegative", or None (any real) for a numeric parameter."""
    base = name[len("model_"):] if name.startswith("model_") else name
    m = PER_JOINT.match(name)
    if m:
        base = m.group(1).removeprefix("model_")
    return SIM.get(base) or PLANT.get(base) or ("nonnegative" if base in GAINS else None)


def joint_of(name: str) -> int | None:
    """The 1-based joint a per-joint name refers to, else None."""
    m = PER_JOINT.match(name)
    return int(m.group(2)) if m else None


def check(name: str, dist: Distribution) -> None:
    """Refuse an unknown name, a value type the parameter cannot take, or a range outside
    the parameter's domain (a negative mass, a zero step) — where the support is bounded."""
    known = (name in SIM or name in TEXT or name in GAINS or name in OFFSETS or name in PLANT
             or name == "noise_seed" or name.removeprefix("model_") in PLANT
             or PER_JOINT.match(name) is not None)
    if not known:
        raise ValueError(f"vary: unknown parameter {name!r}; expected one of {NAMES}")
    if not isinstance(dist, Distribution):
        raise TypeError(f"vary.{name}: expected a distribution (irb.sweep.uniform, grid, …), "
                        f"got {type(dist).__name__}")
    joint = joint_of(name)
    if joint is not None and joint > MAX_JOINTS:
        raise ValueError(f"vary.{name}: joint {joint} beyond the simulator's {MAX_JOINTS}")
    if name == "noise_seed":
        if not isinstance(dist, Seeds | Grid | Choice) or not all(
                isinstance(v, int) and not isinstance(v, bool) and v >= 0
                for v in getattr(dist, "values", ())):
            raise ValueError(f"vary.noise_seed: expected seeds() or a grid/choice of integers "
                             f">= 0, got {dist.describe()}")
        return
    if name in TEXT:
        if not isinstance(dist, Grid | Choice) or not all(isinstance(v, str)
                                                          for v in dist.values):
            raise ValueError(f"vary.{name}: expected a grid or choice of names, got "
                             f"{dist.describe()}")
        if name == "controller":
            for v in dist.values:
                by_name(v)  # ValueError naming the known controllers
        return
    if isinstance(dist, Seeds) or (isinstance(dist, Grid | Choice) and not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in dist.values)):
        raise ValueError(f"vary.{name}: expected numbers, got {dist.describe()}")
    _check_support(name, dist)


def _check_support(name: str, dist: Distribution) -> None:
    bound = _bound(name)
    if bound is None or isinstance(dist, Normal):  # unbounded support: checked per run
        return
    lowest = (min(dist.values) if isinstance(dist, Grid | Choice)
              else dist.low if isinstance(dist, Uniform | LogUniform | Design) else None)
    if lowest is None:
        return
    if (bound == "positive" and not lowest > 0) or (bound == "nonnegative" and lowest < 0):
        raise ValueError(f"vary.{name}: values must be {'> 0' if bound == 'positive' else '>= 0'}"
                         f", got {dist.describe()}")


@dataclass
class Setup:
    """The nominal run: plant, reference, controller, simulate options, and (scenarios)
    the set-up of every case by label (for the ``case`` parameter)."""

    robot: RobotLike
    trajectory: Trajectory
    controller: Controller
    options: dict[str, Any]  # simulate's keyword arguments
    label: str = ""
    cases: dict[str, Setup] = field(default_factory=dict)


def apply(setup: Setup, values: dict[str, object]
          ) -> tuple[RobotLike, Trajectory, Controller, dict[str, Any]]:
    """(plant, trajectory, controller, simulate options) of one run with ``values``."""
    if "case" in values:
        setup = setup.cases[str(values["case"])]
    ctrl = setup.controller
    if "controller" in values:
        ctrl = by_name(str(values["controller"]))
    if any(k in values for k in GAINS):
        ctrl = dataclasses.replace(ctrl, k0=_number(values, "k0", ctrl.k0),
                                   k1=_number(values, "k1", ctrl.k1),
                                   ki=_number(values, "ki", ctrl.ki))
    plant = _variant(setup.robot, values, "")
    model = ctrl.model if ctrl.model is not None else setup.robot
    varied_model = _variant(model, values, "model_")
    if varied_model is not model or (plant is not setup.robot and ctrl.model is None):
        ctrl = dataclasses.replace(ctrl, model=varied_model)
    return plant, setup.trajectory, ctrl, _options(setup, values)


def _number(values: dict[str, object], key: str,
            default: float | np.ndarray) -> float | np.ndarray:
    """``values[key]`` as a float (checked numeric by ``check``), else ``default``."""
    if key not in values:
        return default
    v = values[key]
    assert isinstance(v, int | float | np.number)  # check() refused anything else
    return float(v)


def _variant(robot: RobotLike, values: dict[str, object], prefix: str) -> RobotLike:
    """``robot`` with the plant parameters named ``prefix`` + name; ``robot`` itself if none."""
    scale = values.get(prefix + "mass_scale")
    links = {j: values[key] for j, key in enumerate(_joint_names(prefix + "mass_scale",
                                                                 robot.n), 1) if key in values}
    friction = {k: values[prefix + k] for k in ("viscous", "coulomb") if prefix + k in values}
    out = robot
    if scale is not None or links or friction:
        inertial: np.ndarray | None = None
        fric: np.ndarray | None = None
        if scale is not None or links:
            inertial = np.array(robot.inertial_parameters, dtype=np.float64)  # (n, 10)
            if scale is not None:
                inertial *= _number(values, prefix + "mass_scale", 1.0)
            for j in links:
                inertial[j - 1] *= _number(values, f"{prefix}mass_scale_j{j}", 1.0)
        if friction:
            fric = np.array(robot.friction_parameters, dtype=np.float64)  # (n, 3): armature,
            for col, key in ((1, "viscous"), (2, "coulomb")):            # viscous, Coulomb
                if key in friction:
                    fric[:, col] = _number(values, prefix + key, 0.0)
        out = out.with_parameters(inertial=inertial, friction=fric)
    mass = _number(values, prefix + "payload_mass", 0.0)
    if mass != 0.0:  # 0 kg is the robot itself
        out = out.with_payload(float(mass))
    return out


@functools.cache
def _joint_names(stem: str, n: int) -> tuple[str, ...]:
    """``stem``_j1 … ``stem``_j<n>: the per-joint parameter names."""
    return tuple(f"{stem}_j{j}" for j in range(1, n + 1))


def _options(setup: Setup, values: dict[str, object]) -> dict[str, Any]:
    opts = dict(setup.options)
    for key in SIM:
        if key in values:
            opts[key] = float(_number(values, key, 0.0))
    for key in ("integrator", "control"):
        if key in values:
            opts[key] = values[key]
    if "noise_seed" in values:
        seed = values["noise_seed"]
        assert isinstance(seed, int | np.integer)  # check(): seeds, or a list of integers
        opts["seed"] = int(seed)
    n = setup.robot.n
    for state in ("q0", "qd0"):
        joints = [(j, key) for j, key in enumerate(_joint_names(f"{state}_offset", n))
                  if key in values]
        if f"{state}_offset" not in values and not joints:
            continue  # a zero offset: the start as it is
        offset = np.zeros(n)
        offset += _number(values, f"{state}_offset", 0.0)
        for j, key in joints:  # (adding an absent joint's 0.0 would change no bit)
            offset[j] += _number(values, key, 0.0)
        if np.any(offset):
            start = opts.get(state)
            if start is None:  # simulate's default: the reference at its start
                q, qd = reference_start(setup.trajectory)
                start = q if state == "q0" else qd
            opts[state] = np.asarray(start, dtype=float) + offset
    return opts
