"""Local worker processes: they die with their parent, stream each point back, and a crash is one clear line.

The process table is read from /proc (no psutil): the workers' pids and start
times are recorded before the parent is killed, and each must be gone (or a
zombie, which has exited) within 5 s.
"""

import csv
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from gearsym.cli.main import main
from gearsym.engine import executor as ex
from gearsym.engine.executor import Executor
from gearsym.errors import WorkerError
from gearsym.io.partial import partial_path

ROOT = Path(__file__).parents[2]
SLOW_MAP = ["map", "neither_shaft", "--x", "omega", "0.8", "2.4", "10", "--y", "zeta", "0.05", "0.15", "6",
            "--transient", "1500", "--record", "30", "--max-period", "8"]
SMALL_MAP = ["map", "neither_shaft", "--x", "omega", "0.8", "2.4", "3", "--y", "zeta", "0.05", "0.15", "3",
             "--transient", "200", "--record", "20", "--max-period", "4"]


# --- the process table -----------------------------------------------------------------------------

def stat(pid: int) -> dict | None:
    """Fields of /proc/PID/stat (None once the process is gone)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    rest = text[text.rindex(")") + 2:].split()   # after "pid (comm)"; rest[i] is field i + 3
    return {"state": rest[0], "ppid": int(rest[1]), "cpu": int(rest[11]) + int(rest[12]), "start": int(rest[19])}


def children(pid: int) -> dict[int, dict]:
    found = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            info = stat(int(entry.name))
            if info is not None and info["ppid"] == pid:
                found[int(entry.name)] = info
    return found


def running(pid: int, start: int) -> bool:
    """The process recorded as (pid, start) still runs (not gone, not a zombie, not a new process on that pid)."""
    info = stat(pid)
    return info is not None and info["start"] == start and info["state"] not in ("Z", "X")


def wait_for(condition, seconds: float, what: str):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"gave up after {seconds} s waiting for {what}")


def kill_and_watch(proc: subprocess.Popen, ready, what: str) -> list[int]:
    """Wait for ``ready(workers)``, SIGKILL the parent, and return the workers still running 5 s later."""
    workers: dict[int, dict] = {}
    try:
        def recorded():
            workers.clear()
            workers.update(children(proc.pid))
            assert proc.poll() is None, f"the command ended early ({proc.returncode})"
            return ready(workers)

        wait_for(recorded, 240, what)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(running(p, w["start"]) for p, w in workers.items()):
            time.sleep(0.05)
        return [p for p, w in workers.items() if running(p, w["start"])]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid, info in workers.items():   # never leave one behind, whatever the verdict
            if running(pid, info["start"]):
                os.kill(pid, signal.SIGKILL)


def rows(path: Path) -> int:
    try:
        return max(0, len(path.read_bytes().splitlines()) - 1)
    except FileNotFoundError:
        return 0


# --- dying with the parent -------------------------------------------------------------------------

def test_map_workers_exit_when_the_parent_is_killed(tmp_path):
    out = tmp_path / "plane.csv"
    proc = subprocess.Popen([sys.executable, "-m", "gearsym.cli.main", *SLOW_MAP, "--workers", "2",
                             "--out", str(out)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    left = kill_and_watch(proc, lambda workers: len(workers) >= 2 and rows(partial_path(out)) >= 2,
                          "two workers and two rows in the partial table")
    assert left == []
    assert 2 <= rows(partial_path(out)) < 60


def test_fixed_start_workers_exit_when_the_parent_is_killed():
    proc = subprocess.Popen([sys.executable, "-m", "gearsym.cli.main", "bifurcation", "neither_shaft",
                             "--range", "0.8", "2.4", "--step", "0.01", "--fixed-start", "--workers", "2",
                             "--transient", "1500", "--quiet"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # ready: two workers that have used CPU time (they compute)
    left = kill_and_watch(proc, lambda workers: len(workers) >= 2 and all(w["cpu"] >= 5 for w in workers.values()),
                          "two computing workers")
    assert left == []


COURIER_ONLY = """
import multiprocessing, sys, time
from pathlib import Path
from gearsym.engine.executor import Executor, local

def nap(folder, k):
    Path(folder, f"started-{k}").touch()
    time.sleep(120)
    return k

if __name__ == "__main__":
    multiprocessing.set_start_method(sys.argv[2])
    local._kernel_kills_orphan = lambda: None   # no PR_SET_PDEATHSIG (in forked workers): the courier alone
    list(Executor(workers=2, chunk=1).map(nap, range(4), shared=sys.argv[1]))
"""


@pytest.mark.parametrize("method", ["fork", "forkserver"])
def test_the_worker_thread_alone_ends_orphaned_workers(tmp_path, method):
    """Forked workers see their parent change; a fork server's workers see their pipe hang up."""
    script = tmp_path / "naps.py"
    script.write_text(COURIER_ONLY)
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path), method], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def sleeping(workers):   # with a fork server the workers are its children: take the grandchildren too
        for pid in list(workers):
            workers.update(children(pid))
        return len(list(tmp_path.glob("started-*"))) >= 2

    left = kill_and_watch(proc, sleeping, "two sleeping tasks")
    assert left == []


# --- points stream back one by one -----------------------------------------------------------------

def held_until_released(folder, k):
    """Point 0 at once; the others wait for the file 'go' (at most 30 s, then say so)."""
    if k == 0:
        return "done"
    deadline = time.monotonic() + 30
    while not Path(folder, "go").exists():
        if time.monotonic() > deadline:
            return "waited in vain"
        time.sleep(0.01)
    return "done"


@pytest.mark.parametrize("ordered", [True, False], ids=["map", "map_unordered"])
def test_a_finished_point_comes_back_while_the_others_run(tmp_path, ordered):
    executor = Executor(workers=2)
    if ordered:
        results = executor.map(held_until_released, range(64), shared=str(tmp_path))
        first = next(results)
    else:
        results = executor.map_unordered(held_until_released, range(64), shared=str(tmp_path))
        first = next(results)[1]
    (tmp_path / "go").touch()   # only now may the other points finish
    rest = [r if ordered else r[1] for r in results]
    assert first == "done" and rest == ["done"] * 63   # none of the 63 had finished (or given up) before point 0 came


def test_chunks_are_one_point_until_timed_then_bounded():
    sizer = ex._Sizer(None)
    assert sizer.size(1000, 2) == 1
    sizer.observe(0.5)                       # slow points: one at a time
    assert sizer.size(1000, 2) == 1
    fast = ex._Sizer(None)
    for _ in range(10):
        fast.observe(1e-3)                   # 0.1 s of work is 100 points: capped
    assert fast.size(1000, 2) == ex.MAX_CHUNK
    assert fast.size(10, 4) == 3             # never more than an even share of what is left
    middling = ex._Sizer(None)
    middling.observe(0.02)
    assert middling.size(1000, 2) == int(ex.CHUNK_SECONDS / 0.02)
    assert ex._Sizer(7).size(1000, 2) == 7   # a chunk that was asked for


# --- a worker that dies ----------------------------------------------------------------------------

def crashes_on_three(k):
    if k == 3:
        os.kill(os.getpid(), signal.SIGSEGV)
    return k


def exits_on_three(k):
    if k == 3:
        os._exit(7)
    return k


@pytest.fixture
def no_fault_dump():
    """pytest's faulthandler would print the crashed worker's stack; the user's gearsym has none."""
    import faulthandler

    enabled = faulthandler.is_enabled()
    faulthandler.disable()
    yield
    if enabled:
        faulthandler.enable()


@pytest.mark.parametrize("task, how", [(crashes_on_three, "was killed by signal SIGSEGV"),
                                       (exits_on_three, "exited with code 7")])
def test_a_dead_worker_is_one_clear_error_naming_its_point(task, how, no_fault_dump):
    got = []
    with pytest.raises(WorkerError, match=rf"a worker process \(pid \d+\) {how} while computing item 4 of 8$"):
        for k in Executor(workers=2, chunk=1).map(task, range(8)):
            got.append(k)
    assert got == list(range(len(got))) and len(got) <= 3
    with pytest.raises(WorkerError, match=rf"{how} while computing k = 3$"):
        list(Executor(workers=2).map(task, range(8), describe=lambda k: f"k = {k}"))


CRASHING_MAP = """
import multiprocessing, os, signal, sys
import gearsym.analysis.plane as plane

real, real_lanes = plane.evaluate, plane.evaluate_lanes

def last(system):   # the last point of the grid
    return system.params["omega"] == 2.4 and system.params["zeta"] == 0.15

def evaluate(system, settings, settings_of_plane):
    if last(system):
        os.kill(os.getpid(), signal.SIGSEGV)
    return real(system, settings, settings_of_plane)

def evaluate_lanes(systems, settings, settings_of_plane):   # the C backend's blocks of points, in lanes
    if any(last(s) for s in systems):
        os.kill(os.getpid(), signal.SIGSEGV)
    return real_lanes(systems, settings, settings_of_plane)

if __name__ == "__main__":
    multiprocessing.set_start_method("fork")   # the workers inherit the patched module
    plane.evaluate, plane.evaluate_lanes = evaluate, evaluate_lanes
    from gearsym.cli.main import main
    sys.exit(main(sys.argv[1:]))
"""


def test_a_map_whose_worker_crashes_keeps_its_points_and_resumes(tmp_path, capsys):
    reference = tmp_path / "reference.csv"
    assert main([*SMALL_MAP, "--out", str(reference)]) == 0
    script = tmp_path / "crashing.py"
    script.write_text(textwrap.dedent(CRASHING_MAP))
    out = tmp_path / "plane.csv"
    done = subprocess.run([sys.executable, str(script), *SMALL_MAP, "--workers", "2", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert done.returncode == 4, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("gearsym:")]
    kept = rows(partial_path(out))
    assert len(errors) == 1 and "Traceback" not in done.stderr
    assert errors[0].startswith("gearsym: error: a worker process (pid ")
    assert errors[0].endswith(f"was killed by signal SIGSEGV while computing point 8 (omega = 2.4, zeta = 0.15); "
                              f"{kept} of 9 points kept in {partial_path(out)}; continue with the same command "
                              "and --resume")
    with open(partial_path(out), newline="") as fh:
        assert "8" not in [row["index"] for row in csv.DictReader(fh)]
    capsys.readouterr()
    assert main([*SMALL_MAP, "--workers", "2", "--out", str(out), "--resume"]) == 0
    assert f"{kept} of 9 points already done" in capsys.readouterr().err
    assert out.read_bytes() == reference.read_bytes()


CRASHING_SWEEP = """
import multiprocessing, os, signal, sys
import gearsym.analysis.lanes as lanes
import gearsym.analysis.sweep as sweep

real = sweep.point_of_samples

def point_of_samples(system, samples, **kwargs):   # one point at a time, and in lanes
    if abs(system.params["omega"] - 2.4) < 1e-9:   # the last point: a task of its own (blocks of 8, 8, 1)
        os.kill(os.getpid(), signal.SIGSEGV)
    return real(system, samples, **kwargs)

if __name__ == "__main__":
    multiprocessing.set_start_method("fork")   # the workers inherit the patched modules
    sweep.point_of_samples = lanes.point_of_samples = point_of_samples
    from gearsym.cli.main import main
    sys.exit(main(sys.argv[1:]))
"""

SWEEP = ["bifurcation", "neither_shaft", "--range", "0.8", "2.4", "--step", "0.1", "--fixed-start",
         "--transient", "100", "--record", "8", "--max-period", "4", "--lyapunov-periods", "0", "--settle", "0",
         "--quiet"]


def sweep_rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_a_fixed_start_diagram_whose_worker_crashes_saves_the_points_done(tmp_path, capsys):
    import json

    reference = tmp_path / "reference.csv"
    assert main([*SWEEP, "--out", str(reference)]) == 0
    script = tmp_path / "crashing.py"
    script.write_text(CRASHING_SWEEP)
    out = tmp_path / "sweep.csv"
    done = subprocess.run([sys.executable, str(script), *SWEEP, "--workers", "2", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert done.returncode == 4, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("gearsym:")]
    assert len(errors) == 1 and "Traceback" not in done.stderr
    got = sweep_rows(out)
    values = sorted({float(r["omega"]) for r in got})
    others = {v for v in (float(r["omega"]) for r in sweep_rows(reference)) if abs(v - 2.4) > 1e-9}
    assert len(values) >= 8 and set(values) <= others   # a task done before the crash, not the one it crashed on
    assert errors[0].startswith("gearsym: error: a worker process (pid ")
    assert errors[0].endswith(f"was killed by signal SIGSEGV while computing omega = 2.4; {len(values)} points "
                              f"done, saved to {out}, {out.with_suffix('.json')}")
    assert json.loads(out.with_suffix(".json").read_text())["complete"] is False
    assert got == [r for r in sweep_rows(reference) if float(r["omega"]) in values]   # the same numbers


def test_a_pool_started_from_a_thread_that_ends_keeps_its_workers(tmp_path):
    """The kernel's parent-death signal follows the starting thread, so it is not asked for there: the workers
    of a pool started (and first read) in a thread that then ends must live on and finish every point."""
    import threading

    results = Executor(workers=2).map(held_until_released, range(8), shared=str(tmp_path))
    first = []
    starter = threading.Thread(target=lambda: first.append(next(results)))
    starter.start()
    starter.join(timeout=60)
    assert first == ["done"] and not starter.is_alive()
    time.sleep(0.3)                         # a worker killed with its starting thread would be gone by now
    (tmp_path / "go").touch()
    assert list(results) == ["done"] * 7
