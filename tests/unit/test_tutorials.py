"""The tutorials of docs/tutorials run as written: each page's ```python
blocks are executed in order as one script, in a fresh folder, and what
they computed is checked against the physics the page states."""

from __future__ import annotations

import contextlib
import importlib.util
import re
from pathlib import Path

import pytest

TUTORIALS = Path(__file__).resolve().parents[2] / "docs" / "tutorials"
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(page: Path) -> list[str]:
    """The ```python code blocks of a Markdown page, in order."""
    return _BLOCK.findall(page.read_text())


def run_tutorial(name: str, folder: Path, monkeypatch, after_block=None) -> dict:
    """Execute the tutorial's blocks in ``folder``; return their namespace.
    ``after_block(i, namespace)``, if given, is called after each block."""
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(folder)
    namespace: dict = {"__name__": f"tutorial_{name}"}
    blocks = python_blocks(TUTORIALS / f"{name}.md")
    assert len(blocks) >= 4, f"{name}.md: expected its code blocks"
    for i, block in enumerate(blocks):
        exec(compile(block, f"{name}.md[block {i}]", "exec"), namespace)
        if after_block is not None:
            after_block(i, namespace)
    return namespace


def test_every_tutorial_page_has_a_test():
    pages = sorted(p.stem for p in TUTORIALS.glob("*.md"))
    assert pages == ["dask_sweep", "first_foil"]


def test_first_flexible_foil(tmp_path, monkeypatch):
    ns = run_tutorial("first_foil", tmp_path, monkeypatch)
    m, rigid = ns["m"], ns["rigid"].metrics
    # The rigid foil's three powers are one power (only the driven element moves).
    assert rigid["Cp_fluid"] == pytest.approx(rigid["Cp"], rel=1e-9)
    assert rigid["Cp_actuator"] == pytest.approx(rigid["Cp"], rel=1e-9)
    # Its TE moves 2 c sin(theta_0): A* = 1 (to the 50 steps' sampling of the peak).
    assert rigid["A_star"] == pytest.approx(1.0, abs=0.01)
    # Near resonance the hinge amplifies the tail's swing and the thrust
    # (the page says about 1.5 and two thirds).
    assert 1.3 < m["A_star"] < 1.7 and 1.4 < m["Ct"] / rigid["Ct"] < 1.9
    # Undamped: the actuator's power goes into the fluid (equal once
    # periodic; four coarse cycles: to 1 %), and the paper's Cp leaves out
    # the power through the passive element's inertia (Cp < Cp_actuator).
    assert m["Cp_damping"] == 0.0
    assert m["Cp_actuator"] == pytest.approx(m["Cp_fluid"], rel=0.01)
    assert m["Cp"] < 0.99 * m["Cp_actuator"]
    assert m["eta"] == pytest.approx(m["Ct"] / m["Cp"], rel=1e-12)
    # The figure and the file, written where the page says.
    assert (tmp_path / "first_foil.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ns["fig"].axes
    again = ns["again"]
    assert again.metrics == ns["result"].metrics
    assert again.dataset["time"].attrs["units"] == "s"
    assert again.dataset["time"].size == ns["result"].info["steps"]


@pytest.fixture(scope="module")
def dask_tutorial(tmp_path_factory) -> dict:
    """The dask_sweep tutorial, run once for its two tests: its namespace,
    its folder, and (``sockets``) what this process and its children listen
    on once the tutorial's LocalCluster (its first block) has its 2 workers;
    None without psutil."""
    pytest.importorskip("distributed")
    import os

    folder = tmp_path_factory.mktemp("dask_tutorial")
    seen: dict = {}

    def after_block(i: int, namespace: dict) -> None:
        seen["namespace"] = namespace
        if i == 0 and importlib.util.find_spec("psutil") is not None:
            namespace["cluster"].wait_for_workers(2, timeout=60)
            seen["sockets"] = listening(os.getpid(), same_sid=True)

    try:
        with pytest.MonkeyPatch.context() as monkeypatch:
            namespace = run_tutorial("dask_sweep", folder, monkeypatch, after_block)
    finally:
        # A block that failed must not leave the cluster's processes behind.
        cluster = seen.get("namespace", {}).get("cluster")
        if cluster is not None:
            cluster.close()
    return {"ns": namespace, "folder": folder, "sockets": seen.get("sockets")}


@pytest.mark.xdist_group("dask-tutorial")  # one run of the tutorial for both
def test_a_sweep_on_a_dask_cluster(dask_tutorial):
    ns, tmp_path = dask_tutorial["ns"], dask_tutorial["folder"]
    ds, again, later = ns["ds"], ns["again"], ns["later"]
    assert ds.sizes == {"lambda_": 2, "pi_k": 2}
    assert (ds["status"] == "done").all()
    assert ns["same"] is True and bool((later["Ct"] == ds["Ct"]).all())
    assert len(list((tmp_path / "out" / "quick_sweep").glob("case-*.nc"))) == 4
    # A case on the cluster is the case run here: the same numbers to
    # round-off (the solver is deterministic; only the process differs).
    import flexfin
    from flexfin.studies.runner import examples_dir

    case = flexfin.load_case(examples_dir() / "one_hinge.toml").with_updates({
        "foil.panels": 40, "solver.steps_per_cycle": 20, "solver.max_cycles": 2,
        "solver.min_cycles": 1, "hinge[0].position": 0.6, "hinge[0].pi_k": 0.5})
    here = flexfin.simulate(case, progress=False).metrics
    there = ds.sel(lambda_=0.6, pi_k=0.5)  # axis "lambda" (open_sweep names it lambda_)
    for key in ("Ct", "Cp", "Cp_actuator", "A_star"):
        assert float(there[key]) == pytest.approx(here[key], rel=1e-9, abs=1e-12), key


# --------------------------------------------------------------------------
# The tutorial's shell set-up of a cluster listens on 127.0.0.1 only
# --------------------------------------------------------------------------

_SH_BLOCK = re.compile(r"^```sh\n(.*?)^```", re.S | re.M)
_DASK_CLI = {"scheduler": "distributed.cli.dask_scheduler", "worker": "distributed.cli.dask_worker"}


def shell_cluster_commands(page: Path, ports: dict[str, str]) -> list[list[str]]:
    """The ``dask scheduler`` and ``dask worker`` commands of the page's
    first ```sh block that has them, as argument lists for this Python
    (``python -m distributed.cli.dask_*``), its ports replaced by ``ports``
    (free ones: several people share a machine)."""
    import shlex
    import sys

    for block in _SH_BLOCK.findall(page.read_text()):
        for old, new in ports.items():
            block = block.replace(old, new)
        lines = block.replace("\\\n", " ").splitlines()
        commands = [shlex.split(line.rstrip().rstrip("&")) for line in lines
                    if line.startswith(("dask scheduler", "dask worker"))]
        if commands:
            return [[sys.executable, "-m", _DASK_CLI[c[1]], *c[2:]] for c in commands]
    raise AssertionError(f"{page.name}: no ```sh block starts a Dask cluster")


def _free_port() -> str:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return str(sock.getsockname()[1])


def listening(pid: int, same_sid: bool = False) -> list[tuple[int, str, int]]:
    """(pid, address, port) of every TCP socket that the process ``pid`` and
    its children listen on; with ``same_sid``, only the children that share
    its sid (``os.getsid``; not those detached by setsid, such as the Dask
    cluster that the tests share, tests/unit/dask_cluster.py)."""
    import os

    import psutil

    root = psutil.Process(pid)
    found = []
    for proc in [root, *root.children(recursive=True)]:
        try:
            if same_sid and os.getsid(proc.pid) != os.getsid(pid):
                continue
            conns = (proc.net_connections if hasattr(proc, "net_connections")
                     else proc.connections)(kind="tcp")
        except (psutil.NoSuchProcess, ProcessLookupError):
            continue
        found += [(proc.pid, c.laddr.ip, c.laddr.port) for c in conns
                  if c.status == psutil.CONN_LISTEN]
    return found


def test_the_tutorial_s_shell_cluster_listens_on_127_0_0_1_only(tmp_path):
    """Every socket of the scheduler (its port, its HTTP server) and of each
    worker (comm, nanny, HTTP) is bound to 127.0.0.1, none to 0.0.0.0 or ::."""
    import os
    import signal
    import subprocess
    import time

    pytest.importorskip("distributed")
    pytest.importorskip("psutil")
    from distributed import Client

    port = _free_port()
    commands = shell_cluster_commands(TUTORIALS / "dask_sweep.md",
                                      {"8786": port, "8787": _free_port()})
    assert [c[2] for c in commands] == list(_DASK_CLI.values())
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    procs = []
    try:
        for command in commands:
            procs.append(subprocess.Popen(command, cwd=tmp_path, env=env, start_new_session=True,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            if len(procs) == 1:
                deadline = time.monotonic() + 60
                while not any(p == int(port) for _, _, p in listening(procs[0].pid)):
                    assert procs[0].poll() is None and time.monotonic() < deadline
                    time.sleep(0.1)
        with Client(f"tcp://127.0.0.1:{port}", timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            workers = list(client.scheduler_info()["workers"])
        sockets = [s for proc in procs for s in listening(proc.pid)]
    finally:
        for proc in procs[::-1]:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in procs[::-1]:
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
    print(f"{len(sockets)} listening sockets: {sorted(s[1:] for s in sockets)}")
    assert all(w.startswith("tcp://127.0.0.1:") for w in workers), workers
    assert {ip for _, ip, _ in sockets} == {"127.0.0.1"}, sockets
    by_pid = {pid for pid, _, _ in sockets}
    # the scheduler (port and HTTP), and each worker process (comm and HTTP)
    assert len([s for s in sockets if s[0] == procs[0].pid]) >= 2
    assert len(by_pid) >= 3 and len(sockets) >= 6, sockets


@pytest.mark.xdist_group("dask-tutorial")
def test_the_tutorial_s_local_cluster_listens_on_127_0_0_1_only(dask_tutorial):
    """The tutorial's LocalCluster (its first block): the scheduler in this
    process, the workers and nannies in its children, all on 127.0.0.1
    (looked at once it has its 2 workers, before the next block runs)."""
    pytest.importorskip("psutil")
    assert "LocalCluster(" in python_blocks(TUTORIALS / "dask_sweep.md")[0]
    sockets = dask_tutorial["sockets"]
    print(f"{len(sockets)} listening sockets: {sorted(s[1:] for s in sockets)}")
    assert {ip for _, ip, _ in sockets} == {"127.0.0.1"}, sockets
    assert len({pid for pid, _, _ in sockets}) >= 3, sockets
