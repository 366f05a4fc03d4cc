"""``Sweep``: what to simulate (a scenario case, or robot / trajectory / controller / options),
what to vary, how many runs, from which seed — checked when it is built, so a bad
configuration is refused before anything runs.

A sweep pickles: the robot is held as a ``RobotSpec`` (the default IRB 140, a URDF path or
text, a DH file, or an in-memory chain) that every worker rebuilds, since the compiled cffi
objects do not pickle.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import pickle
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import Chain
from ..robot import IRB140, Robot
from ..sim import Controller, Trajectory
from ..sim.scenarios import SCENARIOS, SIM_OPTIONS
from . import parameters
from .distributions import Distribution, Grid, from_config

MAX_RUNS = 2 ** 31  # run indices are int64 in the tables; SeedSequence keys stay distinct
CONFIG_KEYS = {"runs", "seed", "scenario", "case", "controller", "options", "vary", "robot",
               "keep", "chunk_size"}


@dataclass(frozen=True)
class RobotSpec:
    """A picklable description of a robot: ``kind`` "default" (the packaged IRB 140),
    "urdf" (``source`` a path or the XML text, ``tool``), "dh" (``source`` a TOML path) or
    "chain" (``source`` an irb140_fast Chain). ``inertial`` (n, 10) and ``friction`` (n, 3),
    when set, are applied with ``Robot.with_parameters`` after loading, and ``tool_pose``
    (4, 4) with ``Robot.with_tool`` (a payload sits at the tool frame)."""

    kind: str = "default"
    source: str | Path | Chain | None = None
    tool: str = "tool0"
    inertial: tuple | None = None
    friction: tuple | None = None
    tool_pose: tuple | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("default", "urdf", "dh", "chain"):
            raise ValueError(f"robot: expected kind 'default', 'urdf', 'dh' or 'chain', got "
                             f"{self.kind!r}")
        if self.kind != "default" and self.source is None:
            raise ValueError(f"robot: kind {self.kind!r} needs a source (path, text or chain)")
        if (self.kind == "chain") != isinstance(self.source, Chain):
            raise ValueError(f"robot: kind {self.kind!r} with a source of type "
                             f"{type(self.source).__name__}; a Chain goes with kind 'chain' "
                             f"only")

    def build(self) -> Robot:
        """The Robot (compiled on first use for a non-default description, then cached)."""
        source = self.source
        if self.kind == "default":
            robot = IRB140()
        elif isinstance(source, Chain):
            robot = Robot.from_chain(source)
        elif source is None:  # refused in __post_init__
            raise ValueError(f"robot: kind {self.kind!r} needs a source")
        elif self.kind == "urdf":
            robot = Robot.from_urdf(source, tool=self.tool)
        else:
            robot = Robot.from_dh(source)
        if self.inertial is not None or self.friction is not None:
            robot = robot.with_parameters(
                inertial=None if self.inertial is None else np.array(self.inertial),
                friction=None if self.friction is None else np.array(self.friction))
        if self.tool_pose is not None:
            robot = robot.with_tool(np.array(self.tool_pose))
        return robot

    @classmethod
    def of(cls, robot: RobotSpec | Robot | str | Path) -> RobotSpec:
        """The description of a live ``robot`` (its chain; its run-time parameters if they
        differ from the description's)."""
        if isinstance(robot, RobotSpec):
            return robot
        if isinstance(robot, str | Path):
            path = Path(robot)
            return cls("dh" if path.suffix == ".toml" else "urdf", str(path))
        if not isinstance(robot, Robot):
            raise TypeError(f"robot: expected a Robot, a RobotSpec or a description path, got "
                            f"{type(robot).__name__}")
        default = IRB140()
        same = robot.chain.content_hash() == default.chain.content_hash()
        spec = cls("default") if same else cls("chain", robot.chain)
        base = spec.build() if not same else default
        inertial = _changed(robot.inertial_parameters, base.inertial_parameters)
        friction = _changed(robot.friction_parameters, base.friction_parameters)
        tool_pose = _changed(robot.tool_transform, base.tool_transform)
        if inertial is None and friction is None and tool_pose is None:
            return spec
        return cls(spec.kind, spec.source, spec.tool, inertial, friction, tool_pose)


def _changed(mine: np.ndarray, theirs: np.ndarray) -> tuple | None:
    """``mine`` as nested tuples (hashable, picklable) if it differs from ``theirs``."""
    return None if np.array_equal(mine, theirs) else tuple(map(tuple, mine.tolist()))


@dataclass(frozen=True)
class Sweep:
    """A declared sweep.

    Args:
        vary: parameter name → distribution (``irb.sweep.uniform``, ``grid``, …; names in
            ``irb140_fast.sweep.parameters``).
        runs: number of runs (≥ 1, and at least the number of grid cells).
        seed: root of every run's random numbers (run i draws from SeedSequence(seed)'s i-th
            child), ≥ 0.
        scenario, case: a scenario of ``irb140_fast.sim.scenarios.SCENARIOS`` and one of its
            case labels (default its first case); ``controller`` picks a case by controller
            name, as ``irb.run_scenario`` does.
        robot: the plant (default the IRB 140): a Robot, a RobotSpec or a description path.
        trajectory, controller: instead of a scenario, a Trajectory and a Controller (or a
            controller name; default "flat").
        options: ``simulate`` options (dt, control, control_rate, integrator, noise_q, …);
            with a scenario, also its builder's options (e.g. ``noise``).
        keep: full time series for the first ``keep`` runs (an int), or for the runs whose
            row (a dict) the predicate accepts (a picklable function); default none.
        chunk_size: runs per task (default: sized so a task costs about 0.3 s).
    """

    vary: Mapping[str, Distribution] = field(default_factory=dict)
    runs: int = 1
    seed: int = 0
    scenario: str | None = None
    case: str | None = None
    robot: RobotSpec | Robot | str | Path | None = None
    trajectory: Trajectory | None = None
    controller: Controller | str | None = None
    options: Mapping[str, object] = field(default_factory=dict)
    keep: int | Callable[[dict], bool] | None = None
    chunk_size: int | None = None
    #: The controller's own model, as a RobotSpec (set from ``controller.model``, which is
    #: stored as None: a Controller holds a live robot, which does not pickle).
    controller_model: RobotSpec | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "runs", _count(self.runs, "runs", 1, MAX_RUNS))
        set_(self, "seed", _count(self.seed, "seed", 0, 2 ** 63 - 1))
        if self.chunk_size is not None:
            set_(self, "chunk_size", _count(self.chunk_size, "chunk_size", 1, MAX_RUNS))
        if not isinstance(self.vary, Mapping):
            raise TypeError(f"vary: expected a mapping name → distribution, got "
                            f"{type(self.vary).__name__}")
        vary = {}
        for name, dist in self.vary.items():
            if not isinstance(name, str):
                raise TypeError(f"vary: expected parameter names (str), got {name!r}")
            vary[name] = from_config(name, dist)
            parameters.check(name, vary[name])
        set_(self, "vary", vary)
        self._check_target()
        set_(self, "options", dict(self.options))
        if self.robot is not None:
            set_(self, "robot", RobotSpec.of(self.robot))
        if self.trajectory is not None:  # a fresh copy: no cffi structs, so it pickles
            set_(self, "trajectory", Trajectory(self.trajectory.breaks,
                                                self.trajectory.coefficients))
        if isinstance(self.controller, Controller) and self.controller.model is not None:
            set_(self, "controller_model", RobotSpec.of(_live(self.controller.model)))
            set_(self, "controller", dataclasses.replace(self.controller, model=None))
        cells = math.prod(len(d.values) for d in vary.values() if isinstance(d, Grid))
        if cells > self.runs:
            raise ValueError(f"runs: {self.runs} is fewer than the {cells} grid cells; every "
                             f"cell needs a run")
        if self.keep is not None and not callable(self.keep):
            set_(self, "keep", _count(self.keep, "keep", 0, MAX_RUNS))

    def _check_target(self) -> None:
        if (self.scenario is None) == (self.trajectory is None):
            raise ValueError("expected either scenario=NAME (with case=LABEL) or "
                             "trajectory=… (with robot, controller, options), not "
                             f"{'both' if self.scenario is not None else 'neither'}")
        if self.scenario is not None:
            if self.scenario not in SCENARIOS:
                raise ValueError(f"scenario: expected one of {sorted(SCENARIOS)}, got "
                                 f"{self.scenario!r}")
            return
        if self.case is not None:
            raise ValueError("case: only with a scenario")
        if not isinstance(self.trajectory, Trajectory):
            raise TypeError(f"trajectory: expected a Trajectory, got "
                            f"{type(self.trajectory).__name__}")
        unknown = sorted(set(self.options) - SIM_OPTIONS)
        if unknown:
            raise ValueError(f"options: unknown simulate options {unknown}; expected some of "
                             f"{sorted(SIM_OPTIONS)}")
        if self.controller is not None and not isinstance(self.controller, Controller | str):
            raise TypeError(f"controller: expected a Controller or a name, got "
                            f"{type(self.controller).__name__}")

    @property
    def token(self) -> str:
        """Content hash of the sweep (what a checkpoint directory belongs to)."""
        return hashlib.sha256(pickle.dumps(self.describe(), protocol=4)).hexdigest()[:16]

    @property
    def robot_spec(self) -> RobotSpec | None:
        """The plant's description (None: the scenario's or the default robot)."""
        assert self.robot is None or isinstance(self.robot, RobotSpec)  # __post_init__
        return self.robot

    @property
    def grid_names(self) -> list[str]:
        return [k for k, d in self.vary.items() if isinstance(d, Grid)]

    def describe(self) -> dict:
        """JSON-ready description (sweep.json); a trajectory or Controller as its repr."""
        keep = self.keep if not callable(self.keep) else getattr(self.keep, "__qualname__",
                                                                  repr(self.keep))
        return {"runs": self.runs, "seed": self.seed, "scenario": self.scenario,
                "case": self.case,
                "controller": self.controller if isinstance(self.controller, str | None)
                else repr(self.controller),
                "robot": None if self.robot_spec is None else _describe_robot(self.robot_spec),
                "controller_model": None if self.controller_model is None
                else _describe_robot(self.controller_model),
                "trajectory": None if self.trajectory is None else
                _array_digest((self.trajectory.breaks, self.trajectory.coefficients)),
                "options": {k: _plain(v) for k, v in self.options.items()},
                "vary": {k: d.describe() for k, d in self.vary.items()}, "keep": keep}

    @classmethod
    def from_config(cls, config: Mapping, base: Path | None = None) -> Sweep:
        """A sweep from its TOML/dict form (schema in the README); relative robot paths are
        taken from ``base``."""
        unknown = sorted(set(config) - CONFIG_KEYS)
        if unknown:
            raise ValueError(f"config: unknown keys {unknown}; expected some of "
                             f"{sorted(CONFIG_KEYS)}")
        if "runs" not in config:
            raise ValueError("config: missing 'runs' (the number of runs, >= 1)")
        if "scenario" not in config:
            raise ValueError(f"config: missing 'scenario' (one of {sorted(SCENARIOS)})")
        args = {k: config[k] for k in ("runs", "seed", "scenario", "case", "controller",
                                        "keep", "chunk_size") if k in config}
        for key in ("vary", "options"):
            if not isinstance(config.get(key, {}), Mapping):
                raise ValueError(f"config: [{key}] must be a table")
        return cls(vary=dict(config.get("vary", {})), options=dict(config.get("options", {})),
                   robot=_robot_config(config.get("robot"), base), **args)

    @classmethod
    def from_toml(cls, path: str | Path) -> Sweep:
        """A sweep from a TOML file (README: "Sweeps")."""
        path = Path(path)
        try:
            config = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{path}: malformed TOML: {exc}") from None
        except OSError as exc:
            raise ValueError(f"{path}: cannot read the sweep configuration: {exc}") from None
        try:
            return cls.from_config(config, base=path.parent)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: {exc}") from None


def _count(x: object, name: str, low: int, high: int) -> int:
    if isinstance(x, bool) or not isinstance(x, int | np.integer):
        raise ValueError(f"{name}: expected an integer >= {low}, got {x!r}")
    if not low <= int(x) <= high:
        raise ValueError(f"{name}: expected an integer in [{low}, {high}], got {x!r}")
    return int(x)


def _robot_config(section: object, base: Path | None) -> RobotSpec | None:
    if section is None or section == {}:  # an empty [robot] table: the default
        return None
    if not isinstance(section, Mapping):
        raise ValueError(f"robot: expected a table (urdf = PATH, tool = NAME | dh = PATH), got "
                         f"{section!r}")
    unknown = sorted(set(section) - {"urdf", "dh", "tool"})
    kinds = [k for k in ("urdf", "dh") if k in section]
    if unknown or len(kinds) != 1:
        raise ValueError(f"robot: expected exactly one of urdf = PATH or dh = PATH (and tool "
                         f"for a URDF), got keys {sorted(section)}")
    path = Path(section[kinds[0]])
    if base is not None and not path.is_absolute():
        path = base / path
    if not path.is_file():
        raise ValueError(f"robot.{kinds[0]}: no such file {str(path)!r}")
    return RobotSpec(kinds[0], str(path), str(section.get("tool", "tool0")))


def _describe_robot(spec: RobotSpec) -> dict:
    source = spec.source
    if isinstance(source, Chain):
        source = source.content_hash()
    elif isinstance(source, Path):
        source = str(source)
    out: dict[str, object] = {"kind": spec.kind, "source": source, "tool": spec.tool}
    if spec.inertial is not None or spec.friction is not None or spec.tool_pose is not None:
        out["parameters"] = _array_digest((spec.inertial, spec.friction, spec.tool_pose))
    return out


def _live(model: object) -> Robot:
    """A controller's model as a Robot (its annotation is the RobotLike protocol)."""
    if not isinstance(model, Robot):
        raise TypeError(f"controller.model: expected a Robot, got {type(model).__name__}")
    return model


def _array_digest(obj: object) -> str:
    return hashlib.sha256(pickle.dumps(obj, protocol=4)).hexdigest()[:16]


def _plain(v: object) -> object:
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v if isinstance(v, bool | int | float | str | None | list) else repr(v)
