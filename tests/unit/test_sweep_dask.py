"""Sweeps on a real Dask cluster: a ``dask scheduler`` and two ``dask worker``
processes started on this machine (the set-up of docs/cluster.md, with
localhost for the cluster's nodes).

The same tiny sweep runs locally (worker processes) and on the cluster; the
metrics must agree to round-off. The cluster is started once for the whole
test run (tests/unit/conftest.py) and its processes are killed by the
fixture's finaliser.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from dask_cluster import Cluster  # noqa: E402 (tests/unit is on the path)

from flexfin.results.result import METRIC_KEYS  # noqa: E402
from flexfin.sweep import open_sweep, plan_sweep, run_sweep  # noqa: E402

HERE = Path(__file__).resolve().parent

# Rigid foils as small as the solver allows: 4 cases of a fraction of a second.
SWEEP = {
    "name": "dask_check",
    "base": {"foil": {"panels": 40},
             "solver": {"steps_per_cycle": 20, "max_cycles": 2, "min_cycles": 1}},
    "axis": [{"name": "f", "key": "motion.frequency", "values": [2.0, 2.87]},
             {"name": "theta", "key": "motion.pitch_amplitude_deg", "values": [3.0, 5.0]}],
}


# Every test that takes it is in the xdist group "dask-cluster" (--dist
# loadgroup): the shared cluster (tests/unit/conftest.py) starts once, in
# one worker.
@pytest.fixture
def cluster(dask_cluster):
    """A scheduler and 2 single-thread workers, as subprocesses (the shared
    one); a task is tried twice (once again after its worker died)."""
    return dask_cluster


@pytest.mark.xdist_group("dask-cluster")
def test_the_cluster_gives_the_same_metrics_as_local_processes(cluster, tmp_path):
    local = run_sweep(SWEEP, tmp_path / "local", workers=2)
    remote = run_sweep(SWEEP, tmp_path / "cluster", scheduler=cluster.file)
    assert local["status"].values.ravel().tolist() == ["done"] * 4
    assert remote["status"].values.ravel().tolist() == ["done"] * 4
    assert remote.attrs["cases_run"] == 4
    for key in METRIC_KEYS:
        np.testing.assert_allclose(remote[key].values, local[key].values, rtol=1e-12,
                                   atol=1e-15, err_msg=key)
    # The same case files, by name.
    assert sorted(p.name for p in (tmp_path / "local").glob("case-*.nc")) == \
        sorted(p.name for p in (tmp_path / "cluster").glob("case-*.nc"))

    # A rerun on the cluster has nothing left to do.
    again = run_sweep(SWEEP, tmp_path / "cluster", scheduler=cluster.file)
    assert again.attrs["cases_run"] == 0


@pytest.mark.xdist_group("dask-cluster")
def test_a_failing_case_on_the_cluster_is_recorded_and_the_others_finish(cluster, tmp_path):
    from sweep_stand_in import FAIL_SIMULATION, fake_runner, freq_sweep

    spec = freq_sweep([1.0, FAIL_SIMULATION, 2.0])
    ds = run_sweep(spec, tmp_path / "out", scheduler=cluster.file, runner=fake_runner)
    assert ds["status"].values.tolist() == ["done", "failed", "done"]
    failed = plan_sweep(spec).cases[1]
    record = json.loads((tmp_path / "out" / failed.error_file).read_text())
    assert record["kind"] == "simulation" and "not finite" in record["message"]
    assert open_sweep(tmp_path / "out")["Ct"].values[2] == 2.0


@pytest.mark.xdist_group("dask-cluster")
def test_the_command_runs_on_the_cluster(cluster, tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text("[base.foil]\npanels = 40\n"
                     "[base.solver]\nsteps_per_cycle = 20\nmax_cycles = 1\nmin_cycles = 1\n"
                     '[[axis]]\nkey = "motion.frequency"\nvalues = [2.0, 3.0]\n')
    proc = subprocess.run([sys.executable, "-m", "flexfin", "sweep", str(sweep),
                           "-o", str(tmp_path / "out"), "--scheduler", cluster.file],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "2 of 2 cases done" in proc.stderr


# --------------------------------------------------------------------------
# Faults: a killed worker, a killed scheduler
# --------------------------------------------------------------------------

SLOW_S = 1.5


def slow_runner(case):
    """fake_runner's result (and its log line) after SLOW_S seconds."""
    from sweep_stand_in import fake_runner

    result = fake_runner(case)
    time.sleep(SLOW_S)
    return result


def _calls(log: str, values) -> int:
    path = Path(log)
    return sum(float(x) in values for x in path.read_text().split()) if path.exists() else 0


@pytest.mark.xdist_group("dask-cluster")
def test_a_killed_worker_s_case_is_rerun_by_dask_and_the_sweep_completes(cluster, tmp_path):
    import threading

    from sweep_stand_in import freq_sweep

    values = [2.1, 2.2, 2.3, 2.4]
    log = cluster.env["FLEXFIN_FAKE_LOG"]
    with cluster.client() as client:
        pids = list(client.run(os.getpid).values())
    outcome = {}

    def sweep():
        outcome["ds"] = run_sweep(freq_sweep(values, name="killed_worker"), tmp_path / "out",
                                  scheduler=cluster.file, runner=slow_runner)

    thread = threading.Thread(target=sweep)
    thread.start()
    deadline = time.monotonic() + 60
    while _calls(log, values) < 2:  # both workers are running a case
        assert time.monotonic() < deadline and thread.is_alive(), "no case started"
        time.sleep(0.05)
    os.kill(pids[0], signal.SIGKILL)
    thread.join(120)
    assert not thread.is_alive()
    ds = outcome["ds"]
    assert ds["status"].values.tolist() == ["done"] * 4
    assert _calls(log, values) == 5  # the killed worker's case ran again
    assert not list((tmp_path / "out").glob("*.error.json"))
    cluster.wait_for_workers(2)  # its nanny started a new one


@pytest.mark.xdist_group("dask-cluster")
def test_a_case_that_kills_every_worker_is_recorded_and_rerun_next_time(cluster, tmp_path):
    from sweep_stand_in import KILL_WORKER, fake_runner, freq_sweep

    # Alone: a case queued on a worker that dies is a suspect too.
    spec = freq_sweep([KILL_WORKER], name="killer")
    ds = run_sweep(spec, tmp_path / "out", scheduler=cluster.file, runner=fake_runner)
    assert ds["status"].values.tolist() == ["failed"]
    record = json.loads((tmp_path / "out" / plan_sweep(spec).cases[0].error_file).read_text())
    assert record["kind"] == "crash" and "KilledWorker" in record["message"]
    cluster.wait_for_workers(2)
    again = run_sweep(spec, tmp_path / "out", workers=1, runner=fake_runner)
    assert again.attrs["cases_run"] == 1  # a crash is always retried


def _settled(out: Path, seconds: float = 1.5) -> set[str]:
    """The folder's file names, once they have not changed for ``seconds``
    (a worker that outlived the sweep has finished writing)."""
    stable_since, seen = time.monotonic(), None
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        now = frozenset(p.name for p in out.iterdir())
        if now != seen:
            stable_since, seen = time.monotonic(), now
        elif time.monotonic() - stable_since > seconds:
            return set(now)
        time.sleep(0.1)
    raise AssertionError("the worker still writes 30 s after the sweep stopped")


def test_a_killed_scheduler_stops_the_sweep_in_one_line_and_late_writes_are_not_kept(
        tmp_path):
    n = 8
    sweep = tmp_path / "s.toml"
    sweep.write_text("[base.foil]\npanels = 40\n[base.motion]\npitch_amplitude_deg = 5.0\n"
                     "[base.solver]\nsteps_per_cycle = 20\nmax_cycles = 2\nmin_cycles = 2\n"
                     f'[[axis]]\nkey = "motion.frequency"\n'
                     f"range = {{ start = 2.0, stop = 3.0, num = {n} }}\n")
    out = tmp_path / "out"
    (tmp_path / "cluster").mkdir()
    lone = Cluster(tmp_path / "cluster", 1)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "flexfin", "sweep", str(sweep), "-o",
                                 str(out), "--scheduler", lone.file],
                                stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while len(list(out.glob("case-*.nc"))) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.02)
        os.killpg(lone.procs[0].pid, signal.SIGKILL)
        killed = time.monotonic()
        stderr = proc.communicate(timeout=60)[1]
        stopped = time.monotonic() - killed
        assert proc.returncode == 4, stderr
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("scheduler error: "), lines
        assert stopped < 10.0
        kept = {p.name for p in out.glob("case-*.nc")}  # as the sweep left them
        print(f"exit 4 {stopped:.2f} s after the scheduler was killed")
        files = _settled(out)  # the orphaned worker ends its case
    finally:
        lone.stop()
    late = sorted(name for name in files if name.endswith(".tmp"))
    print(f"{len(kept)} cases kept; written after the sweep stopped: {late}")
    assert {name for name in files if name.endswith(".nc")} == kept
    assert not list(out.glob("*.error.json"))
    rerun = subprocess.run([sys.executable, "-m", "flexfin", "sweep", str(sweep), "-o", str(out),
                            "--workers", "1"], capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{n} of {n} cases done ({n - len(kept)} run now)" in rerun.stderr
    assert not list(out.glob("*.tmp"))


def gated_runner(case):
    """fake_runner's result once the file $FLEXFIN_GATE exists (at most 60 s)."""
    from sweep_stand_in import fake_runner

    result = fake_runner(case)
    gate = Path(os.environ["FLEXFIN_GATE"])
    deadline = time.monotonic() + 60
    while not gate.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    return result


def test_a_case_finished_after_the_scheduler_died_and_the_lock_was_released_is_not_kept(
        tmp_path, monkeypatch):
    """The worker of a killed scheduler goes on with its case. It finishes
    it (the test opens its gate) only after the sweep stopped and released
    the folder lock: it writes a temporary file, no case file; the resume
    runs the case and removes that file."""
    import threading

    from sweep_stand_in import freq_sweep

    from flexfin.sweep import SchedulerError
    from flexfin.sweep.store import folder_lock

    gate, log = tmp_path / "gate", tmp_path / "calls.log"
    monkeypatch.setenv("FLEXFIN_GATE", str(gate))  # here and on the worker
    (tmp_path / "cluster").mkdir()
    lone = Cluster(tmp_path / "cluster", 1, env={"FLEXFIN_FAKE_LOG": str(log)})
    out, spec = tmp_path / "out", freq_sweep([2.1], name="gated")
    outcome = {}

    def sweep():
        try:
            run_sweep(spec, out, scheduler=lone.file, runner=gated_runner, connect_timeout=2.0)
        except BaseException as err:  # noqa: BLE001 (the test looks at it)
            outcome["error"] = err

    thread = threading.Thread(target=sweep)
    try:
        thread.start()
        deadline = time.monotonic() + 60
        while _calls(str(log), [2.1]) < 1:  # the worker runs the case
            assert time.monotonic() < deadline and thread.is_alive(), outcome
            time.sleep(0.05)
        os.killpg(lone.procs[0].pid, signal.SIGKILL)
        thread.join(30)
        assert not thread.is_alive() and isinstance(outcome.get("error"), SchedulerError)
        with folder_lock(out):  # released
            pass
        gate.touch()  # the orphaned worker finishes its case now
        deadline = time.monotonic() + 30
        while not list(out.glob("case-*.nc.*.tmp")):
            assert time.monotonic() < deadline, "the orphaned worker wrote nothing"
            time.sleep(0.05)
        files = _settled(out, 0.5)
    finally:
        gate.touch()
        lone.stop()
    assert not [name for name in files if name.endswith((".nc", ".error.json"))], files
    again = run_sweep(spec, out, workers=0, runner=gated_runner)
    assert again.attrs["cases_run"] == 1 and again["status"].values.tolist() == ["done"]
    assert not list(out.glob("*.tmp"))


# --------------------------------------------------------------------------
# A TLS cluster
# --------------------------------------------------------------------------

def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def self_signed(folder: Path) -> tuple[Path, Path, Path]:
    """A CA and one certificate it signs for 127.0.0.1 (scheduler, workers
    and client share it), made with the openssl command: (ca, cert, key)."""
    import shutil

    if shutil.which("openssl") is None:
        pytest.skip("making TLS certificates needs the openssl command")
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    _openssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
             "-subj", "/CN=flexfin test CA", "-addext", "basicConstraints=critical,CA:TRUE",
             "-addext", "keyUsage=critical,keyCertSign,cRLSign", cwd=folder)
    _openssl("req", *ec, "-keyout", "node.key", "-out", "node.csr", "-subj", "/CN=127.0.0.1",
             cwd=folder)
    (folder / "node.ext").write_text(
        "basicConstraints=CA:FALSE\nkeyUsage=digitalSignature,keyEncipherment\n"
        "extendedKeyUsage=serverAuth,clientAuth\nsubjectAltName=IP:127.0.0.1,DNS:localhost\n"
        "authorityKeyIdentifier=keyid\nsubjectKeyIdentifier=hash\n")
    _openssl("x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
             "-CAcreateserial", "-out", "node.pem", "-days", "2", "-extfile", "node.ext",
             cwd=folder)
    return folder / "ca.pem", folder / "node.pem", folder / "node.key"


def test_a_sweep_over_a_tls_cluster_gives_the_local_results(tmp_path):
    from distributed.security import Security

    ca, cert, key = self_signed(tmp_path)
    tls = ["--tls-ca-file", str(ca), "--tls-cert", str(cert), "--tls-key", str(key)]
    (tmp_path / "cluster").mkdir()
    secure = Cluster(tmp_path / "cluster", 1, tls, scheduler_options=["--protocol", "tls"],
                     env={"DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION": "True"},
                     security=Security(tls_ca_file=str(ca), tls_client_cert=str(cert),
                                       tls_client_key=str(key), require_encryption=True))
    sweep = tmp_path / "s.toml"
    sweep.write_text("[base.foil]\npanels = 40\n[base.motion]\npitch_amplitude_deg = 5.0\n"
                     "[base.solver]\nsteps_per_cycle = 20\nmax_cycles = 1\nmin_cycles = 1\n"
                     '[[axis]]\nkey = "motion.frequency"\nvalues = [2.0, 3.0]\n')
    try:
        address = json.loads(Path(secure.file).read_text())["address"]
        assert address.startswith("tls://127.0.0.1:")

        def command(*args: str, env=None) -> subprocess.CompletedProcess:
            return subprocess.run([sys.executable, "-m", "flexfin", "sweep", str(sweep), *args],
                                  capture_output=True, text=True, timeout=300,
                                  env=dict(os.environ, **(env or {})))

        plain = command("-o", str(tmp_path / "plain"), "--scheduler", address)
        assert plain.returncode == 4 and len(plain.stderr.strip().splitlines()) == 1, \
            plain.stderr
        remote = command("-o", str(tmp_path / "tls"), "--scheduler", address, *tls)
        assert remote.returncode == 0, remote.stderr
        # No --tls-* options: Dask's configuration (distributed.comm.tls.*), here
        # by its environment variables, as docs/cluster.md says.
        configured = command("-o", str(tmp_path / "config"), "--scheduler", address, env={
            "DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION": "True",
            "DASK_DISTRIBUTED__COMM__TLS__CA_FILE": str(ca),
            "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": str(cert),
            "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": str(key)})
        assert configured.returncode == 0, configured.stderr
    finally:
        secure.stop()
    # The reference: the same sweep run here (a command of its own would
    # only start another interpreter).
    run_sweep(sweep, tmp_path / "local", workers=0, progress=False)
    a, b = open_sweep(tmp_path / "tls"), open_sweep(tmp_path / "local")
    c = open_sweep(tmp_path / "config")
    for name in METRIC_KEYS:
        np.testing.assert_allclose(a[name].values, b[name].values, rtol=1e-12, atol=1e-15,
                                   err_msg=name)
        np.testing.assert_allclose(c[name].values, b[name].values, rtol=1e-12, atol=1e-15,
                                   err_msg=name)


class _FakeClient:
    """What _dask_thread_plan asks of a client: each worker's cores
    (Client.run) and the scheduler's view of the workers."""

    def __init__(self, workers: dict[str, tuple[str, int, int]]):
        self.workers = workers  # address -> (host, nthreads, cores)

    def run(self, fn):
        return {address: cores for address, (_, _, cores) in self.workers.items()}

    def scheduler_info(self):
        return {"workers": {address: {"host": host, "nthreads": nthreads}
                            for address, (host, nthreads, _) in self.workers.items()}}


def test_the_thread_plan_shares_each_host_s_cores_among_its_task_threads():
    """Two one-thread workers on a 2-core host get one numba thread each (not
    numba's default of one per core each, which oversubscribed the cores);
    a lone worker gets its host's cores; a 16-core host with 4 workers of
    one thread, 4 each; a host with more task threads than cores, one."""
    from flexfin.sweep.executors import _dask_thread_plan

    plan = _dask_thread_plan(_FakeClient({
        "tcp://a:1": ("a", 1, 2), "tcp://a:2": ("a", 1, 2),
        "tcp://b:1": ("b", 1, 2),
        **{f"tcp://c:{i}": ("c", 1, 16) for i in range(4)},
        "tcp://d:1": ("d", 4, 2)}))
    assert plan["tcp://a:1"] == plan["tcp://a:2"] == 1
    assert plan["tcp://b:1"] == 2
    assert all(plan[f"tcp://c:{i}"] == 4 for i in range(4))
    assert plan["tcp://d:1"] == 1


def test_a_client_that_cannot_tell_gives_an_empty_plan():
    from flexfin.sweep.executors import _dask_thread_plan

    class Broken:
        def run(self, fn):
            raise OSError("lost")

    assert _dask_thread_plan(Broken()) == {}


def _numba_threads_runner(case):
    import numba

    raise RuntimeError(f"threads={numba.get_num_threads()}")


def test_a_case_on_a_dask_worker_runs_with_the_planned_numba_threads(monkeypatch, tmp_path):
    """run_case_on_dask sets the task thread's numba threads from the plan
    (one where the worker is not in it), restores them after, and leaves
    them alone where the worker's environment sets NUMBA_NUM_THREADS."""
    import distributed
    import numba

    from flexfin.sweep.executors import run_case_on_dask
    from flexfin.sweep.task import Task

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs a process of two or more numba threads")

    class Worker:
        address = "tcp://here:1"

    monkeypatch.setattr(distributed, "get_worker", lambda: Worker())
    toml = (HERE.parents[1] / "examples" / "baseline.toml").read_text()
    task = Task("case", toml, str(tmp_path), {}, runner=_numba_threads_runner)
    before = numba.get_num_threads()
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    assert "threads=1" in run_case_on_dask(task, {"tcp://here:1": 1})["message"]
    assert "threads=1" in run_case_on_dask(task, {})["message"]  # a worker not planned
    assert numba.get_num_threads() == before
    monkeypatch.setenv("NUMBA_NUM_THREADS", str(before))
    assert f"threads={before}" in run_case_on_dask(task, {"tcp://here:1": 1})["message"]
