"""Compare every kernel of a compiled robot with the NumPy oracle (and Pinocchio if given)."""

from __future__ import annotations

import numpy as np

from support.figures import count
from support.tolerances import DYNAMICS_RTOL, KINEMATICS_TOL, assert_close


def random_states(robot, rng: np.random.Generator, count_: int) -> dict[str, np.ndarray]:
    """Positions uniform within the limits, velocities / accelerations / torques N(0, 1)."""
    n = robot.n
    return {"q": robot.random_configuration(count_, rng), "qd": rng.normal(size=(count_, n)),
            "qdd": rng.normal(size=(count_, n)), "tau": rng.normal(size=(count_, n))}


def compare_with_oracle(robot, oracle, rng: np.random.Generator, states: int = 60,
                        coriolis_states: int = 10, frames_oracle=None, pin=None) -> None:
    """Batch kernels against the oracle at ``states`` random states, the Christoffel
    Coriolis matrix (complex-step oracle, slower) at the first ``coriolis_states``.

    ``frames_oracle`` (built from the robot's Chain) checks fk_all, whose frames are the
    chain's joint frames; ``pin`` (a PinReference) is checked on every kernel as well.
    """
    s = random_states(robot, rng, states)
    q, qd, qdd, tau = s["q"], s["qd"], s["qdd"], s["tau"]
    got = {
        "fk": robot.fk(q), "jacobian": robot.jacobian(q), "jdot_qdot": robot.jdot_qdot(q, qd),
        "inverse_dynamics": robot.inverse_dynamics(q, qd, qdd),
        "mass_matrix": robot.mass_matrix(q), "gravity": robot.gravity(q),
        "nle": robot.nle(q, qd), "forward_dynamics": robot.forward_dynamics(q, qd, tau),
        "fk_all": robot.fk_all(q),
    }
    want = {
        "fk": [oracle.fk(x) for x in q], "jacobian": [oracle.jacobian(x) for x in q],
        "jdot_qdot": [oracle.jdot_qdot(x, v) for x, v in zip(q, qd, strict=True)],
        "inverse_dynamics": [oracle.rnea(*r) for r in zip(q, qd, qdd, strict=True)],
        "mass_matrix": [oracle.mass_matrix(x) for x in q],
        "gravity": [oracle.gravity_torques(x) for x in q],
        "nle": [oracle.nle(x, v) for x, v in zip(q, qd, strict=True)],
        "forward_dynamics": [oracle.forward_dynamics(*r) for r in zip(q, qd, tau, strict=True)],
    }
    if frames_oracle is not None:
        want["fk_all"] = [frames_oracle.fk_all(x) for x in q]
    for name, value in want.items():
        tol = KINEMATICS_TOL if name in ("fk", "jacobian", "jdot_qdot", "fk_all") \
            else DYNAMICS_RTOL
        assert_close(got[name], np.array(value), tol, batch=True, what=f"{robot.name} {name}")
    k = coriolis_states
    c = robot.coriolis(q[:k], qd[:k])
    assert_close(c, np.array([oracle.coriolis(x, v) for x, v in zip(q[:k], qd[:k], strict=True)]),
                 DYNAMICS_RTOL, batch=True, what=f"{robot.name} coriolis")
    count("random states compared", states)
    if pin is not None:
        for name in got:
            args = {"fk": (q,), "jacobian": (q,), "jdot_qdot": (q, qd), "fk_all": (q,),
                    "inverse_dynamics": (q, qd, qdd), "mass_matrix": (q,), "gravity": (q,),
                    "nle": (q, qd), "forward_dynamics": (q, qd, tau)}[name]
            ref = pin.evaluate("rnea" if name == "inverse_dynamics" else name, *args)
            tol = KINEMATICS_TOL if name in ("fk", "jacobian", "jdot_qdot", "fk_all") \
                else DYNAMICS_RTOL
            assert_close(got[name], ref, tol, batch=True, what=f"{robot.name} {name} vs pin")
        assert_close(c, pin.evaluate("coriolis", q[:k], qd[:k]), DYNAMICS_RTOL, batch=True,
                     what=f"{robot.name} coriolis vs pin")
