"""The identification loop's report: three figures, summary.md and summary.json."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # (identify imports scipy.signal: ~0.5 s the default study need not pay)
    from ..identify.loop import LoopResult

FIGURES = ("torques.png", "parameters.png", "tracking.png")


def summary(result: LoopResult) -> dict:
    """The loop's numbers (plain JSON types)."""
    c, ident = result.config, result.identification
    truth = result.true_base()
    z = (ident.base - truth) / ident.std
    track = {name: {"status": r.status, "rms_error_rad": r.rms_error_rad,
                    "max_abs_error_rad": r.max_abs_error_rad,
                    "rms_error_rad_per_joint": r.rms_error_rad_per_joint.tolist()}
             for name, r in result.tracking.items()}
    return {
        "robot": result.nominal.name,
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(c).items()},
        "base_parameter_count": result.base.count,
        "standard_parameter_count": int(result.base.matrix.shape[1]),
        "excitation_condition_number": result.train.excitation.condition_number,
        "excitation_initial_condition_number": result.train.excitation.initial_condition_number,
        "samples": int(result.train.t.size),
        "noise_std_estimate_nm": ident.noise_std.tolist(),
        "validation_rms_vs_measured_nm": result.validation_rms("measured").tolist(),
        "validation_rms_vs_true_nm": result.validation_rms("true").tolist(),
        "nominal_validation_rms_vs_true_nm": np.sqrt(np.mean(
            (result.nominal_predicted - result.validation.tau) ** 2, axis=0)).tolist(),
        "base_error_in_std": {"rms": float(np.sqrt(np.mean(z ** 2))),
                              "max_abs": float(np.abs(z).max())},
        "consistent": ident.consistent,
        "mass_matrix_positive_definite": result.mass_matrix_pd(),
        "tracking_ratio_identified_to_true": (
            result.tracking["identified"].rms_error_rad / result.tracking["true"].rms_error_rad
            if result.tracking else None),
        "tracking": track,
        "tracking_sensitivity": _sensitivity(result),
        "timings_s": result.timings_s,
    }


def _sensitivity(result: LoopResult) -> list[dict]:
    """Per fraction s of the identified model's parameter error kept, the tracking RMS error
    and its ratio to the true model's."""
    if not result.tracking:
        return []
    true = result.tracking["true"].rms_error_rad
    return [{"fraction": s, "status": r.status, "rms_error_rad": r.rms_error_rad,
             "ratio_to_true": r.rms_error_rad / true}
            for s, r in sorted(result.sensitivity.items(), reverse=True)]


def write_report(out: str | Path, result: LoopResult, dpi: int = 80) -> dict:
    """Write the figures, summary.json and summary.md into ``out`` (created); the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = summary(result)
    files = _figures(out, result, dpi)
    data["figures"] = files
    (out / "summary.json").write_text(json.dumps(data, indent=1))
    (out / "summary.md").write_text(markdown(data))
    return data


def markdown(data: dict) -> str:
    c, f = data["config"], _numbers
    lines = [
        f"# Identification of the {data['robot']} on simulated data",
        "",
        f"The true robot: links scaled by 1 ± {c['mass_spread']:g}, a {c['payload_kg']:g} kg "
        "payload, viscous and Coulomb friction the nominal model lacks. Excitation: "
        f"{c['harmonics']} harmonics at {c['base_frequency']:g} Hz, condition number "
        f"{data['excitation_condition_number']:.4g} (start "
        f"{data['excitation_initial_condition_number']:.4g}); measured at {c['rate']:g} Hz "
        f"({data['samples']} samples) with σ_q = {c['sigma_q']:g} rad, σ_τ = "
        f"{c['sigma_tau']:g} N·m. {data['base_parameter_count']} base parameters of "
        f"{data['standard_parameter_count']}; fit: {_fit_name(data['consistent'])}, "
        f"M(q) positive definite on the validation states: "
        f"{data['mass_matrix_positive_definite']}.",
        "",
        "| quantity (per joint) | N·m |",
        "|---|---|",
        f"| validation RMS, identified − measured | {f(data['validation_rms_vs_measured_nm'])} |",
        f"| validation RMS, identified − true | {f(data['validation_rms_vs_true_nm'])} |",
        f"| validation RMS, nominal − true | {f(data['nominal_validation_rms_vs_true_nm'])} |",
        f"| noise σ of the filtered τ, estimated from the residuals | "
        f"{f(data['noise_std_estimate_nm'])} |",
        "",
        f"Base estimates against truth: RMS {data['base_error_in_std']['rms']:.3g} reported "
        f"standard deviations, worst {data['base_error_in_std']['max_abs']:.3g} (the "
        "covariance accounts for the correlation of the filtered, decimated samples).",
        "",
    ]
    if data["tracking"]:
        lines += ["Paper's trajectory on the true plant, paper's flat gains, 1 kHz ZOH, σ_q on "
                  "the measured q; the controller's model:", "",
                  "| model | status | RMS error (rad) | max error (rad) |", "|---|---|---|---|"]
        lines += [f"| {name} | {t['status']} | {t['rms_error_rad']:.3g} | "
                  f"{t['max_abs_error_rad']:.3g} |" for name, t in data["tracking"].items()]
        ratio = data["tracking_ratio_identified_to_true"]
        lines += ["", f"Identified / true RMS error: {ratio:.3g} "
                  "(the issue's bar is 2). With the paper's gains (k0 = 40: a 10 s pole) a "
                  "joint turns a model torque error δτ into about δτ / (M_jj k0); for joint 6 "
                  "(M66 ≈ 0.002 kg·m²) 12.5 rad per N·m, while 10 s of σ_τ = 0.5 N·m data pin "
                  "its friction to ~5e-3 N·m.", ""]
        rows = data["tracking_sensitivity"]
        if rows:
            lines += ["How good the model must be: the controller's model true + s (identified "
                      "− true), every parameter's error scaled by s (an unbiased estimate's "
                      "error scales as σ_τ / √samples):", "",
                      "| s | RMS error (rad) | / true |", "|---|---|---|",
                      f"| 1 (identified) | {data['tracking']['identified']['rms_error_rad']:.3g} "
                      f"| {ratio:.3g} |"]
            lines += [f"| {r['fraction']:g} | {r['rms_error_rad']:.3g} | "
                      f"{r['ratio_to_true']:.3g} |" for r in rows]
            lines += [""]
    else:
        lines += ["No tracking comparison: the paper's trajectory is planned for the IRB 140.", ""]
    lines += [f"![{name}]({name})" for name in data["figures"]] + [""]
    return "\n".join(lines)


def _fit_name(consistent: bool) -> str:
    return "physically consistent (log-Cholesky)" if consistent else "weighted least squares"


def _numbers(values: list) -> str:
    return ", ".join(f"{x:.3g}" for x in values)


def _figures(out: Path, result: LoopResult, dpi: int) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    val, n = result.validation, result.nominal.n
    fig, axes = plt.subplots(n, 1, figsize=(10, 1.6 * n + 1), sharex=True, squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(val.t, val.tau_measured[:, j], lw=0.4, color="0.6", label="measured")
        ax.plot(val.t, result.predicted[:, j], lw=1.0, color="C0", label="identified")
        ax.plot(val.t, result.nominal_predicted[:, j], lw=0.8, ls="--", color="C3",
                label="nominal")
        ax.set_ylabel(f"τ{j + 1} (N·m)")
    axes[0, 0].legend(loc="upper right", ncol=3, fontsize=8)
    axes[-1, 0].set_xlabel("t (s), validation trajectory")
    fig.suptitle("Validation: measured torque against the models' predictions")
    height = fig.get_size_inches()[1]
    fig.subplots_adjust(bottom=0.55 / height, top=1 - 0.45 / height, hspace=0.15)
    names.append(_save(fig, out / FIGURES[0], dpi, plt))

    ident, truth = result.identification, result.true_base()
    k = np.arange(1, ident.base.size + 1)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.errorbar(k, ident.base - truth, yerr=2 * ident.std, fmt="o", ms=3, capsize=2,
                label="estimate − truth, ±2 std")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_yscale("symlog", linthresh=max(1e-4, float(np.median(ident.std))))
    ax.set_xlabel("base parameter β_k")
    ax.set_ylabel("error (SI units of β_k)")
    ax.set_title("Base parameter estimates against the true robot's")
    ax.legend()
    names.append(_save(fig, out / FIGURES[1], dpi, plt))

    if result.tracking:
        fig, ax = plt.subplots(figsize=(10, 4.5))
        for name, r in result.tracking.items():
            err = np.linalg.norm(r.q - r.q_ref, axis=1)
            ax.semilogy(r.t[1:], err[1:], label=f"{name} model")  # t = 0 starts on it
        ax.set_xlabel("t (s)")
        ax.set_ylabel("‖q − q_ref‖ (rad)")
        ax.set_title("Paper's trajectory on the true plant: flat control per controller model")
        ax.legend()
        names.append(_save(fig, out / FIGURES[2], dpi, plt))
    return names


def _save(fig: Any, path: Path, dpi: int, plt: Any) -> str:
    # Fixed margins (the torques figure sets its own vertical ones): tight_layout measured
    # every tick label first, 40 % of these figures' drawing time.
    fig.subplots_adjust(left=0.08, right=0.98)
    if len(fig.axes) == 1:
        fig.subplots_adjust(bottom=0.12, top=0.92)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path.name
