"""Shared fixtures: a private kernel cache per session, the default robot, tolerances."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from support.figures import COUNTS, count


def _fresh_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh kernel cache for this run. Under pytest-xdist every worker shares the run's
    one (beside the workers' own temporary roots): a robot two workers need is compiled
    once, the other waiting on the cache's file lock and loading the entry it moved into
    place (the cache is safe for concurrent processes: tests/runtime)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = tmp_path_factory.getbasetemp().parent / "kernel-cache"
        shared.mkdir(exist_ok=True)
        return shared
    return tmp_path_factory.mktemp("kernel-cache")


@pytest.fixture(scope="session", autouse=True)
def _kernel_cache(tmp_path_factory: pytest.TempPathFactory):
    """Compile user robots into a fresh cache (``IRB140_FAST_TEST_CACHE`` to reuse one)."""
    old = os.environ.get("IRB140_FAST_CACHE")
    os.environ["IRB140_FAST_CACHE"] = os.environ.get(
        "IRB140_FAST_TEST_CACHE", str(_fresh_cache(tmp_path_factory)))
    yield
    if old is None:
        os.environ.pop("IRB140_FAST_CACHE", None)
    else:
        os.environ["IRB140_FAST_CACHE"] = old


@pytest.fixture(scope="session")
def irb140():
    import irb140_fast as irb

    return irb.IRB140()


@pytest.fixture(scope="session")
def robot(irb140):
    """The default IRB 140 (the same object as ``irb140``)."""
    return irb140


@pytest.fixture(scope="session")
def paper():
    """The paper's reference trajectory (rest to rest in 5 s), in ABB angles."""
    import irb140_fast as irb

    return irb.paper_trajectory()


@pytest.fixture(scope="session")
def urdf_path() -> Path:
    from irb140_fast.robot import DEFAULT_URDF

    return DEFAULT_URDF


# Compiled robots, shared by every test file (each new robot costs a few seconds) ----------

class RobotFactory:
    """Compile descriptions through the public constructors, once per content."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self._robots: dict = {}

    def _get(self, key: object, build):
        if key not in self._robots:
            import warnings

            from irb140_fast import ModelWarning

            with warnings.catch_warnings():  # warnings are tested in test_descriptions
                warnings.simplefilter("ignore", ModelWarning)
                self._robots[key] = build()
            count("robots compiled")
        return self._robots[key]

    def dh_file(self, path: Path):
        import irb140_fast as irb

        return self._get(("dh", str(path)), lambda: irb.Robot.from_dh(path))

    def dh_text(self, text: str, name: str):
        """Write the TOML to a file and load it with Robot.from_dh(path)."""
        import irb140_fast as irb

        path = self.tmp / f"{name}.toml"
        path.write_text(text)
        return self._get(("dh", text), lambda: irb.Robot.from_dh(path))

    def urdf_text(self, text: str, name: str, tool: str = "tool0"):
        import irb140_fast as irb

        path = self.tmp / f"{name}.urdf"
        path.write_text(text)
        return self._get(("urdf", text, tool), lambda: irb.Robot.from_urdf(path, tool=tool))

    def urdf_file(self, path: Path, tool: str | None = None, locked: dict | None = None):
        """Load the file itself (not a copy): a subprocess loading the same path, tool and
        locks finds it in the session's kernel cache."""
        import irb140_fast as irb

        key = ("urdf-file", str(path), tool, tuple(sorted((locked or {}).items())))
        return self._get(key, lambda: irb.Robot.from_urdf(path, tool=tool, locked=locked))

    def chain(self, chain):
        import irb140_fast as irb

        return self._get(("chain", chain.content_hash()), lambda: irb.Robot.from_chain(chain))


@pytest.fixture(scope="session")
def robots(tmp_path_factory: pytest.TempPathFactory, _kernel_cache) -> RobotFactory:
    return RobotFactory(tmp_path_factory.mktemp("descriptions"))


def example_robot_urdf(suffix: str) -> Path:
    """A URDF shipped by example-robot-data (the test extra), by the end of its path."""
    import importlib.metadata

    files = importlib.metadata.files("example-robot-data") or []
    (path,) = [f for f in files if str(f).endswith(suffix)]
    return Path(path.locate())


UR5_URDF = "ur_description/urdf/ur5_robot.urdf"
PANDA_URDF = "panda_description/urdf/panda.urdf"


@pytest.fixture(scope="session")
def ur5(robots):
    """The UR5 of example-robot-data at its flange ``tool0`` (6 joints, no closed-form IK)."""
    return robots.urdf_file(example_robot_urdf(UR5_URDF), tool="tool0")


@pytest.fixture(scope="session")
def panda(robots):
    """The Panda of example-robot-data at ``panda_hand``, its fingers locked at 0 (7 joints)."""
    return robots.urdf_file(example_robot_urdf(PANDA_URDF), tool="panda_hand")


def pytest_sessionfinish(session) -> None:
    """An xdist worker hands its figures to the controller (pytest_testnodedown)."""
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:
        workeroutput["irb140_fast_counts"] = dict(COUNTS)


@pytest.hookimpl(optionalhook=True)  # an xdist hook: no error without the plugin
def pytest_testnodedown(node, error) -> None:
    """(controller, under xdist) add a finished worker's figures to the run's."""
    for k, v in getattr(node, "workeroutput", {}).get("irb140_fast_counts", {}).items():
        count(k, v)


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    figures = ", ".join(f"{k}: {v}" for k, v in COUNTS.items() if v)
    if figures:
        terminalreporter.write_line(f"irb140_fast verification figures: {figures}")
