"""Every figure of the study, as PNG files: the paper's Figs. 3-18, n-joint tracking, sweeps, any recorded run.

Results are the structured arrays of :func:`cosim.simulate` with the study's
naming convention: components ``plant``, ``reference``, ``controller``.
"""
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ansftsmc.metrics import joint_count, joint_errors, velocity_errors  # noqa: E402


def _save(fig, path):
    """Write ``fig`` to ``path`` (folder created) and close it; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _axes(title, xlabel="time [s]", ylabel=None):
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    return fig, ax


def paper_figures(result, out_dir, label="ANSFTSMC"):
    """Figs. 3-8 of the paper for a two-joint ANSFTSMC run into ``out_dir``; return the paths."""
    out_dir = Path(out_dir)
    t = result["time"]
    paths = []
    for i, fig_no in ((1, 3), (2, 4)):
        fig, ax = _axes(f"Fig. {fig_no}: tracking of joint {i}", ylabel=f"joint {i} angle [rad]")
        ax.plot(t, result[f"reference.q_ref[{i}]"], "k--", label=f"$q_{{{i}d}}$ (reference)")
        ax.plot(t, result[f"plant.q[{i}]"], "r", label=f"$q_{i}$ ({label})")
        ax.legend()
        paths.append(_save(fig, out_dir / f"fig{fig_no}_joint{i}_tracking.png"))
    for fig_no, errors, name, unit in ((5, joint_errors, "position error", "rad"),
                                       (6, velocity_errors, "velocity error", "rad/s")):
        fig, ax = _axes(f"Fig. {fig_no}: {name}s ({label})", ylabel=f"{name} [{unit}]")
        for i in (1, 2):
            ax.plot(t, errors(result, i), label=f"joint {i}")
        ax.legend()
        paths.append(_save(fig, out_dir / f"fig{fig_no}_{name.replace(' ', '_')}s.png"))
    fig, ax = _axes(f"Fig. 7: control torques ({label})", ylabel="torque [N m]")
    for i in (1, 2):
        ax.plot(t, result[f"controller.tau[{i}]"], lw=0.8, label=f"$\\tau_{i}$")
    ax.legend()
    paths.append(_save(fig, out_dir / "fig7_torques.png"))
    fig, ax = _axes(f"Fig. 8: adaptive estimates $\\hat b$ ({label})", ylabel="estimate")
    for j in (1, 2, 3):
        ax.plot(t, result[f"controller.b_hat[{j}]"], label=f"$\\hat b_{j}$")
    ax.legend()
    paths.append(_save(fig, out_dir / "fig8_b_hat.png"))
    return paths


def _panels(n, title):
    columns = 1 if n <= 3 else 2
    rows = math.ceil(n / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.4 * columns, 2.2 * rows + 0.6), sharex=True, squeeze=False)
    fig.suptitle(title)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes.flat[:n]:
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set(xlabel="time [s]")
    return fig, list(axes.flat[:n])


def joint_figures(result, out_dir, label="controller", units=None):
    """Tracking, position errors and torques of an n-joint loop, one panel per joint; return the paths.

    ``units`` lists the unit of each joint's position (``"rad"`` or ``"m"``); default rad.
    """
    out_dir = Path(out_dir)
    t = result["time"]
    n = joint_count(result)
    units = units or ["rad"] * n
    effort = {"rad": "N m", "m": "N"}
    paths = []
    fig, axes = _panels(n, f"Joint tracking ({label})")
    for i, ax in enumerate(axes, start=1):
        ax.plot(t, result[f"reference.q_ref[{i}]"], "k--", lw=0.9, label="reference")
        ax.plot(t, result[f"plant.q[{i}]"], "r", lw=0.9, label="joint")
        ax.set(ylabel=f"q{i} [{units[i - 1]}]")
    axes[0].legend(fontsize="small")
    paths.append(_save(fig, out_dir / "joint_tracking.png"))
    fig, axes = _panels(n, f"Position errors ({label})")
    for i, ax in enumerate(axes, start=1):
        ax.plot(t, joint_errors(result, i), lw=0.9)
        ax.set(ylabel=f"e{i} [{units[i - 1]}]")
    paths.append(_save(fig, out_dir / "joint_errors.png"))
    fig, axes = _panels(n, f"Joint torques and forces ({label})")
    for i, ax in enumerate(axes, start=1):
        ax.plot(t, result[f"controller.tau[{i}]"], lw=0.8)
        ax.set(ylabel=f"tau{i} [{effort.get(units[i - 1], '')}]")
    paths.append(_save(fig, out_dir / "joint_torques.png"))
    return paths


def recorded_figures(result, out_dir):
    """One figure per component with every recorded variable of it (for any scenario)."""
    out_dir = Path(out_dir)
    by_component = {}
    for name in result.dtype.names[1:]:
        by_component.setdefault(name.split(".")[0], []).append(name)
    paths = []
    for component, names in by_component.items():
        fig, ax = _axes(component)
        for name in names:
            ax.plot(result["time"], result[name], lw=0.8, label=name.split(".", 1)[1])
        ax.legend(fontsize="small", ncol=2)
        paths.append(_save(fig, out_dir / f"{component}.png"))
    return paths


def comparison_figures(results, out_dir, proposed, baselines=(("NSTSMC (Feng gain)", 9), ("NSFTSMC delta=0.01", 13)),
                       torques=(("NSFTSMC delta=0.01", 17), ("NSFTSMC delta=0", 18))):
    """Figs. 9-18 of the paper (overlays of each baseline with ``proposed``, baseline torques); return the paths."""
    out_dir = Path(out_dir)
    paths = []
    mine = results[proposed]
    for baseline, first in baselines:
        other = results[baseline]
        short = baseline.split(" ")[0]
        for i in (1, 2):
            fig, ax = _axes(f"Fig. {first + i - 1}: tracking of joint {i} ({short}, ANSFTSMC)",
                            ylabel=f"joint {i} angle [rad]")
            ax.plot(mine["time"], mine[f"reference.q_ref[{i}]"], "k--", label="reference")
            ax.plot(other["time"], other[f"plant.q[{i}]"], "b", label=baseline)
            ax.plot(mine["time"], mine[f"plant.q[{i}]"], "r", label=proposed)
            ax.legend()
            paths.append(_save(fig, out_dir / f"fig{first + i - 1}_joint{i}_tracking_{short}.png"))
        for i in (1, 2):
            fig, ax = _axes(f"Fig. {first + i + 1}: position error of joint {i} ({short}, ANSFTSMC)",
                            ylabel=f"joint {i} position error [rad]")
            ax.plot(other["time"], joint_errors(other, i), "b", label=baseline)
            ax.plot(mine["time"], joint_errors(mine, i), "r", label=proposed)
            ax.legend()
            paths.append(_save(fig, out_dir / f"fig{first + i + 1}_joint{i}_error_{short}.png"))
    for label, number in torques:
        result = results[label]
        fig, ax = _axes(f"Fig. {number}: torques of {label}", ylabel="torque [N m]")
        for i in (1, 2):
            ax.plot(result["time"], result[f"controller.tau[{i}]"], lw=0.8, label=f"$\\tau_{i}$")
        ax.legend()
        paths.append(_save(fig, out_dir / f"fig{number}_torques_NSFTSMC_{'delta0' if number == 18 else 'delta0.01'}.png"))
    return paths


def joint_comparison_figures(results, out_dir):
    """Position errors of every controller in ``results`` (label -> run), one panel per joint, and their
    magnitudes on a log scale (errors of radians and of 1e-4 rad in one figure); return the paths."""
    first = next(iter(results.values()))
    n = joint_count(first)
    paths = []
    for name, title, magnitude in (("joint_errors_by_controller.png", "Position errors by controller", False),
                                   ("joint_abs_errors_by_controller.png", "|position errors| by controller", True)):
        fig, axes = _panels(n, title)
        for label, result in results.items():
            for i, ax in enumerate(axes, start=1):
                e = joint_errors(result, i)
                ax.plot(result["time"], np.abs(e) if magnitude else e, lw=0.8, label=label)
        for i, ax in enumerate(axes, start=1):
            ax.set(ylabel=f"|e{i}|" if magnitude else f"e{i}", yscale="log" if magnitude else "linear")
        axes[0].legend(fontsize="small")
        paths.append(_save(fig, Path(out_dir) / name))
    return paths


def sweep_figures(rows, series, out_dir, stop_time, metrics=("IAE", "t_conv(0.01)")):
    """Histograms of per-joint metrics over the runs and error envelopes; return the paths.

    ``rows`` are the sweep's rows (keys ``metric[joint]``), ``series`` per run an array
    (joints x samples) of position errors sampled evenly over ``[0, stop_time]``, or None.
    """
    out_dir = Path(out_dir)
    ok = [r for r in rows if not r["error"]]
    paths = []
    joints = sorted({int(k.rsplit("[", 1)[1][:-1]) for r in ok for k in r if k.startswith(metrics[0] + "[")})
    for metric in metrics:
        fig, ax = _axes(f"{metric} over {len(ok)} runs (finite values)", xlabel=metric, ylabel="runs")
        for joint in joints:
            values = np.array([r.get(f"{metric}[{joint}]", math.nan) for r in ok], dtype=float)
            values = values[np.isfinite(values)]
            if len(values):
                ax.hist(values, bins=30, alpha=0.6, label=f"joint {joint}")
        if ax.get_legend_handles_labels()[0]:
            ax.legend()
        paths.append(_save(fig, out_dir / f"hist_{metric.split('(')[0]}.png"))
    stack = [s for s in series if s is not None]
    if stack:
        n = min(s.shape[1] for s in stack)
        stack = np.array([s[:, :n] for s in stack])
        t = np.linspace(0.0, stop_time, n)
        fig, axes = _panels(stack.shape[1], f"Position error envelopes over {len(stack)} runs")
        for joint, ax in enumerate(axes):
            e = stack[:, joint, :]
            ax.fill_between(t, e.min(axis=0), e.max(axis=0), alpha=0.3, label="min-max")
            ax.fill_between(t, np.percentile(e, 5, axis=0), np.percentile(e, 95, axis=0), alpha=0.5, label="5-95 %")
            ax.plot(t, np.median(e, axis=0), "k", lw=0.8, label="median")
            ax.set(ylabel=f"e{joint + 1}")
        axes[0].legend(fontsize="small")
        paths.append(_save(fig, out_dir / "error_envelopes.png"))
    return paths


def tuning_figure(costs, path):
    """``ansftsmc tune``'s history: each candidate's cost and the best so far, per evaluation (log scale)."""
    fig, ax = _axes("ansftsmc tune: cost J per evaluated candidate", xlabel="evaluation", ylabel="J")
    costs = np.asarray(costs, dtype=float)
    ax.semilogy(costs, ".", markersize=3, color="0.6", label="candidate")
    ax.semilogy(np.minimum.accumulate(costs), "-", label="best so far")
    ax.legend()
    return _save(fig, path)
