"""irb140_fast: generated C kinematics and dynamics for serial robots (ABB IRB 140 first).

    import irb140_fast as irb
    robot = irb.IRB140()
    tau = robot.inverse_dynamics(q, qd, qdd)
"""

import importlib
import sys
from typing import TYPE_CHECKING

from . import errors
from .conventions import abb_to_paper, paper_to_abb
from .errors import ModelError, ModelWarning, SimulationDivergedError, SimulationNotConvergedError
from .kinematics import cartesian, ik
from .model import Chain, Joint
from .robot import IRB140, Robot
from .sim import (
    SimResult,
    Trajectory,
    hold,
    paper_trajectory,
    quintic,
    rest_to_rest,
    simulate,
    via_points,
)
from .sim.scenarios import SCENARIOS, run_scenario, scenario_report
from .sim.stepper import Stepper

if TYPE_CHECKING:  # served by __getattr__ on first use
    from . import identify as identify
    from . import sweep as sweep

# `import irb140_fast.ik` / `.cartesian` keep working: the modules moved into kinematics/.
sys.modules[f"{__name__}.ik"] = ik
sys.modules[f"{__name__}.cartesian"] = cartesian

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """``irb.identify`` and ``irb.sweep`` on first use: they need optional dependencies
    (scipy; pandas and dask), which ``import irb140_fast`` does not."""
    if name in ("identify", "sweep"):
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["errors", "cartesian", "ik", "IRB140", "Robot", "Chain", "Joint", "ModelError",
           "ModelWarning", "paper_to_abb", "abb_to_paper", "__version__",
           "simulate", "run_scenario", "scenario_report", "SCENARIOS", "Stepper",
           "SimulationDivergedError", "SimulationNotConvergedError", "SimResult", "Trajectory",
           "quintic", "rest_to_rest", "via_points", "hold", "paper_trajectory"]
