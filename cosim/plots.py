"""The figures of the paper's Section 4 (Figs. 3-8) from a recorded run, as PNG files."""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from cosim.metrics import joint_errors, velocity_errors  # noqa: E402


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def paper_figures(result, out_dir, label="ANSFTSMC"):
    """Write Figs. 3-8 of the paper for ``result`` into ``out_dir``; return the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    paths = []
    for i, fig_no in ((1, 3), (2, 4)):
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        ax.plot(t, result[f"reference.q_ref[{i}]"], "k--", label=f"$q_{{{i}d}}$ (reference)")
        ax.plot(t, result[f"plant.q[{i}]"], "r", label=f"$q_{i}$ ({label})")
        ax.set(xlabel="time [s]", ylabel=f"joint {i} angle [rad]", title=f"Fig. {fig_no}: tracking of joint {i}")
        ax.legend()
        ax.grid(alpha=0.3)
        paths.append(_save(fig, out_dir / f"fig{fig_no}_joint{i}_tracking.png"))
    for fig_no, errors, name, unit in ((5, joint_errors, "position error", "rad"),
                                       (6, velocity_errors, "velocity error", "rad/s")):
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        for i in (1, 2):
            ax.plot(t, errors(result, i), label=f"joint {i}")
        ax.set(xlabel="time [s]", ylabel=f"{name} [{unit}]", title=f"Fig. {fig_no}: {name}s ({label})")
        ax.legend()
        ax.grid(alpha=0.3)
        paths.append(_save(fig, out_dir / f"fig{fig_no}_{name.replace(' ', '_')}s.png"))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for i in (1, 2):
        ax.plot(t, result[f"controller.tau[{i}]"], lw=0.8, label=f"$\\tau_{i}$")
    ax.set(xlabel="time [s]", ylabel="torque [N m]", title=f"Fig. 7: control torques ({label})")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out_dir / "fig7_torques.png"))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for j in (1, 2, 3):
        ax.plot(t, result[f"controller.b_hat[{j}]"], label=f"$\\hat b_{j}$")
    ax.set(xlabel="time [s]", ylabel="estimate", title=f"Fig. 8: adaptive estimates $\\hat b$ ({label})")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out_dir / "fig8_b_hat.png"))
    return paths


def recorded_figures(result, out_dir):
    """One figure per component with every recorded variable of it (for any scenario)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    by_component = {}
    for name in result.dtype.names[1:]:
        by_component.setdefault(name.split(".")[0], []).append(name)
    paths = []
    for component, names in by_component.items():
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        for name in names:
            ax.plot(result["time"], result[name], lw=0.8, label=name.split(".", 1)[1])
        ax.set(xlabel="time [s]", title=component)
        ax.legend(fontsize="small", ncol=2)
        ax.grid(alpha=0.3)
        paths.append(_save(fig, out_dir / f"{component}.png"))
    return paths
