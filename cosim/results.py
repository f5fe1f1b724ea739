"""Results as CSV in the layout of ``fmpy simulate`` and the FMI cross-check rules (``time`` first).

Read them back with ``fmpy.util.read_csv``.
"""
import numpy as np


def write_csv(path, result):
    """Write the structured array ``result`` to ``path`` with full float precision, names quoted."""
    names = result.dtype.names
    columns = np.column_stack([result[name] for name in names])
    header = ",".join(f'"{n}"' for n in names)
    np.savetxt(path, columns, delimiter=",", header=header, comments="", fmt="%.17g")
