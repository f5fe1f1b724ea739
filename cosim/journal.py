"""The journal of a study: every finished run on disk as it arrives, so that a stopped study can be resumed.

JSON lines: a header (the caller's ``spec``, the number and digest of the runs), then one line
per run written with one ``write`` and ``fsync``; floats as ``repr``, so rows read back bit for
bit; a line cut short by a crash is dropped when read and cut off before the next append.
"""
import base64
import hashlib
import json
import os
import pickle
from pathlib import Path

import numpy as np

from cosim.signals import held

FORMAT = "cosim-sweep-journal"
VERSION = 1


class JournalError(Exception):
    """A journal that cannot be resumed: another study's, or damaged."""


def runs_digest(runs):
    """sha256 of the runs' parameter values (names and the repr of each value, in order)."""
    return hashlib.sha256(_dumps(runs).encode()).hexdigest()


def _default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, set):
        return sorted(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _dumps(value):
    return json.dumps(value, default=_default, separators=(",", ":"))


def _normal(value):
    """``value`` as it reads back from JSON (tuples as lists, numpy scalars as Python numbers, ...)."""
    return json.loads(_dumps(value))


def encode_series(series):
    """A run's series as JSON: None, an array (raw bytes, base64) or any other picklable object."""
    if series is None:
        return None
    if isinstance(series, np.ndarray) and series.dtype.kind in "biufc":
        array = np.ascontiguousarray(series)
        return {"dtype": array.dtype.str, "shape": list(array.shape),
                "base64": base64.b64encode(array.tobytes()).decode("ascii")}
    return {"pickle": base64.b64encode(pickle.dumps(series)).decode("ascii")}


def decode_series(data):
    if data is None:
        return None
    if "pickle" in data:
        return pickle.loads(base64.b64decode(data["pickle"]))
    array = np.frombuffer(base64.b64decode(data["base64"]), dtype=np.dtype(data["dtype"]))
    return array.reshape(data["shape"]).copy()


def _differences(old, new, prefix=""):
    """The differences between two JSON-like values, as ``key: X in the journal, Y now`` strings."""
    if isinstance(old, dict) and isinstance(new, dict):
        found = []
        for key in list(old) + [k for k in new if k not in old]:
            name = f"{prefix}.{key}" if prefix else str(key)
            if key not in old:
                found.append(f"{name}: absent in the journal, {_short(new[key])} now")
            elif key not in new:
                found.append(f"{name}: {_short(old[key])} in the journal, absent now")
            else:
                found.extend(_differences(old[key], new[key], name))
        return found
    if old != new:
        return [f"{prefix or 'value'}: {_short(old)} in the journal, {_short(new)} now"]
    return []


def _short(value, limit=80):
    text = _dumps(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _unfinished(path):
    """The number of runs in the journal at ``path`` if it is one of an unfinished study, else 0."""
    try:
        with open(path, "rb") as f:
            header = json.loads(f.readline())
            lines = sum(chunk.count(b"\n") for chunk in iter(lambda: f.read(1 << 20), b""))
        return lines if 0 < lines < header["runs"] else 0
    except (OSError, ValueError, TypeError, KeyError):
        return 0


class Journal:
    """The journal file of one study, opened for appending.

    ``spec`` (JSON-able) is what the study is and ``runs`` its runs (:func:`cosim.sweep.study_runs`):
    a journal is resumed only if both match (else :class:`JournalError`).  ``resume``: keep an
    existing journal's finished runs and append; otherwise start a new one.  Attributes:
    ``done`` {run index: (row, series)} read back; ``finished`` the indices on disk, read or
    appended; ``resumed``; ``replaced``, the runs of an unfinished study's journal replaced (0: none).
    """

    def __init__(self, path, spec, runs, resume=False):
        self.path = Path(path)
        self.header = {"format": FORMAT, "version": VERSION, "spec": _normal(spec), "runs": len(runs),
                       "runs_sha256": runs_digest(runs)}
        self.done = {}
        self.resumed = resume and self.path.exists()
        self.replaced = 0 if resume else _unfinished(self.path)
        self._fd = None
        if self.resumed:
            end = self._read()
            self._fd = os.open(self.path, os.O_WRONLY)
            os.ftruncate(self._fd, end)      # a line cut short by a crash goes, the next one starts clean
            os.lseek(self._fd, end, os.SEEK_SET)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            partial = self.path.with_name(self.path.name + ".part")
            with open(partial, "wb") as f:
                f.write((_dumps(self.header) + "\n").encode())
                f.flush()
                os.fsync(f.fileno())
            os.replace(partial, self.path)    # never a journal without its header
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            self._sync_directory()
        self.finished = set(self.done)

    def _sync_directory(self):
        try:
            fd = os.open(self.path.parent, os.O_RDONLY)
        except OSError:
            return
        try:
            os.fsync(fd)
        except OSError:
            pass
        finally:
            os.close(fd)

    def _read(self):
        """Read the header and the runs; return the length of the complete lines."""
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        end, header = 0, None
        for number, line in enumerate(lines, start=1):
            last = number == len(lines)          # the bytes after the last newline: empty, or cut short
            if last and not line:
                break
            try:
                entry = json.loads(line)
            except ValueError:
                if last:
                    break
                raise JournalError(f"{self.path}, line {number}: not a journal entry (the file is damaged)") from None
            if header is None:
                header = entry
                self._check_header(header)
            else:
                try:
                    index, row, series = entry["run"], entry["row"], decode_series(entry["series"])
                except (KeyError, TypeError, ValueError) as exc:
                    raise JournalError(f"{self.path}, line {number}: not a run of the study ({exc})") from None
                if not (isinstance(index, int) and 0 <= index < self.header["runs"] and row.get("run") == index):
                    raise JournalError(f"{self.path}, line {number}: run {index!r} is not a run of the study")
                self.done.setdefault(index, (row, series))
            end += len(line) + 1
        if header is None:
            raise JournalError(f"{self.path}: no header (not a journal of a study)")
        if end > len(data):                       # the last entry had no newline: it gets one
            with open(self.path, "ab") as f:
                f.write(b"\n")
            end = len(data) + 1
        return end

    def _check_header(self, header):
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise JournalError(f"{self.path}: not a journal of a study")
        if header.get("version") != VERSION:
            raise JournalError(f"{self.path}: a journal of version {header.get('version')}; this is version {VERSION}")
        differences = _differences(header.get("spec"), self.header["spec"])
        if not differences and (header.get("runs"), header.get("runs_sha256")) != \
                (self.header["runs"], self.header["runs_sha256"]):
            differences = [f"runs: {header.get('runs')} runs (sha256 {str(header.get('runs_sha256'))[:12]}) in the"
                           f" journal, {self.header['runs']} (sha256 {self.header['runs_sha256'][:12]}) now"]
        if differences:
            raise JournalError(f"{self.path} is the journal of another study: " + "; ".join(differences))

    def append(self, row, series):
        """Write one finished run and make it durable (fsync) before returning."""
        line = (_dumps({"run": row["run"], "row": row, "series": encode_series(series)}) + "\n").encode()
        with held():       # a signal's handler runs after: what is on disk and ``finished`` agree
            view = memoryview(line)
            while view:
                written = os.write(self._fd, view)
                view = view[written:]
            os.fsync(self._fd)
            self.finished.add(row["run"])

    def close(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
