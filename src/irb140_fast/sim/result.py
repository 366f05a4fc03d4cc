"""What a simulation returns: sampled arrays, error summaries and how the run ended."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._cconst import SDIRK_SPLITS


@dataclass
class SimResult:
    """One simulation run.

    Arrays hold the samples up to the last valid state (a diverged run stops before the
    step that blew up): ``t`` (N,) s; ``q``, ``qd``, ``qdd`` (N, n) plant position,
    velocity, acceleration (rad, rad/s, rad/s²); ``tau`` (N, n) applied torque, N·m;
    ``q_ref`` (N, n) the reference.

    ``status`` is "ok"; "diverged" (a state became non-finite or beyond the blow-up bound:
    ``diverged_at_s``, ``diverged_joint``, ``diverged_quantity`` say when and where); or
    "unstable" (the state stayed bounded, through torque saturation, but the linearised loop
    is unstable at this step or control rate: ``loop``, see ``stability``); or "singular" (the
    task-space controller's Jacobian became singular at ``diverged_at_s``: the control law is
    undefined there, so the run stopped); or "not_converged" (the implicit integrator's Newton
    iteration failed at ``diverged_at_s`` even on its step split 2^5 times: the state is valid,
    the step unsolved; ``diverged_joint`` and ``diverged_quantity`` name the least converged
    component). Error summaries are NaN unless "ok", so no number
    from a blown-up state is ever reported.

    A run not recorded (``simulate(..., record=False)``, what a sweep does) has empty arrays
    (0 samples) and ``figures``: its error and torque figures over every sample, computed in
    the C loop by the same formulas (the same bits as from the arrays).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    status: str
    steps: int
    wall_time_s: float
    controller: str
    integrator: str
    control: str
    dt: float
    sample_period_s: float
    joint_names: list[str]
    saturation_time_s: np.ndarray
    joint_limit_time_s: np.ndarray
    first_joint_limit: tuple[float, int] | None = None
    diverged_at_s: float | None = None
    diverged_joint: int | None = None
    diverged_quantity: str | None = None
    loop: dict | None = None
    scenario: str = ""
    case: str = ""
    notes: dict = field(default_factory=dict)
    #: record=False: "samples", "t_end" (s) and per joint (n,) "max_error", "rms_error",
    #: "final_error" (rad), "max_torque" (N·m); None when the arrays were recorded.
    figures: dict | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def message(self) -> str:
        """One line: how the run ended."""
        if self.ok:
            return f"ok: {self.steps} steps to t = {self.t_end:.6g} s"
        if self.status == "singular":
            return (f"singular: the task-space controller's Jacobian is singular at t = "
                    f"{self.diverged_at_s:.6g} s (1-norm condition number above its "
                    f"max_condition); the run stopped after {self.steps} steps, no figures "
                    "are reported")
        # every failed status but "singular" names its joint (and "unstable" its loop)
        assert self.diverged_joint is not None
        name = self.joint_names[self.diverged_joint]
        if self.status == "not_converged":
            return (f"not converged at t = {self.diverged_at_s:.6g} s: {self.integrator}'s "
                    f"implicit Newton iteration did not converge even on substeps of "
                    f"dt/{2 ** SDIRK_SPLITS} "
                    f"(dt = {self.dt:g} s; least converged: {self.diverged_quantity} of joint "
                    f"{self.diverged_joint + 1} ({name})); the state stayed valid, the run "
                    f"stopped after {self.steps} steps, no figures are reported")
        if self.status == "unstable":
            assert self.loop is not None
            how = (f"the loop sampled at {1 / self.sample_period_s:g} Hz (zero-order hold)"
                   if self.control == "zoh" else f"{self.integrator} at dt = {self.dt:g} s")
            return (f"unstable: {how} is unstable for this controller (one-step spectral radius "
                    f"{self.loop['spectral_radius']:.3g}; fastest loop pole "
                    f"{self.loop['fastest_pole_per_s']:.3g} 1/s, joint {self.diverged_joint + 1}"
                    f" ({name})); the state stayed bounded only through torque saturation, so "
                    "no figures are reported")
        return (f"diverged at t = {self.diverged_at_s:.6g} s: {self.diverged_quantity} of joint "
                f"{self.diverged_joint + 1} ({name}) became non-finite or exceeded the blow-up "
                f"bound after {self.steps} steps ({self.integrator}, dt = {self.dt:g} s)")

    @property
    def samples(self) -> int:
        """Samples taken (recorded or, with ``figures``, only summarised)."""
        return int(self.figures["samples"]) if self.figures is not None else int(self.t.size)

    @property
    def t_end(self) -> float:
        """Time of the last sample, s (NaN if none)."""
        if self.figures is not None:
            return float(self.figures["t_end"])
        return float(self.t[-1]) if self.t.size else float("nan")

    @property
    def error(self) -> np.ndarray:
        """(N, n) tracking error q − q_ref, rad."""
        return self.q - self.q_ref

    def _per_joint(self, reduce: str, values: np.ndarray, figure: str = "") -> np.ndarray:
        """Reduce (N, n) values over time (or take ``figures[figure]``); NaN for a diverged
        or empty run."""
        if not self.ok or self.samples == 0:
            return np.full(len(self.joint_names), np.nan)
        if self.figures is not None:
            return np.array(self.figures[figure], dtype=np.float64)
        if reduce == "max":
            return np.max(np.abs(values), axis=0)
        return np.sqrt(np.mean(values ** 2, axis=0))

    @property
    def max_abs_error_rad_per_joint(self) -> np.ndarray:
        return self._per_joint("max", self.error, "max_error")

    @property
    def max_abs_error_rad(self) -> float:
        return float(np.max(self.max_abs_error_rad_per_joint))

    @property
    def rms_error_rad_per_joint(self) -> np.ndarray:
        return self._per_joint("rms", self.error, "rms_error")

    @property
    def rms_error_rad(self) -> float:
        """Over all samples and joints."""
        return float(np.sqrt(np.mean(self.rms_error_rad_per_joint ** 2)))

    @property
    def final_error_rad_per_joint(self) -> np.ndarray:
        return self._per_joint("max", self.error[-1:], "final_error")

    @property
    def max_abs_torque_nm_per_joint(self) -> np.ndarray:
        return self._per_joint("max", self.tau, "max_torque")

    @property
    def max_abs_torque_nm(self) -> float:
        return float(np.max(self.max_abs_torque_nm_per_joint))

    def _duration(self) -> float:
        if self.figures is not None:
            return float(self.figures["t_end"] - self.figures["t_start"])
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def summary(self) -> dict:
        """JSON-ready summary; error and torque figures are null for a diverged run."""
        def num(x: float) -> float | None:
            return None if not np.isfinite(x) else float(x)

        def vec(a: np.ndarray) -> list | None:
            return None if not self.ok else [float(v) for v in a]

        first = self.first_joint_limit
        return {
            "scenario": self.scenario,
            "case": self.case,
            "controller": self.controller,
            "status": self.status,
            "message": self.message,
            "steps": int(self.steps),
            "samples": self.samples,
            "duration_s": self._duration(),
            "wall_time_s": float(self.wall_time_s),
            "integrator": self.integrator,
            "control": self.control,
            "dt_s": float(self.dt),
            "sample_period_s": float(self.sample_period_s),
            "max_abs_error_rad": num(self.max_abs_error_rad),
            "max_abs_error_rad_per_joint": vec(self.max_abs_error_rad_per_joint),
            "rms_error_rad": num(self.rms_error_rad),
            "rms_error_rad_per_joint": vec(self.rms_error_rad_per_joint),
            "final_error_rad_per_joint": vec(self.final_error_rad_per_joint),
            "max_abs_torque_nm": num(self.max_abs_torque_nm),
            "max_abs_torque_nm_per_joint": vec(self.max_abs_torque_nm_per_joint),
            "saturation_time_s_per_joint": [float(v) for v in self.saturation_time_s],
            "joint_limit_time_s_per_joint": [float(v) for v in self.joint_limit_time_s],
            "first_joint_limit": None if first is None else
            {"time_s": float(first[0]), "joint": int(first[1]) + 1},
            "diverged_at_s": self.diverged_at_s,
            "diverged_joint": None if self.diverged_joint is None else self.diverged_joint + 1,
            "diverged_quantity": self.diverged_quantity,
            "loop": self.loop,
            "notes": self.notes,
        }
