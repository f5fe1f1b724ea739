"""Tracking and control-effort metrics of a recorded run, one function per metric.

Every function takes sampled signals (``t`` in s, error ``e`` in rad, torque
``tau`` in N m) as 1-D arrays; integrals use the trapezoidal rule on the samples.
"""
import numpy as np


def _integral(t, y):
    t, y = np.asarray(t, float), np.asarray(y, float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _window(t, y, start, stop):
    t, y = np.asarray(t, float), np.asarray(y, float)
    inside = (t >= start - 1e-12) & (t <= stop + 1e-12)
    return t[inside], y[inside]


def iae(t, e):
    """Integral of absolute error, ``IAE = int |e| dt`` [rad s]."""
    return _integral(t, np.abs(e))


def ise(t, e):
    """Integral of squared error, ``ISE = int e^2 dt`` [rad^2 s]."""
    return _integral(t, np.square(e))


def itae(t, e):
    """Integral of time-weighted absolute error, ``ITAE = int t |e| dt`` [rad s^2]."""
    return _integral(t, np.asarray(t) * np.abs(e))


def rms(t, e, start=2.0, stop=np.inf):
    """Root mean square over ``[start, stop]``: ``sqrt(int e^2 dt / (stop - start))`` [rad]; NaN if fewer than 2 samples."""
    tw, ew = _window(t, e, start, stop)
    if len(tw) < 2:
        return float("nan")
    return float(np.sqrt(_integral(tw, np.square(ew)) / (tw[-1] - tw[0])))


def max_abs(t, e, start=5.0, stop=np.inf):
    """``max |e|`` over the samples in ``[start, stop]`` [rad]; NaN if there are none."""
    ew = _window(t, e, start, stop)[1]
    return float(np.max(np.abs(ew))) if len(ew) else float("nan")


def convergence_time(t, e, band=0.01):
    """First sample time after which ``|e| < band`` for good [s]; ``inf`` if the last sample is outside."""
    t, outside = np.asarray(t, float), np.abs(np.asarray(e, float)) >= band
    if not outside.any():
        return float(t[0])
    last = int(np.nonzero(outside)[0][-1])
    return float(t[last + 1]) if last + 1 < len(t) else float("inf")


def total_variation(tau):
    """Total variation ``sum |tau[k+1] - tau[k]|`` [N m]: the chattering index."""
    return float(np.sum(np.abs(np.diff(np.asarray(tau, float)))))


def control_energy(t, tau):
    """Control energy ``int tau^2 dt`` [N^2 m^2 s]."""
    return _integral(t, np.square(tau))


def tracking_metrics(t, e, tau):
    """All metrics of one joint as a dict (names as in ``metrics.csv``)."""
    return {
        "IAE": iae(t, e), "ISE": ise(t, e), "ITAE": itae(t, e),
        "RMS(t>=2)": rms(t, e, 2.0), "max|e|(t>=5)": max_abs(t, e, 5.0),
        "t_conv(0.01)": convergence_time(t, e, 0.01),
        "max|tau|": float(np.max(np.abs(tau))), "TV(tau)": total_variation(tau),
        "energy": control_energy(t, tau),
    }


def joint_errors(result, joint, plant="plant", reference="reference"):
    """Position error ``q_i - q_ref_i`` [rad] of a recorded run."""
    return result[f"{plant}.q[{joint}]"] - result[f"{reference}.q_ref[{joint}]"]


def velocity_errors(result, joint, plant="plant", reference="reference"):
    """Velocity error ``dq_i - dq_ref_i`` [rad/s] of a recorded run."""
    return result[f"{plant}.dq[{joint}]"] - result[f"{reference}.dq_ref[{joint}]"]
