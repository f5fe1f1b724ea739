"""Studies on a real dask cluster: a scheduler and workers started with dask's own command lines, as separate
processes in their own folders, that cannot read the client's files; workers killed; the CLI stopped by signals."""
import fcntl
import json
import os
import pty
import shutil
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import numpy as np
import pytest

from ansftsmc.paper import paper_system
from ansftsmc.study import tracking_evaluation
from cosim.cluster import REFERENCE, ship
from cosim.sweep import Grid, Vary, study_runs, sweep
from sweep_helpers import RECORD, cached_fmus, fragile_evaluation, suspicious

pytestmark = pytest.mark.slow   # a real dask cluster of processes

ROOT = Path(__file__).resolve().parent.parent
TESTS = Path(__file__).resolve().parent
DASK = Path(sys.executable).with_name("dask")


def _can_hide_folders():
    """Whether a process can get a private mount namespace here (root, and unshare allowed)."""
    if shutil.which("unshare") is None or os.geteuid() != 0:
        return False
    probe = subprocess.run(["unshare", "-m", "--propagation", "private", "true"], capture_output=True)
    return probe.returncode == 0


def _environment():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(TESTS)] + [p for p in [env.get("PYTHONPATH")] if p])
    env["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] = "1"   # a task is lost with its second worker
    return env


class Cluster:
    """``dask scheduler`` and two ``dask worker`` processes (each with its nanny) on 127.0.0.1."""

    def __init__(self, base, hidden):
        self.base, self.hidden = base, hidden
        self.client_dir = base / "client"            # the CLI runs here; with ``hidden``, no worker sees it
        self.client_dir.mkdir()
        self.scheduler_file = base / "scheduler" / "scheduler.json"
        self.processes = []
        env = _environment()
        (base / "scheduler").mkdir()
        self._start("scheduler", [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(self.scheduler_file)], env)
        deadline = time.monotonic() + 60
        while not self.scheduler_file.is_file() or "address" not in self.scheduler_file.read_text():
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:")
        for i in (1, 2):
            self.add_worker(f"worker{i}", env)

    def _start(self, name, command, env):
        log = open(self.base / f"{name}.log", "w")
        process = subprocess.Popen(command, cwd=self.base / name, env=env, stdout=log, stderr=subprocess.STDOUT)
        log.close()
        self.processes.append(process)
        return process

    def add_worker(self, name, env):
        folder = self.base / name
        folder.mkdir()
        command = [str(DASK), "worker", "--scheduler-file", str(self.scheduler_file), "--nthreads", "1",
                   "--local-directory", str(folder / "local"), "--host", "127.0.0.1", "--no-dashboard",
                   "--name", name]
        if self.hidden:   # its own mount namespace, an empty tmpfs over the client's folder
            command = ["unshare", "-m", "--propagation", "private", "sh", "-c",
                       'mount -t tmpfs tmpfs "$0" && exec "$@"', str(self.client_dir), *command]
        self._start(name, command, env)

    def client(self, workers=2):
        from dask.distributed import Client
        client = Client(scheduler_file=str(self.scheduler_file), timeout="60s")
        client.wait_for_workers(workers, timeout=60)
        return client

    def close(self):
        # the workers first (they tell the scheduler they go), then the scheduler
        for group in (self.processes[1:], self.processes[:1]):
            for process in group:
                if process.poll() is None:
                    process.send_signal(signal.SIGTERM)
            for process in group:
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, fmu_dir):
    cluster = Cluster(tmp_path_factory.mktemp("cluster"), _can_hide_folders())
    shutil.copytree(fmu_dir, cluster.client_dir / "build" / "fmus")
    try:
        yield cluster
    finally:
        cluster.close()


def _same_study(rows, series, expected_rows, expected_series):
    # bit for bit (repr: NaN metrics compare equal), in run order
    assert [repr(r) for r in rows] == [repr(r) for r in expected_rows]
    for a, b in zip(series, expected_series):
        assert (a is None and b is None) or np.array_equal(a, b)


def test_fmus_reach_workers_that_cannot_read_the_client_folder(cluster, fmu_dir, tmp_path):
    folder = tmp_path / "build"
    shutil.copytree(fmu_dir, folder)
    system = paper_system(folder, record=RECORD)
    runs = study_runs([Vary.parse("plant.m2=uniform(1.2,1.8)")], [Grid.parse("controller.a=0.9:1.7:3")],
                      samples=3, seed=5)
    expected = sweep(system, runs, tracking_evaluation, stop_time=0.3, workers=0)
    shipment = ship(system)
    shutil.rmtree(folder)            # the FMUs are nowhere on disk but in the shipment
    assert all(reference.startswith(REFERENCE) for reference in shipment.system.components.values())
    assert str(folder) not in repr(shipment.system)
    with cluster.client() as client:
        assert not any(client.run(os.path.exists, str(folder)).values())
        if cluster.hidden:           # the CLI's folder, there for the client, is empty for the workers
            assert (cluster.client_dir / "build" / "fmus" / "ANSFTSMC.fmu").is_file()
            assert all(listing == [] for listing in client.run(os.listdir, str(cluster.client_dir)).values())
        rows, series = sweep(shipment, runs, tracking_evaluation, stop_time=0.3, client=client)
        _same_study(rows, series, *expected)
        assert sum(bool(r["error"]) for r in rows) == 3          # a = 0.9: out of range, a row with its error
        # each worker holds the FMUs, by digest, in its own local directory
        caches = client.run(cached_fmus)
        assert len(caches) == 2
        assert all(set(cache) == {f"{digest}.fmu" for digest in shipment.fmus} for cache in caches.values())
        # another study of the same FMUs sends and writes nothing again
        sweep(shipment, runs[:2], tracking_evaluation, stop_time=0.1, client=client)
        assert client.run(cached_fmus) == caches


def test_a_worker_killed_mid_study_loses_no_sample(cluster, fmu_dir):
    system = paper_system(fmu_dir, record=RECORD)
    runs = study_runs([Vary.parse("plant.m2=uniform(1.2,1.8)"), Vary.parse("plant.m1=normal(0.5,0.05)")],
                      samples=24, seed=11)
    expected = sweep(system, runs, tracking_evaluation, stop_time=1.0, workers=0)
    with cluster.client() as client:
        pids = client.run(os.getpid)
        victim, survivor = sorted(pids)
        deaths_before = client.run_on_scheduler(suspicious)
        killed = []

        def progress(done, total):
            if done >= 4 and not killed:
                os.kill(pids[victim], signal.SIGKILL)
                killed.append(done)

        rows, series = sweep(system, runs, tracking_evaluation, stop_time=1.0, client=client, progress=progress)
        assert killed and killed[0] < len(runs)
        # the kill took at least one running (or assigned) sample with it, and dask ran it again elsewhere
        assert client.run_on_scheduler(suspicious) > deaths_before
        assert survivor in client.scheduler_info()["workers"]
    assert not any(r["error"] for r in rows)
    _same_study(rows, series, *expected)


def test_a_failing_sample_is_a_row_with_its_message(cluster, fmu_dir):
    """A Python exception in the evaluation on a worker, and a sample that kills every worker that runs it."""
    system = paper_system(fmu_dir, record=RECORD)
    runs = study_runs([Vary.parse("plant.m1=uniform(0.45,0.55)")], [Grid.parse("plant.m2=1.3:1.7:3")],
                      samples=2, seed=2)
    with cluster.client() as client:
        rows, _ = sweep(system, runs, fragile_evaluation, stop_time=0.2, client=client)
    assert [r["run"] for r in rows] == list(range(6))
    by_mass = {round(r["plant.m2"], 6): [] for r in rows}
    for r in rows:
        by_mass[round(r["plant.m2"], 6)].append(r)
    assert all(not r["error"] and np.isfinite(r["IAE[1]"]) for r in by_mass[1.3])
    assert all(r["error"] == "the evaluation failed: ZeroDivisionError: m2 = 1.5 upsets this evaluation"
               for r in by_mass[1.5])
    # (a death counts against the tasks queued on the worker too: the 1.5 samples must still come
    # back with their own error, not as casualties of the 1.7 ones)
    assert all(r["error"] == "every worker process that ran this sample died, also with no other sample running"
               " (2 of them; a crash in an FMU, or out of memory?): dask gives up on a task after"
               " distributed.scheduler.allowed-failures = 1" for r in by_mass[1.7])


# ---------------------------------------------------------------------------------------------------- the CLI

SWEEP = ["sweep", "--vary", "plant.m2=uniform(1.2,1.8)", "--vary", "plant.m1=normal(0.5,0.05)", "--samples", "40",
         "--seed", "4", "--stop-time", "0.5", "--build-dir", "build/fmus"]
BAR = ("\r", "\x1b[", "run/s", "█", "it/s")


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "ansftsmc", *args], cwd=cwd, capture_output=True, text=True,
                          env=_environment(), timeout=300)


def _journal_runs(path):
    lines = path.read_bytes().split(b"\n")
    assert lines[-1] == b""                               # nothing half-written
    return [json.loads(line)["run"] for line in lines[1:-1]]


@pytest.fixture(scope="module")
def uninterrupted(cluster):
    """The study run at once, serially in the CLI's process: samples.csv and summary.csv."""
    done = cli(*SWEEP, "--workers", "0", "--out", "reference", "-q", cwd=cluster.client_dir)
    assert done.returncode == 0 and done.stdout == "" and done.stderr == "", done.stderr
    return {name: (cluster.client_dir / "reference" / name).read_bytes() for name in ("samples.csv", "summary.csv")}


@pytest.mark.parametrize("signum, where", [(signal.SIGINT, "scheduler"), (signal.SIGTERM, "scheduler"),
                                           (signal.SIGTERM, "serial")])
def test_a_stopped_study_keeps_its_rows_and_resumes(cluster, uninterrupted, signum, where):
    out = f"stopped-{signum.name}-{where}"
    journal = cluster.client_dir / out / "journal.jsonl"
    placement = ["--scheduler", cluster.address] if where == "scheduler" else ["--workers", "0"]
    process = subprocess.Popen([sys.executable, "-m", "ansftsmc", *SWEEP, *placement, "--out", out],
                               cwd=cluster.client_dir, env=_environment(), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (journal.is_file() and journal.read_bytes().count(b"\n") > 3):     # the header and 3 runs
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.01)
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 128 + signum, stderr
    finished = _journal_runs(journal)
    assert 3 <= len(finished) < 40 and len(set(finished)) == len(finished)
    assert stderr.endswith(f"ansftsmc sweep: stopped by {signum.name}: {len(finished)} of 40 runs are in"
                           f" {Path(out) / 'journal.jsonl'}; the same command with --resume runs the others\n"), stderr
    assert "Traceback" not in stderr and not any(mark in stderr for mark in BAR)
    assert not (cluster.client_dir / out / "samples.csv").exists()
    rows = [json.loads(line)["row"] for line in journal.read_text().splitlines()[1:]]
    assert not any(r["error"] for r in rows)               # the signal is no sample's error

    done = cli(*SWEEP, *placement, "--out", out, "--resume", cwd=cluster.client_dir)
    assert done.returncode == 0, done.stderr
    assert f"resuming {Path(out) / 'journal.jsonl'}: {len(finished)} of 40 runs done, {40 - len(finished)} to run" \
        in done.stdout
    assert not any(mark in done.stderr for mark in BAR), done.stderr       # stderr a pipe: no progress bar
    assert sorted(_journal_runs(journal)) == list(range(40))
    for name, expected in uninterrupted.items():
        assert (cluster.client_dir / out / name).read_bytes() == expected, name


def test_resume_checks_that_the_study_is_the_same(cluster, uninterrupted):
    other = [a if a != "4" else "5" for a in SWEEP]          # --seed 5
    other[other.index("--stop-time") + 1] = "0.4"
    done = cli(*other, "--workers", "0", "--out", "reference", "--resume", cwd=cluster.client_dir)
    assert done.returncode == 2
    assert done.stderr == (f"ansftsmc sweep: error: --resume: {Path('reference') / 'journal.jsonl'} is the journal"
                           " of another study: seed: 4 in the journal, 5 now; settings.stop_time: 0.5 in the"
                           " journal, 0.4 now; run without --resume to start the study afresh\n")
    assert (cluster.client_dir / "reference" / "samples.csv").read_bytes() == uninterrupted["samples.csv"]
    # a finished study resumed runs nothing, and writes the same tables
    done = cli(*SWEEP, "--workers", "0", "--out", "reference", "--resume", "-q", cwd=cluster.client_dir)
    assert done.returncode == 0 and done.stdout == "" and done.stderr == "", done.stderr
    assert (cluster.client_dir / "reference" / "samples.csv").read_bytes() == uninterrupted["samples.csv"]


def test_progress_bar_on_a_terminal_only(cluster):
    args = [sys.executable, "-m", "ansftsmc", "sweep", "--vary", "plant.m2=uniform(1.2,1.8)", "--samples", "3",
            "--stop-time", "0.2", "--workers", "0", "--build-dir", "build/fmus", "--out", "bar"]
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))     # a terminal of 100 columns
    process = subprocess.Popen(args, cwd=cluster.client_dir, env=_environment(), stdout=subprocess.DEVNULL,
                               stderr=slave)
    os.close(slave)
    output = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:       # EIO: the other end is closed
            break
        if not chunk:
            break
        output += chunk
    os.close(master)
    assert process.wait(timeout=120) == 0, output
    text = output.decode("utf-8", "replace")
    assert "3/3" in text and "run/s" in text and "100%" in text and "<" in text, text     # count, rate, ETA


# ---- a cluster that only takes clients with its certificates (TLS) ---------------------------------

def _certificates(folder):
    """A certificate authority and one certificate and key it signed (distributed's Security.temporary)."""
    from distributed.security import Security
    temporary = Security.temporary()
    folder.mkdir(parents=True, exist_ok=True)
    files = {"ca": folder / "ca.pem", "cert": folder / "cert.pem", "key": folder / "key.pem"}
    files["ca"].write_text(temporary.tls_ca_file)
    files["cert"].write_text(temporary.tls_client_cert)
    files["key"].write_text(temporary.tls_client_key)
    return files


def test_a_study_on_a_tls_only_scheduler_and_a_client_without_its_certificates_is_refused(fmu_dir, tmp_path):
    certificates = _certificates(tmp_path / "certs")
    tls = ["--tls-ca-file", str(certificates["ca"]), "--tls-cert", str(certificates["cert"]),
           "--tls-key", str(certificates["key"])]
    env = _environment()
    scheduler_file = tmp_path / "scheduler.json"
    logs = open(tmp_path / "cluster.log", "w")
    processes = [subprocess.Popen([str(DASK), "scheduler", "--protocol", "tls", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", str(scheduler_file), *tls], cwd=tmp_path,
                                  env=env, stdout=logs, stderr=subprocess.STDOUT)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() or "address" not in scheduler_file.read_text():
            assert time.monotonic() < deadline, (tmp_path / "cluster.log").read_text()
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tls://127.0.0.1:")
        processes.append(subprocess.Popen([str(DASK), "worker", address, "--nthreads", "1", "--no-dashboard",
                                           "--local-directory", str(tmp_path / "worker"), *tls], cwd=tmp_path,
                                          env=env, stdout=logs, stderr=subprocess.STDOUT))
        shutil.copytree(fmu_dir, tmp_path / "client" / "build" / "fmus")
        study = ["sweep", "--vary", "plant.m2=uniform(1.2,1.8)", "--samples", "2", "--seed", "1", "--stop-time", "0.2",
                 "--scheduler", address, "--out", "o", "-q"]
        done = subprocess.run([sys.executable, "-m", "ansftsmc", *study, *tls], cwd=tmp_path / "client", env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        assert len((tmp_path / "client" / "o" / "samples.csv").read_text().splitlines()) == 3
        # without the certificates: the command line says what it needs, and dask's own client is refused
        done = subprocess.run([sys.executable, "-m", "ansftsmc", *study], cwd=tmp_path / "client", env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 2 and "is a TLS scheduler: give --tls-ca-file, --tls-cert and --tls-key" in done.stderr
        from dask.distributed import Client
        from distributed.security import Security
        for security in (None, Security.temporary()):      # no TLS; TLS with another authority's certificate
            target = address.replace("tls://", "tcp://") if security is None else address
            with pytest.raises((OSError, TimeoutError)):
                Client(target, security=security, timeout="5s")
    finally:
        for process in reversed(processes):
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
        logs.close()
