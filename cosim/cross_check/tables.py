"""The experiment of a cross-check entry (_ref.opt) and its tables (_in.csv, _ref.csv): written and read by the rules."""
import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

STEP_SIZE = 2.0 ** -10          #: communication step of the default experiment [s] (0.0009765625)
STOP_TIME = 1.5                 #: stop time of the default experiment [s]
START_TIME = 0.0
REL_TOL = 1e-4                  #: written to _ref.opt as the rules require; the FMUs are fixed-step
MAX_REFERENCE_VARIABLES = 9     #: variables in _ref.csv besides time (10 columns)
TOLERANCE = 1e-9                #: default replay tolerance, |y - y_ref| <= TOLERANCE * max(1, |y_ref|)
FMI_VERSION, FMI_TYPE = "2.0", "cs"
PLATFORMS = ("c-code", "darwin64", "linux32", "linux64", "win32", "win64")
MAX_CSV_BYTES, MAX_FMU_BYTES = 1_000_000, 10_000_000
README = "ReadMe.txt"
README_NAMES = ("ReadMe.txt", "ReadMe.md", "README.txt", "README.md")
NOT_COMPLIANT = "notCompliantWithLatestRules"

# a C floating-point literal without suffix (rules, appendix B); also what strtod and %lg read exactly
_C_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_C_INTEGER = re.compile(r"[+-]?\d+\Z")


class CrossCheckError(Exception):
    """A cross-check tree that cannot be made (a bad FMU, a loop that fails, conflicting models)."""


# ---- experiments and tables -------------------------------------------------------------

@dataclass(frozen=True)
class Experiment:
    """The experiment of a ``_ref.opt`` file: a fixed communication step from start to stop."""

    start_time: float = START_TIME
    stop_time: float = STOP_TIME
    step_size: float = STEP_SIZE
    rel_tol: float = REL_TOL

    def __post_init__(self):
        values = (self.start_time, self.stop_time, self.step_size, self.rel_tol)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise CrossCheckError(f"experiment {self}: every value must be a finite number")
        if not (self.step_size > 0 and self.stop_time > self.start_time):
            raise CrossCheckError(f"experiment {self}: need step_size > 0 and stop_time > start_time")
        steps = (self.stop_time - self.start_time) / self.step_size
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            raise CrossCheckError(f"experiment {self}: stop_time - start_time must be a whole number of steps")

    @property
    def n_steps(self):
        return int(round((self.stop_time - self.start_time) / self.step_size))

    def times(self):
        """The communication points ``start + k h``, k = 0..n_steps (computed by multiplication)."""
        return self.start_time + np.arange(self.n_steps + 1) * self.step_size

    def accumulated_times(self):
        """The communication points as an importer that adds ``h`` at every step reaches them."""
        t, out = self.start_time, [self.start_time]
        for _ in range(self.n_steps):
            t = t + self.step_size
            out.append(t)
        return np.array(out)

    def time_grid_is_exact(self):
        """Whether adding ``h`` step by step gives exactly ``start + k h`` at every point."""
        return bool(np.array_equal(self.times(), self.accumulated_times()))

    def opt_text(self):
        # fmpy.util.read_ref_opt_file takes "Name, number" lines: no comments and no
        # non-numeric optional element (SolverType, FixedStep would make it fail).
        return "".join(f"{name}, {_number(value)}\n" for name, value in (
            ("StartTime", self.start_time), ("StopTime", self.stop_time),
            ("StepSize", self.step_size), ("RelTol", self.rel_tol)))

    @classmethod
    def read(cls, path):
        from fmpy.util import read_ref_opt_file
        opts = read_ref_opt_file(str(path))
        return cls(opts["StartTime"], opts["StopTime"], opts["StepSize"], opts["RelTol"])


def _number(value, integer=False):
    """A value as written to the CSV files: a C literal that reads back to the same double."""
    if integer:
        return str(int(value))
    value = float(value)
    if not math.isfinite(value):
        raise CrossCheckError(f"{value!r} cannot be written to a cross-check CSV file (only finite numbers)")
    return repr(value)


@dataclass
class Table:
    """A cross-check CSV table: ``names`` (``"time"`` first) and ``data`` (rows x columns)."""

    names: list
    data: np.ndarray
    integer_columns: frozenset = frozenset()

    @property
    def time(self):
        return self.data[:, 0]

    def column(self, name):
        return self.data[:, self.names.index(name)]

    def text(self):
        """The file's text: quoted names (``"`` doubled inside a name), LF line ends, no trailing separator."""
        lines = [",".join('"' + name.replace('"', '""') + '"' for name in self.names)]
        integer = [name in self.integer_columns for name in self.names]
        for row in self.data:
            lines.append(",".join(_number(value, is_int) for value, is_int in zip(row, integer)))
        return "\n".join(lines) + "\n"

    def write(self, path):
        Path(path).write_text(self.text(), newline="")

    def structured(self):
        """The table as a numpy structured array (as ``fmpy.simulate_fmu`` takes inputs)."""
        array = np.empty(len(self.data), dtype=[(name, np.float64) for name in self.names])
        for i, name in enumerate(self.names):
            array[name] = self.data[:, i]
        return array


class TableError(Exception):
    """A CSV file that does not follow the cross-check rules (appendix B)."""


def read_table(path):
    """Read a cross-check CSV file strictly (appendix B of the rules); raise :class:`TableError`."""
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TableError(f"not UTF-8 text: {exc}") from None
    lines = text.replace("\r\n", "\n").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if len(lines) < 2:
        raise TableError("needs a header line and at least one data line")
    header = lines[0]
    names = next(csv.reader([header], delimiter=",", quotechar='"', strict=True))
    quoted = ",".join('"' + n.replace('"', '""') + '"' for n in names)
    if header != quoted:
        raise TableError(f"the header must list the names quoted with \" and separated by commas: {header[:80]!r}")
    if names[0] != "time":
        raise TableError(f"the first column must be \"time\", not {names[0]!r}")
    if len(set(names)) != len(names):
        raise TableError("a name appears twice in the header")
    data = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            raise TableError(f"line {number} is empty (no empty lines or comments after the header)")
        fields = line.split(",")
        if len(fields) != len(names):
            raise TableError(f"line {number} has {len(fields)} fields, the header {len(names)}"
                             " (no separator at the end of a line)")
        for value in fields:
            if not _C_NUMBER.match(value):
                raise TableError(f"line {number}: {value!r} is not an unquoted C floating-point literal")
        data.append([float(value) for value in fields])
    array = np.array(data, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise TableError("values must be finite numbers")
    if np.any(np.diff(array[:, 0]) < 0):
        raise TableError("the time column is not monotonically increasing")
    return Table(names, array)
