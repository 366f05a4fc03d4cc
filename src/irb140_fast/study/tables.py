"""Markdown tables of a scenario's runs, and the cells other tables share."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..sim.result import SimResult
    from ..sim.scenarios.base import ScenarioReport

__all__ = ["scenario_table", "status_cell"]


def _fmt(x: float) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:.3g}"


def status_cell(res: SimResult) -> str:
    if res.ok:
        return "ok"
    if res.status == "singular":
        return f"**singular** Jacobian at t = {res.diverged_at_s:.4g} s"
    assert res.diverged_joint is not None  # named by every other failed status
    if res.status == "not_converged":
        return (f"**not converged** (implicit solver) at t = {res.diverged_at_s:.4g} s, "
                f"joint {res.diverged_joint + 1} ({res.diverged_quantity})")
    if res.status == "unstable":
        assert res.loop is not None
        return (f"**unstable** ({res.integrator if res.control != 'zoh' else 'sampled loop'}, "
                f"ρ = {res.loop['spectral_radius']:.2g}, joint {res.diverged_joint + 1})")
    return (f"**diverged** at t = {res.diverged_at_s:.4g} s, joint {res.diverged_joint + 1} "
            f"({res.diverged_quantity})")


def _saturation_cell(res: SimResult) -> str:
    busy = [(j, s) for j, s in enumerate(res.saturation_time_s) if s > 0]
    if not res.ok:
        return "—"
    return ", ".join(f"j{j + 1} {s:.3g}" for j, s in busy) or "0"


def _limit_cell(res: SimResult) -> str:
    if not res.ok:
        return "—"
    if res.first_joint_limit is None:
        return "none"
    t, j = res.first_joint_limit
    return f"j{j + 1} at {t:.3g} s"


def scenario_table(report: ScenarioReport) -> str:
    """Markdown table of a joint-space scenario: per joint max / RMS error (rad), peak
    torque, saturation, steps."""
    n = len(report.runs[0][1].joint_names) if report.runs else 6
    head = (["case", "controller", "integration", "status"]
            + [f"j{j + 1} max / RMS (rad)" for j in range(n)]
            + ["final max \\|e\\| (rad)", "peak \\|τ\\| (N·m)", "saturated (s)",
               "first joint-limit exit", "steps", "wall (ms)"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for case, res in report.runs:
        how = (f"{res.integrator}, {res.control}" + (f" {1 / res.sample_period_s:g} Hz"
                                                    if res.control == "zoh" else "")
               + (f", dt {res.dt:g} s" if res.integrator in ("rk4", "euler", "sdirk3") else ""))
        cells = [case.label, res.controller, how, status_cell(res)]
        emax, erms = res.max_abs_error_rad_per_joint, res.rms_error_rad_per_joint
        cells += [f"{_fmt(a)} / {_fmt(b)}" if res.ok else "—" for a, b in zip(emax, erms)]
        cells += [_fmt(float(np.max(res.final_error_rad_per_joint))), _fmt(res.max_abs_torque_nm),
                  _saturation_cell(res), _limit_cell(res), str(res.steps),
                  f"{res.wall_time_s * 1e3:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
