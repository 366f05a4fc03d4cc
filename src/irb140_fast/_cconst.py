"""The constants of the C interface (status codes, kinds, sizes), read from the compiled library.

They are defined once, as enums and defines in ``csrc/irbf_model.h``, ``csrc/sim.h`` and the
generated IK header; cffi exposes them as attributes of ``lib``. Every robot's extension is
compiled from the same headers and templates, so the prebuilt IRB 140 module's values hold
for all of them. Nothing here retypes a number.
"""

from __future__ import annotations

from ._irb140 import lib

# Kernel status (irbf_model.h) and sizes.
OK = lib.IRBF_OK
ERR_INPUT = lib.IRBF_ERR_INPUT
ERR_OUTPUT = lib.IRBF_ERR_OUTPUT
MAX_DOF = lib.IRBF_MAX_DOF
TRAJ_MAX_COEF = lib.IRBF_TRAJ_MAX_COEF
SDIRK_SPLITS = lib.IRBF_SDIRK_SPLITS

# Simulator (sim.h): the Python names of its kinds, and its statuses.
CONTROLLER_KINDS = {"zero": lib.IRBF_CTRL_ZERO, "gravity": lib.IRBF_CTRL_GRAVITY,
                    "feedforward": lib.IRBF_CTRL_FEEDFORWARD, "flat": lib.IRBF_CTRL_FLAT,
                    "pd": lib.IRBF_CTRL_PD, "task": lib.IRBF_CTRL_TASK,
                    "lqr": lib.IRBF_CTRL_LQR}
INTEGRATORS = {"rk4": lib.IRBF_INT_RK4, "euler": lib.IRBF_INT_EULER,
               "sdirk3": lib.IRBF_INT_SDIRK3}
CONTROL_MODES = {"continuous": lib.IRBF_CONTROL_CONTINUOUS, "zoh": lib.IRBF_CONTROL_ZOH}
PATH_LINE, PATH_ARC = lib.IRBF_PATH_LINE, lib.IRBF_PATH_ARC
TASK_SINGULAR = lib.IRBF_TASK_SINGULAR
SIM_OK = lib.IRBF_SIM_OK
SIM_DIVERGED = lib.IRBF_SIM_DIVERGED
SIM_BAD_SETUP = lib.IRBF_SIM_BAD_SETUP
SIM_SINGULAR = lib.IRBF_SIM_SINGULAR
SIM_NO_CONVERGENCE = lib.IRBF_SIM_NO_CONVERGENCE
# What failed (irbf_sim_state.bad_what), as SimResult.diverged_quantity names it.
BAD_WHAT = {lib.IRBF_BAD_Q: "q", lib.IRBF_BAD_QD: "qd", lib.IRBF_BAD_Z: "integral",
            lib.IRBF_BAD_DYNAMICS: "dynamics", lib.IRBF_BAD_SINGULAR: "jacobian"}

# Closed-form IK (the generated <prefix>_ik.h, the same template for every robot): the status
# of one solution is a kind plus flag bits.
IK_VALID = lib.IRB140_IK_VALID
IK_UNREACHABLE = lib.IRB140_IK_UNREACHABLE
IK_JOINT_LIMITS = lib.IRB140_IK_JOINT_LIMITS
IK_WRIST_SINGULAR = lib.IRB140_IK_WRIST_SINGULAR
IK_ARM_SINGULAR = lib.IRB140_IK_ARM_SINGULAR
IK_SOLUTIONS = lib.IRB140_IK_SOLUTIONS
