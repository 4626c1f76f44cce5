"""Sweeps under faults and hostile input: huge grids, a
scheduler address that is not a scheduler, output folders that hold other
files, a ``.lock`` symlink, a full disk and a read-only folder.

The stand-in solver of sweep_stand_in.py runs the cases, except where the
command line runs real (tiny) cases. A full disk is a 2 MiB tmpfs mounted
by the test: that needs root and a kernel that lets it mount; the tests
are skipped otherwise.
"""

from __future__ import annotations

import contextlib
import http.server
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from sweep_stand_in import fake_runner, freq_sweep, runner_cli  # (tests/unit is on the path)

from flexfin.sweep import SweepError, plan_sweep, run_sweep


def flexfin(*args: str, cwd: Path | None = None, timeout: float = 120):
    """Run the command; (exit code, stderr lines, seconds)."""
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "flexfin", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)
    return proc.returncode, proc.stderr.strip().splitlines(), time.monotonic() - start


def flexfin_here(*args: str, cwd: Path | None = None):
    """The command in this process (typer's CliRunner), for the checks that
    a process of its own adds nothing to (no Dask client, whose logs go to
    the process's stderr; no interpreter exit): (exit code, stderr lines)."""
    from flexfin.cli import app

    old = os.getcwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        result = runner_cli().invoke(app, list(args))
    finally:
        os.chdir(old)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception  # a traceback is never the command's one line
    return result.exit_code, result.stderr.strip().splitlines()


def tiny_sweep_file(folder: Path, n: int = 2, name: str = "s.toml") -> Path:
    path = folder / name
    path.write_text("[base.foil]\npanels = 40\n[base.motion]\npitch_amplitude_deg = 5.0\n"
                    "[base.solver]\nsteps_per_cycle = 20\nmax_cycles = 1\nmin_cycles = 1\n"
                    f'[[axis]]\nkey = "motion.frequency"\n'
                    f"range = {{ start = 2.0, stop = 3.0, num = {n} }}\n")
    return path


TINY_CASE = ("[foil]\npanels = 40\n[motion]\nfrequency = 2.0\npitch_amplitude_deg = 5.0\n"
             "[solver]\nsteps_per_cycle = 20\nmax_cycles = 1\nmin_cycles = 1\n")


# --------------------------------------------------------------------------
# Huge grids
# --------------------------------------------------------------------------

def test_a_huge_grid_is_refused_at_once_with_its_size(tmp_path):
    sweep = tmp_path / "huge.toml"
    sweep.write_text('[[axis]]\nkey = "motion.frequency"\nrange = { start = 1, stop = 2, num = 1000 }\n'
                     '[[axis]]\nkey = "motion.pitch_amplitude_deg"\n'
                     "range = { start = 1, stop = 5, num = 1000 }\n")
    code, lines, seconds = flexfin("sweep", str(sweep), "-o", str(tmp_path / "out"))
    assert code == 2 and len(lines) == 1, lines
    assert "1000 x 1000 = 1,000,000 points" in lines[0] and "100,000" in lines[0]
    # Refused before any grid is built (1e6 cases would take minutes): the
    # bound says "at once" with room for a loaded machine's start-up.
    assert seconds < 30 and not (tmp_path / "out").exists()

    start = time.monotonic()  # 10^7 points: refused before a value is built
    spec = {"axis": [{"key": "motion.frequency", "range": {"start": 1, "stop": 2,
                                                           "num": 10**7}}]}
    with pytest.raises(SweepError, match=r"10000000 = 10,000,000 points"):
        plan_sweep(spec)
    assert time.monotonic() - start < 1.0


def test_the_grid_limit_can_be_raised_or_lowered():
    spec = freq_sweep([1.0, 2.0, 3.0])
    with pytest.raises(SweepError, match="more than the limit of 2"):
        plan_sweep(spec, max_cases=2)
    assert len(plan_sweep(spec, max_cases=3).cases) == 3
    assert len(plan_sweep(spec, max_cases=None).cases) == 3


# --------------------------------------------------------------------------
# Scheduler addresses that are no scheduler
# --------------------------------------------------------------------------

@contextlib.contextmanager
def http_server():
    """A tiny HTTP server on 127.0.0.1 (what a Dask dashboard's port speaks)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                             http.server.SimpleHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server.server_address[1]
    finally:
        server.shutdown()
        server.server_close()


@contextlib.contextmanager
def closing_server(greeting: bytes = b""):
    """A TCP port that accepts, sends ``greeting`` and hangs up at once (with
    a greeting: a proxy that answers an unroutable address itself)."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            with contextlib.suppress(OSError):
                connection, _ = listener.accept()
                with contextlib.suppress(OSError):
                    connection.sendall(greeting)
                connection.close()

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield listener.getsockname()[1]
    finally:
        stop.set()
        listener.close()


@pytest.mark.parametrize("server", ["http", "hang-up", "proxy", "missing-file"])
def test_a_scheduler_address_that_is_no_scheduler_fails_in_one_line_with_exit_4(
        tmp_path, server):
    sweep = tiny_sweep_file(tmp_path)
    out = tmp_path / "out"
    if server == "missing-file":
        where = contextlib.nullcontext(str(tmp_path / "no-such-scheduler.json"))
    else:
        where = (http_server() if server == "http" else
                 closing_server(b"HTTP/1.1 502 Bad Gateway\r\n\r\n" if server == "proxy"
                                else b""))
    with where as port:
        address = port if server == "missing-file" else f"tcp://127.0.0.1:{port}"
        code, lines, seconds = flexfin("sweep", str(sweep), "-o", str(out),
                                       "--scheduler", address, "--connect-timeout", "2",
                                       timeout=60)
    assert code == 4, lines
    assert len(lines) == 1 and lines[0].startswith("scheduler error: "), lines
    if server != "missing-file":
        assert "cannot reach the Dask scheduler" in lines[0], lines
        assert "within 2 s" in lines[0], lines  # the --connect-timeout given
    # "HTTP/1.1" read as a Dask frame length is 3.5e18 bytes: numpy's
    # MemoryError must not be the reason given.
    assert "MemoryError" not in lines[0] and "EiB" not in lines[0], lines
    if server == "proxy":
        assert "does not speak Dask's protocol" in lines[0], lines
    # It gives up after the 2 s connect timeout instead of hanging (the
    # subprocess would be killed at 60 s); the bound leaves a loaded
    # machine room for the interpreter's start-up (10.8 s seen at load 15).
    assert seconds < 30.0
    assert not out.exists()


# --------------------------------------------------------------------------
# The output folder
# --------------------------------------------------------------------------

def test_a_different_sweep_is_refused_in_a_folder_that_holds_one(tmp_path):
    out = tmp_path / "out"
    first = run_sweep(freq_sweep([1.0, 2.0], name="first"), out, workers=0,
                      runner=fake_runner)
    assert first.attrs["cases_run"] == 2
    other = freq_sweep([3.0], name="other")
    with pytest.raises(SweepError, match=r"holds another sweep \(\"first\", axes f\).*--force"):
        run_sweep(other, out, workers=0, runner=fake_runner)
    assert flexfin_manifest_name(out) == "first"
    # The same sweep, grown, resumes as before.
    grown = run_sweep(freq_sweep([1.0, 2.0, 4.0], name="first"), out, workers=0,
                      runner=fake_runner)
    assert grown.attrs["cases_run"] == 1 and grown.attrs["cases_reused"] == 2
    # Asked for, the other sweep takes the folder; the earlier files stay.
    forced = run_sweep(other, out, workers=0, runner=fake_runner, force=True)
    assert forced.attrs["cases_run"] == 1 and flexfin_manifest_name(out) == "other"
    assert len(list(out.glob("case-*.nc"))) == 4


def flexfin_manifest_name(folder: Path) -> str:
    import json

    return json.loads((folder / "cases.json").read_text())["name"]


def test_o_dot_never_overwrites_the_users_files_and_o_empty_is_refused(tmp_path):
    sweep = tiny_sweep_file(tmp_path, name="sweep.toml")
    base = tmp_path / "base.toml"
    base.write_text("# my own base case\n")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    code, lines = flexfin_here("sweep", "sweep.toml", "-o", ".", cwd=tmp_path)
    assert code == 2 and len(lines) == 1, lines
    assert "holds files that are not a sweep's (base.toml, sweep.toml)" in lines[0]
    code, lines = flexfin_here("sweep", "sweep.toml", "-o", "", cwd=tmp_path)
    assert code == 2 and len(lines) == 1 and '-o ""' in lines[0], lines
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


@pytest.mark.parametrize("link", ["symbolic", "hard"])
def test_the_lock_never_follows_a_link_nor_truncates_its_target(tmp_path, link):
    out = tmp_path / "out"
    out.mkdir()
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me\n")
    if link == "symbolic":
        (out / ".lock").symlink_to(precious)
    else:
        os.link(precious, out / ".lock")
    with pytest.raises(SweepError, match=r"\.lock is (a symbolic link|a hard link)"):
        run_sweep(freq_sweep([1.0]), out, workers=0, runner=fake_runner)
    assert precious.read_text() == "keep me\n"
    assert not (out / "cases.json").exists()


# --------------------------------------------------------------------------
# A full disk, a read-only folder
# --------------------------------------------------------------------------

@contextlib.contextmanager
def mounted_tmpfs(folder: Path, size: str, read_only: bool = False):
    """A tmpfs at ``folder`` (skip the test when it cannot be mounted)."""
    folder.mkdir(parents=True, exist_ok=True)
    options = f"size={size}" + (",ro" if read_only else "")
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
                              capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError) as err:
        pytest.skip(f"cannot mount a tmpfs: {err}")
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs: {done.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True, timeout=30)


def fill(folder: Path, leave: int) -> Path:
    """Fill the file system of ``folder`` but for about ``leave`` bytes."""
    filler = folder / "filler"
    free = os.statvfs(folder).f_bavail * os.statvfs(folder).f_frsize
    filler.write_bytes(b"\0" * max(0, free - leave))
    return filler


def test_a_sweep_onto_a_full_disk_stops_with_one_line_and_leaves_no_temporary_file(tmp_path):
    sweep = tiny_sweep_file(tmp_path, n=6)
    with mounted_tmpfs(tmp_path / "tiny", "2m") as disk:
        filler = fill(disk, 50_000)  # a case or two fit
        out = disk / "out"
        code, lines, _ = flexfin("sweep", str(sweep), "-o", str(out), "--workers", "2")
        assert code == 1, lines
        assert len(lines) == 1 and "the disk is full" in lines[0] and "ENOSPC" in lines[0]
        assert not list(out.glob("*.tmp")) and not list(out.glob("*.error.json"))
        kept = len(list(out.glob("case-*.nc")))
        filler.unlink()  # space again: the same command resumes
        code, lines = flexfin_here("sweep", str(sweep), "-o", str(out), "--workers", "2")
        assert code == 0, lines
        assert kept < 6 and f"6 of 6 cases done ({6 - kept} run now)" in lines[-1]


def test_run_onto_a_full_disk_says_cannot_write_and_exits_1(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(TINY_CASE)
    with mounted_tmpfs(tmp_path / "tiny", "2m") as disk:
        for leave in (0, 8_000, 20_000):  # no room at all, or a part of the file
            filler = fill(disk, leave)
            code, lines = flexfin_here("run", str(case), "-q", "-o", str(disk / "out.nc"))
            assert code == 1, (leave, lines)
            assert len(lines) == 1 and lines[0].startswith(f"error: cannot write {disk}/out.nc")
            assert "the disk is full" in lines[0]
            assert sorted(p.name for p in disk.iterdir()) == ["filler"]
            filler.unlink()


def test_run_figure_into_a_read_only_folder_says_cannot_write_and_exits_1(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(TINY_CASE)
    with mounted_tmpfs(tmp_path / "ro", "1m", read_only=True) as folder:
        code, lines, _ = flexfin("run", str(case), "-q", "--figure", str(folder / "f.png"))
    assert code == 1 and len(lines) == 1, lines
    assert lines[0].startswith("error: cannot write") and "Read-only file system" in lines[0]



def test_tls_options_with_an_unencrypted_address_are_refused(tmp_path):
    sweep = tiny_sweep_file(tmp_path)
    pem = tmp_path / "x.pem"
    pem.write_text("")
    code, lines = flexfin_here("sweep", str(sweep), "-o", str(tmp_path / "out"), "--scheduler",
                               "tcp://127.0.0.1:8786", "--tls-ca-file", str(pem),
                               "--tls-cert", str(pem))
    assert code == 2 and len(lines) == 1 and "is not encrypted" in lines[0], lines
    assert not (tmp_path / "out").exists()


def test_a_future_lost_with_the_scheduler_is_not_recorded_as_a_crashed_case(tmp_path):
    """The scheduler can die between a worker writing its case and the
    client fetching the result: that case is done (its staged file becomes
    the case file), a case lost with the connection is left to the next
    run (no error file), and only the cluster killing the case's worker is
    a crash (retried)."""
    from distributed import KilledWorker
    from distributed.client import FutureCancelledError

    from flexfin.results.result import METRIC_KEYS
    from flexfin.sweep.executors import _failed_future_outcome
    from flexfin.sweep.task import Task, run_case_task

    def task(name):
        return Task(id=name, case_toml=tomlish_tiny_case(), folder=str(tmp_path), attrs={},
                    runner=fake_runner)

    written = task("written")
    assert run_case_task(written, "tok")["staged"]
    assert not written.nc_path.exists() and written.staged_path("tok").exists()
    outcome = _failed_future_outcome(written, OSError("connection closed"), "tok")
    assert outcome["status"] == "done" and set(METRIC_KEYS) <= set(outcome["metrics"])
    assert written.nc_path.exists() and not written.staged_path("tok").exists()
    again = _failed_future_outcome(written, OSError("connection closed"), "tok")
    assert again["status"] == "done"  # the case file, already kept
    for err in (OSError("Stream is closed"),
                FutureCancelledError("k", "scheduler-connection-lost")):
        assert _failed_future_outcome(task("lost"), err, "tok") is None
        assert not task("lost").error_path.exists()
    crashed = _failed_future_outcome(task("killer"), KilledWorker("k", _Worker(), 3), "tok")
    assert crashed["status"] == "failed" and crashed["kind"] == "crash"
    assert task("killer").error_path.exists()


def test_a_worker_that_finishes_after_its_sweep_stopped_leaves_no_case_file(tmp_path,
                                                                          monkeypatch):
    """A Dask worker can outlive its sweep (its scheduler was killed; Ctrl-C
    does not interrupt a running task) and finish a case after the sweep
    released the folder's lock. What it writes then (a result, a failure)
    goes only to a temporary name of that run: a resume does not take the
    case as done (nor as failed), removes the file and runs the case."""
    from flexfin.sweep import _tasks
    from flexfin.sweep.executors import run_case_on_dask
    from flexfin.sweep.store import cases_to_run

    from sweep_stand_in import FAIL_SIMULATION

    log = tmp_path / "calls.log"
    monkeypatch.setenv("FLEXFIN_FAKE_LOG", str(log))
    out = tmp_path / "out"
    run_sweep(freq_sweep([2.5], name="late"), out, workers=0, runner=fake_runner)
    spec = freq_sweep([2.0, FAIL_SIMULATION, 2.5], name="late")  # the sweep, edited
    plan = plan_sweep(spec)
    late = _tasks(plan, plan.cases[:2], out, fake_runner)  # what the stopped run had sent
    for task in late:  # the orphaned worker, no client, no lock
        run_case_on_dask(task, {}, "0123abcd")
    assert late[0].staged_path("0123abcd").is_file()
    assert not any(t.nc_path.exists() or t.error_path.exists() for t in late)
    todo, done, kept = cases_to_run(plan, out, retry_failed=False)
    assert [c.id for c in todo] == [t.id for t in late] and (done, kept) == (1, 0)
    log.write_text("")
    again = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert again.attrs["cases_run"] == 2 and again.attrs["cases_reused"] == 1
    assert sorted(map(float, log.read_text().split())) == [FAIL_SIMULATION, 2.0]
    assert again["status"].values.tolist() == ["done", "failed", "done"]
    assert not list(out.glob("*.tmp"))


def test_the_sweep_cancels_its_futures_and_keeps_finished_ones_when_its_client_stops(
        tmp_path):
    """A client that is no longer running (here: closing, its scheduler lost):
    the sweep stops in one line, cancels what is outstanding (a reconnecting
    or closing client still sends it) and keeps the case whose worker wrote
    its result before the stop, though its future never said so."""
    from flexfin.sweep import SchedulerError, _tasks
    from flexfin.sweep.executors import _run_dask, run_case_on_dask
    from flexfin.sweep.progress import Progress

    class Future:
        def __init__(self, key):
            self.key, self.status = key, "pending"

        def done(self):
            return False

    class Client:
        status = "closing"

        def __init__(self):
            self.cancelled = []

        def run(self, fn):
            raise OSError("no scheduler")

        def submit(self, fn, task, plan, stage, key, pure):
            if task.id == first:  # a worker that wrote its file before the stop
                run_case_on_dask(task, plan, stage)
            return Future(key)

        def cancel(self, futures):
            self.cancelled.extend(f.key for f in futures)

    out = tmp_path / "out"
    out.mkdir()
    plan = plan_sweep(freq_sweep([2.0, 3.0, 4.0]))
    tasks = _tasks(plan, plan.cases, out, fake_runner)
    first = tasks[0].id
    client, bar = Client(), Progress(3, 0, False, desc="t")
    with pytest.raises(SchedulerError, match=r"lost the Dask scheduler \(closing\); 2 cases"):
        _run_dask(client, tasks, bar)
    assert sorted(k.rsplit("-", 1)[0] for k in client.cancelled) == \
        sorted(f"flexfin-{t.id}" for t in tasks[1:])
    assert tasks[0].nc_path.is_file() and not list(out.glob("*.tmp"))
    assert not tasks[1].nc_path.exists() and not tasks[2].nc_path.exists()


class _Worker:
    address = "tcp://127.0.0.1:1"


def tomlish_tiny_case() -> str:
    return "[foil]\npanels = 40\n[motion]\npitch_amplitude_deg = 5.0\n"


# --------------------------------------------------------------------------
# One case, one label; the stored case checked on resume
# --------------------------------------------------------------------------

@pytest.mark.parametrize("values", [["NACA0012", "naca0012"], ["naca0012", " naca0012"],
                                    ["teardrop", "Teardrop"], ["naca0012", "NACA 0012"]])
@pytest.mark.parametrize("labelled", [False, True])
def test_two_spellings_of_one_section_are_one_value_refused(values, labelled):
    axis = {"key": "foil.section", "values": values}
    if labelled:
        axis["labels"] = ["a", "b"]
    with pytest.raises(SweepError) as err:
        plan_sweep({"base": {"foil": {"panels": 40}}, "axis": [axis]})
    text = str(err.value)
    assert "\n" not in text and 'axis[0] ("foil.section")' in text
    assert "appears twice on the axis (points 0 and 1" in text


def test_section_coordinates_are_the_names_the_cases_hold():
    plan = plan_sweep({"base": {"foil": {"panels": 40}},
                       "axis": [{"key": "foil.section", "values": ["NACA0012", " Teardrop"]}]})
    assert [c.values["foil_section"] for c in plan.cases] == ["naca0012", "teardrop"]
    assert [c.case().foil.section for c in plan.cases] == ["naca0012", "teardrop"]
    assert len({c.id for c in plan.cases}) == 2


def test_two_grid_points_that_give_one_case_are_refused():
    """Hinge tables that differ only by a default the case fills in: one
    case, two labels."""
    same = [[{"position": 0.5, "pi_k": 0.3}], [{"position": 0.5, "pi_k": 0.3, "damping": 0.0}]]
    with pytest.raises(SweepError) as err:
        plan_sweep({"base": {"foil": {"panels": 40}},
                    "axis": [{"key": "hinge", "values": same, "labels": ["a", "b"]}]})
    text = str(err.value)
    assert "\n" not in text and 'axis "hinge" = "a" and "b" give one and the same case' in text


def test_an_empty_hinge_list_on_a_beam_base_is_refused_not_run_as_the_beam():
    """hinge = [] labelled "rigid" on a [beam] base was the beam's case."""
    base = {"foil": {"panels": 60}, "beam": {"start": 0.2, "hinges": 3, "S": 0.5}}
    with pytest.raises(SweepError) as err:
        plan_sweep({"base": base, "axis": [{"key": "hinge", "labels": ["rigid", "one"],
                                            "values": [[], [{"position": 0.6, "pi_k": 0.4}]]}]})
    text = str(err.value)
    assert "\n" not in text and 'axis "hinge" gives an invalid case 1 of 2 (hinge = "rigid")' \
        in text and "the case has a [beam]" in text
    plan = plan_sweep({"base": {"foil": {"panels": 60}},  # without a beam: what the label says
                       "axis": [{"key": "hinge", "labels": ["rigid", "one"],
                                 "values": [[], [{"position": 0.6, "pi_k": 0.4}]]}]})
    assert [len(c.case().hinges) for c in plan.cases] == [0, 1]


def test_a_resume_reruns_a_case_whose_file_holds_another_case(tmp_path, monkeypatch):
    """A case file copied over another: its stored case id is not its name."""
    import shutil

    log = tmp_path / "calls.log"
    monkeypatch.setenv("FLEXFIN_FAKE_LOG", str(log))
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0])
    first = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert first["Ct"].values.tolist() == [1.0, 2.0]
    files = first["file"].values.tolist()
    shutil.copyfile(out / files[0], out / files[1])
    log.write_text("")
    again = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert again.attrs["cases_run"] == 1 and again.attrs["cases_reused"] == 1
    assert log.read_text().split() == ["2.0"]
    assert again["Ct"].values.tolist() == [1.0, 2.0]
