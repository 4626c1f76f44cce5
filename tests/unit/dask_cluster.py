"""A Dask cluster of real processes for the tests: a ``dask scheduler``
and ``dask worker`` processes started on this machine (the set-up of
docs/cluster.md, with localhost for the cluster's nodes). The workers can
import this folder's modules (the sweep tests' stand-in solver)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

# Every listening socket on 127.0.0.1 (docs/cluster.md): ``--host`` alone
# leaves the HTTP server (dashboard, /health), which runs even with
# --no-dashboard, on all interfaces; a worker without ``--host`` binds its
# comm port to 0.0.0.0 and :: too.
SCHEDULER_LOOPBACK = ("--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                      "--dashboard-address", "127.0.0.1:0")
WORKER_LOOPBACK = ("--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0")


def _stop(procs: list[subprocess.Popen]) -> None:
    """SIGTERM every process group, then SIGKILL what is left."""
    for proc in procs:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + 10
    for proc in procs:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
        try:  # the group: the worker's nanny has a child process
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        if proc.poll() is None:
            proc.wait(timeout=10)


class Cluster:
    """A ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, with
    the options given (TLS, ...); the scheduler file is ``.file``."""

    def __init__(self, folder: Path, workers: int, options: list[str] = (),
                 env: dict[str, str] | None = None, scheduler_options: list[str] = (),
                 security=None):
        self.folder = folder
        self.file = str(folder / "scheduler.json")
        self.env = dict(os.environ)
        # The workers can import this folder's modules (the stand-in solver).
        self.env["PYTHONPATH"] = os.pathsep.join(
            [str(HERE), self.env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        self.env.setdefault("NUMBA_NUM_THREADS", "1")
        self.env.update(env or {})
        self.options = list(options)
        self.security = security
        self.procs: list[subprocess.Popen] = []
        self.logs = []
        try:
            self.start(["distributed.cli.dask_scheduler", *SCHEDULER_LOOPBACK,
                        "--scheduler-file", self.file, *scheduler_options], "scheduler")
            deadline = time.monotonic() + 60
            while not Path(self.file).exists() or not Path(self.file).read_text().strip():
                assert self.procs[0].poll() is None, (folder / "scheduler.log").read_text()
                assert time.monotonic() < deadline, "the scheduler did not start in 60 s"
                time.sleep(0.1)
            for i in range(workers):
                self.start(["distributed.cli.dask_worker", "--scheduler-file", self.file,
                            "--nworkers", "1", "--nthreads", "1", *WORKER_LOOPBACK,
                            "--local-directory", str(folder / f"w{i}")], f"worker{i}")
            self.wait_for_workers(workers)
        except BaseException:
            self.stop()
            raise

    def start(self, args: list[str], name: str) -> None:
        log = open(self.folder / f"{name}.log", "w")
        self.logs.append(log)
        self.procs.append(subprocess.Popen([sys.executable, "-m", *args, *self.options],
                                           stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                           cwd=self.folder, start_new_session=True))

    def client(self, **kwargs):
        from dask.distributed import Client

        return Client(scheduler_file=self.file, timeout=30, security=self.security, **kwargs)

    def wait_for_workers(self, n: int) -> None:
        with self.client() as client:
            client.wait_for_workers(n, timeout=60)

    def stop(self) -> None:
        _stop(self.procs[::-1])
        for log in self.logs:
            log.close()

    @property
    def address(self) -> str:
        """The scheduler's address (tcp://127.0.0.1:PORT), from its file."""
        return json.loads(Path(self.file).read_text())["address"]
