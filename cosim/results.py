"""Writing and reading results as CSV (header = recorded names, ``time`` first, like ``fmpy simulate``)."""
import numpy as np


def write_csv(path, result):
    """Write the structured array ``result`` to ``path`` with full float precision."""
    names = result.dtype.names
    columns = np.column_stack([result[name] for name in names])
    header = ",".join(f'"{n}"' if "," in n else n for n in names)
    np.savetxt(path, columns, delimiter=",", header=header, comments="", fmt="%.17g")


def read_csv(path):
    """Read a CSV written by :func:`write_csv` into a structured array."""
    with open(path) as f:
        names = [n.strip('"') for n in f.readline().strip().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    result = np.empty(data.shape[0], dtype=[(n, np.float64) for n in names])
    for i, n in enumerate(names):
        result[n] = data[:, i]
    return result
