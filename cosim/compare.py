"""The paper's comparisons (Section 4, Figs. 9-18) co-simulated, with numbers.

Every case is the paper scenario with one controller FMU swapped in (same
interface) and its own parameters; :func:`compare` runs them all and returns
the results and a metrics table from :mod:`cosim.metrics`.
"""
import csv
from pathlib import Path

from cosim.master import simulate
from cosim.metrics import joint_errors, tracking_metrics
from cosim.paper import paper_system

#: label -> (controller FMU file, controller parameters)
CASES = {
    "ANSFTSMC (22) sign": ("ANSFTSMC.fmu", {}),
    "ANSFTSMC (39) tanh, eps=1": ("ANSFTSMC.fmu", {"switching": "tanh"}),
    "ANSFTSMC tanh, eps=0.01": ("ANSFTSMC.fmu", {"switching": "tanh", "epsilon": 0.01}),
    "NSTSMC (Feng gain)": ("NSTSMC.fmu", {}),
    "NSTSMC (as printed)": ("NSTSMC.fmu", {"switching_term": "printed"}),
    "NSFTSMC delta=0.01": ("NSFTSMC.fmu", {}),
    "NSFTSMC delta=0": ("NSFTSMC.fmu", {"delta": 0.0}),
}
PROPOSED = "ANSFTSMC (22) sign"
METRICS = ("IAE", "ISE", "ITAE", "RMS(t>=2)", "max|e|(t>=5)", "t_conv(0.01)", "max|tau|", "TV(tau)", "energy")


def compare(fmu_dir, stop_time=10.0, step_size=1e-3, cases=None, progress=None):
    """Co-simulate every case; return ``(results, rows)``.

    Parameters
    ----------
    fmu_dir : path
        Folder with the built FMUs.
    stop_time, step_size : float
        As for :func:`cosim.simulate` [s].
    cases : dict, optional
        label -> (controller FMU, parameters); default :data:`CASES`.
    progress : callable, optional
        Called with the label of each case before it runs.

    Returns
    -------
    results : dict
        label -> structured array of the run.
    rows : list of dict
        One row per case and joint: ``controller``, ``joint`` and the metrics.
    """
    results, rows = {}, []
    for label, (fmu, parameters) in (cases or CASES).items():
        if progress is not None:
            progress(label)
        result = simulate(paper_system(fmu_dir, controller_fmu=fmu, parameters={"controller": parameters}),
                          stop_time=stop_time, step_size=step_size)
        results[label] = result
        for joint in (1, 2):
            metrics = tracking_metrics(result["time"], joint_errors(result, joint), result[f"controller.tau[{joint}]"])
            rows.append({"controller": label, "joint": joint, **metrics})
    return results, rows


def write_metrics(rows, out_dir):
    """Write ``metrics.csv`` and ``metrics.md`` into ``out_dir``; return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out_dir / "metrics.csv", out_dir / "metrics.md"
    with open(csv_path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["controller", "joint", *METRICS])
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    lines = ["| controller | joint | " + " | ".join(m.replace("|", "\\|") for m in METRICS) + " |",
             "|---|---|" + "---|" * len(METRICS)]
    for row in rows:
        lines.append(f"| {row['controller']} | {row['joint']} | "
                     + " | ".join(f"{row[m]:.3g}" for m in METRICS) + " |")
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def metric(rows, controller, joint, name):
    """The value of metric ``name`` for ``controller`` and ``joint`` in ``rows``."""
    return next(r[name] for r in rows if r["controller"] == controller and r["joint"] == joint)


def comparison_figures(results, out_dir):
    """Figs. 9-18 of the paper as PNG files in ``out_dir``; return the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        paths.append(out_dir / name)

    proposed = results[PROPOSED]
    for baseline, first in (("NSTSMC (Feng gain)", 9), ("NSFTSMC delta=0.01", 13)):
        other = results[baseline]
        short = baseline.split(" ")[0]
        for i in (1, 2):
            fig, ax = plt.subplots(figsize=(6.4, 3.6))
            ax.plot(proposed["time"], proposed[f"reference.q_ref[{i}]"], "k--", label="reference")
            ax.plot(other["time"], other[f"plant.q[{i}]"], "b", label=baseline)
            ax.plot(proposed["time"], proposed[f"plant.q[{i}]"], "r", label=PROPOSED)
            ax.set(xlabel="time [s]", ylabel=f"joint {i} angle [rad]",
                   title=f"Fig. {first + i - 1}: tracking of joint {i} ({short}, ANSFTSMC)")
            ax.legend()
            ax.grid(alpha=0.3)
            save(fig, f"fig{first + i - 1}_joint{i}_tracking_{short}.png")
        for i in (1, 2):
            fig, ax = plt.subplots(figsize=(6.4, 3.6))
            ax.plot(other["time"], joint_errors(other, i), "b", label=baseline)
            ax.plot(proposed["time"], joint_errors(proposed, i), "r", label=PROPOSED)
            ax.set(xlabel="time [s]", ylabel=f"joint {i} position error [rad]",
                   title=f"Fig. {first + i + 1}: position error of joint {i} ({short}, ANSFTSMC)")
            ax.legend()
            ax.grid(alpha=0.3)
            save(fig, f"fig{first + i + 1}_joint{i}_error_{short}.png")
    for label, number in (("NSFTSMC delta=0.01", 17), ("NSFTSMC delta=0", 18)):
        result = results[label]
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        for i in (1, 2):
            ax.plot(result["time"], result[f"controller.tau[{i}]"], lw=0.8, label=f"$\\tau_{i}$")
        ax.set(xlabel="time [s]", ylabel="torque [N m]", title=f"Fig. {number}: torques of {label}")
        ax.legend()
        ax.grid(alpha=0.3)
        save(fig, f"fig{number}_torques_NSFTSMC_{'delta0' if number == 18 else 'delta0.01'}.png")
    return paths
