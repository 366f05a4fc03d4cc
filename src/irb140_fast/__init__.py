"""irb140_fast: generated C kinematics and dynamics for serial robots (ABB IRB 140 first).

    import irb140_fast as irb
    robot = irb.IRB140()
    tau = robot.inverse_dynamics(q, qd, qdd)
"""

from .conventions import abb_to_paper, paper_to_abb
from .model import Chain, Joint, ModelError, ModelWarning
from .robot import IRB140, Robot

__version__ = "0.1.0"

__all__ = ["IRB140", "Robot", "Chain", "Joint", "ModelError", "ModelWarning",
           "paper_to_abb", "abb_to_paper", "__version__"]
