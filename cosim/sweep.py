"""Monte Carlo studies and gain sweeps of a scenario, in parallel on dask.distributed.

A study is a list of runs, each a set of parameter values: the Cartesian
product of the ``grid`` specifications, times ``samples`` draws of the
``vary`` distributions.  All values are drawn up front in the client from one
seeded generator, so the same seed gives the same samples, and the same
results, whatever the number of workers.  Each worker process unpacks and
instantiates the scenario's FMUs once (a :class:`cosim.master.Simulation`)
and resets them between runs.  A run that fails is recorded with its error.
"""
import csv
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.master import CosimError, Simulation, SystemDescriptionError, split_name
from cosim.metrics import convergence_time, iae, joint_errors, max_abs, total_variation

_DISTRIBUTION = re.compile(r"^\s*(uniform|normal|choice)\s*\((.*)\)\s*$")
ENVELOPE_INTERVAL = 0.01   # s: the error time series kept per run for the envelope figures


class SweepError(Exception):
    """A malformed --vary or --grid specification."""


@dataclass(frozen=True)
class Vary:
    """``component.variable=uniform(low, high) | normal(mean, sd) | choice(a, b, ...)``."""

    name: str
    kind: str
    arguments: tuple

    @classmethod
    def parse(cls, text):
        name, equals, spec = text.partition("=")
        match = _DISTRIBUTION.match(spec)
        if not equals or not match:
            raise SweepError(f"--vary {text!r}: expected component.variable=uniform(low,high),"
                             " normal(mean,sd) or choice(a,b,...)")
        split_name(name.strip())
        try:
            arguments = tuple(float(x) for x in match.group(2).split(","))
        except ValueError:
            raise SweepError(f"--vary {text!r}: the arguments must be numbers") from None
        kind = match.group(1)
        if kind in ("uniform", "normal") and len(arguments) != 2:
            raise SweepError(f"--vary {text!r}: {kind} takes two numbers")
        if kind == "uniform" and not arguments[0] < arguments[1]:
            raise SweepError(f"--vary {text!r}: uniform(low, high) needs low < high")
        if kind == "normal" and not arguments[1] > 0:
            raise SweepError(f"--vary {text!r}: normal(mean, sd) needs sd > 0")
        return cls(name.strip(), kind, arguments)

    def draw(self, rng, n):
        if self.kind == "uniform":
            return rng.uniform(self.arguments[0], self.arguments[1], n)
        if self.kind == "normal":
            return rng.normal(self.arguments[0], self.arguments[1], n)
        return rng.choice(np.array(self.arguments), n)


@dataclass(frozen=True)
class Grid:
    """``component.variable=start:stop:count`` (evenly spaced, ends included)."""

    name: str
    values: tuple

    @classmethod
    def parse(cls, text):
        name, equals, spec = text.partition("=")
        parts = spec.split(":")
        try:
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except (ValueError, IndexError):
            raise SweepError(f"--grid {text!r}: expected component.variable=start:stop:count") from None
        if len(parts) != 3 or count < 1:
            raise SweepError(f"--grid {text!r}: expected component.variable=start:stop:count with count >= 1")
        split_name(name.strip())
        return cls(name.strip(), tuple(np.linspace(start, stop, count)))


def study_runs(vary=(), grid=(), samples=1, seed=0):
    """The runs of a study: a list of {"component.variable": value} dicts, in a fixed order."""
    rng = np.random.Generator(np.random.PCG64(seed))
    points = list(itertools.product(*(g.values for g in grid))) or [()]
    n = samples if vary else 1
    runs = []
    for point in points:
        draws = {v.name: v.draw(rng, n) for v in vary}
        for i in range(n):
            run = {g.name: float(x) for g, x in zip(grid, point)}
            run.update({name: float(values[i]) for name, values in draws.items()})
            runs.append(run)
    return runs


def _nested(flat):
    nested = {}
    for name, value in flat.items():
        component, variable = split_name(name)
        nested.setdefault(component, {})[variable] = value
    return nested


_SIMULATIONS = {}


def _simulation(system):
    """This process's Simulation of ``system``: unpacked and instantiated once, reused after."""
    key = repr(system)
    if key not in _SIMULATIONS:
        _SIMULATIONS[key] = Simulation(system)
    return _SIMULATIONS[key]


def run_one(system, index, values, stop_time, step_size, master):
    """Run one sample; return a dict of its metrics (or its error) and its error time series."""
    row = {"run": index, **values, "error": ""}
    series = None
    try:
        result = _simulation(system).run(stop_time=stop_time, step_size=step_size, parameters=_nested(values),
                                         master=master)
    except (CosimError, SystemDescriptionError) as exc:
        row["error"] = str(exc)
        return row, series
    names = set(result.dtype.names)
    if {"plant.q[1]", "reference.q_ref[1]"} <= names:
        t = result["time"]
        every = max(1, int(round(ENVELOPE_INTERVAL / step_size)))
        series = []
        for joint in (1, 2):
            e = joint_errors(result, joint)
            row[f"IAE[{joint}]"] = iae(t, e)
            if t[-1] > 5.0:
                row[f"max|e|(t>=5)[{joint}]"] = max_abs(t, e, 5.0)
            row[f"t_conv(0.01)[{joint}]"] = convergence_time(t, e, 0.01)
            if f"controller.tau[{joint}]" in names:
                row[f"TV(tau)[{joint}]"] = total_variation(result[f"controller.tau[{joint}]"])
            series.append(e[::every])
        series = np.array(series)
    return row, series


def sweep(system, runs, stop_time=10.0, step_size=1e-3, master="gauss-seidel", workers=2, scheduler=None,
          progress=None, client=None):
    """Run ``runs`` (from :func:`study_runs`) of ``system``; return ``(rows, series)`` in run order.

    Parameters
    ----------
    system : cosim.master.System
        The scenario's system (its FMU paths must be readable by every worker).
    runs : list of dict
        Parameter values per run, ``{"plant.m2": 1.7, ...}``.
    stop_time, step_size : float
        Of each run [s].
    master : str
        ``"gauss-seidel"`` or ``"jacobi"``.
    workers : int
        Worker processes of the LocalCluster started for the study; 0 runs serially in
        this process (no dask).
    scheduler : str, optional
        Address of an existing dask scheduler (``tcp://host:8786``) instead of a LocalCluster.
    progress : callable, optional
        Called as ``progress(done, total)`` as runs complete.
    client : dask.distributed.Client, optional
        Use this client (and its cluster) as it is.
    """
    if workers == 0 and scheduler is None and client is None:
        out = []
        for index, values in enumerate(runs):
            out.append(run_one(system, index, values, stop_time, step_size, master))
            if progress:
                progress(index + 1, len(runs))
        return [r for r, _ in out], [s for _, s in out]
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    own_client = client is None
    if own_client:
        if scheduler is None:
            # pythonfmu FMUs hold the GIL: one process per worker, one thread each
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(scheduler or cluster)
    try:
        futures = [client.submit(run_one, system, index, values, stop_time, step_size, master, pure=False)
                   for index, values in enumerate(runs)]
        results = [None] * len(runs)
        for done, future in enumerate(as_completed(futures), start=1):
            row, series = future.result()
            results[row["run"]] = (row, series)
            if progress:
                progress(done, len(runs))
        return [r for r, _ in results], [s for _, s in results]
    finally:
        if own_client:
            client.close()
        if cluster is not None:
            cluster.close()


def write_study(rows, series, out_dir, stop_time, parameter_names):
    """Write ``samples.csv``, ``summary.csv`` and the figures; return the summary rows."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    metric_names = sorted({k for r in rows for k in r} - {"run", "error", *parameter_names})
    with open(out_dir / "samples.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["run", *parameter_names, *metric_names, "error"])
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    summary = []
    for name in metric_names:
        values = np.array([r[name] for r in rows if not r["error"] and name in r], dtype=float)
        finite = values[np.isfinite(values)]
        entry = {"metric": name, "runs": len(values), "non-finite": int(len(values) - len(finite))}
        for p in (5, 25, 50, 75, 95):
            entry[f"p{p}"] = float(np.percentile(finite, p)) if len(finite) else math.nan
        summary.append(entry)
    with open(out_dir / "summary.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["metric", "runs", "non-finite", "p5", "p25", "p50", "p75", "p95"])
        writer.writeheader()
        writer.writerows(summary)
    _figures(rows, series, out_dir, stop_time)
    return summary


def _figures(rows, series, out_dir, stop_time):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if not r["error"]]
    for metric in ("IAE", "t_conv(0.01)"):
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        for joint in (1, 2):
            values = np.array([r.get(f"{metric}[{joint}]", math.nan) for r in ok], dtype=float)
            values = values[np.isfinite(values)]
            if len(values):
                ax.hist(values, bins=30, alpha=0.6, label=f"joint {joint}")
        ax.set(xlabel=metric, ylabel="runs", title=f"{metric} over {len(ok)} runs (finite values)")
        if ax.get_legend_handles_labels()[0]:
            ax.legend()
        fig.tight_layout()
        fig.savefig(out_dir / f"hist_{metric.split('(')[0]}.png", dpi=110)
        plt.close(fig)
    stack = [s for s in series if s is not None]
    if stack:
        n = min(s.shape[1] for s in stack)
        stack = np.array([s[:, :n] for s in stack])
        t = np.linspace(0.0, stop_time, n)
        fig, axes = plt.subplots(2, 1, figsize=(6.4, 5.0), sharex=True)
        for joint, ax in enumerate(axes):
            e = stack[:, joint, :]
            ax.fill_between(t, e.min(axis=0), e.max(axis=0), alpha=0.3, label="min-max")
            ax.fill_between(t, np.percentile(e, 5, axis=0), np.percentile(e, 95, axis=0), alpha=0.5, label="5-95 %")
            ax.plot(t, np.median(e, axis=0), "k", lw=0.8, label="median")
            ax.set(ylabel=f"e{joint + 1} [rad]")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize="small")
        axes[1].set(xlabel="time [s]")
        axes[0].set_title(f"Position error envelopes over {len(stack)} runs")
        fig.tight_layout()
        fig.savefig(out_dir / "error_envelopes.png", dpi=110)
        plt.close(fig)
