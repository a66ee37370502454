"""Dask: every way a cluster can fail is one clear line, before the work or with the points done kept.

Bad addresses, an unanswering port, a scheduler without workers, a worker
killed mid-run (then ``--resume`` to the table of an uninterrupted run), a
task that keeps killing its workers and a scheduler killed mid-run, against
real ``dask.distributed`` clusters. ``GEARSYM_DASK_TIMEOUT`` keeps each wait
to a few seconds.
"""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gearsym.cli.main import main
from gearsym.engine.executor import Executor
from gearsym.errors import SchedulerError, SettingsError, WorkerError
from gearsym.io.partial import partial_path

distributed = pytest.importorskip("dask.distributed")
import dask  # noqa: E402 - after the check that the extra is there

ROOT = Path(__file__).parents[2]
MAP = ["map", "neither_shaft", "--x", "omega", "0.8", "2.4", "4", "--y", "zeta", "0.05", "0.15", "3",
       "--transient", "1500", "--record", "30", "--max-period", "8", "--full-transient"]   # long enough to kill
TINY = ["map", "neither_shaft", "--x", "omega", "0.8", "2.4", "2", "--y", "zeta", "0.05", "0.05", "1",
        "--transient", "20", "--record", "10", "--max-period", "2"]
TIMEOUT = "3"


def gearsym(*args, timeout=120, **env):
    """The command in its own process; its exit code and standard error."""
    done = subprocess.run([sys.executable, "-m", "gearsym.cli.main", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=os.environ | {"GEARSYM_DASK_TIMEOUT": TIMEOUT} | env)
    return done.returncode, done.stderr


def one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and "__del__" not in err, err
    return lines[-1]


def rows(path: Path) -> int:
    try:
        return max(0, len(path.read_bytes().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def wait_for(condition, seconds: float, what: str) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, f"gave up waiting for {what}"
        time.sleep(0.05)


# --- before any work -------------------------------------------------------------------------------

HOST_PORT = "must be tcp://HOST:PORT: a host name or address and a port in [1, 65535]"
TCP_ONLY = "must be tcp://HOST:PORT (gearsym reaches Dask schedulers over tcp), not"


@pytest.mark.parametrize("address, says", [
    ("foo", HOST_PORT), ("tcp://", HOST_PORT), ("tcp://127.0.0.1:0", HOST_PORT), ("tcp://[::1", HOST_PORT),
    ("tcp://host name:1", HOST_PORT), ("http://127.0.0.1:8786", f"{TCP_ONLY} http://"),
    ("inproc://", f"{TCP_ONLY} inproc://"), ("ucx://127.0.0.1:1", f"{TCP_ONLY} ucx://"),
])
def test_a_bad_address_is_one_line_before_the_model_loads(address, says):
    code, err = gearsym(*TINY, "--scheduler", address, timeout=60)
    assert code == 2
    assert one_line(err) == f"gearsym: error: --scheduler '{address}' {says}"
    assert "computing" not in err
    with pytest.raises(SettingsError, match="scheduler '"):
        Executor(scheduler=address)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_refused_connection_is_one_line():
    port = free_port()
    code, err = gearsym(*TINY, "--scheduler", f"tcp://127.0.0.1:{port}", timeout=60)
    assert code == 2 and "computing" not in err
    assert one_line(err) == f"gearsym: error: cannot reach the Dask scheduler at tcp://127.0.0.1:{port} " \
                            "(Connection refused)"


def test_a_port_that_never_answers_is_one_line_within_the_timeout():
    with socket.socket() as server:   # accepts the connection, never says a word
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        code, err = gearsym(*TINY, "--scheduler", f"127.0.0.1:{port}", timeout=60, GEARSYM_DASK_TIMEOUT="1")
    assert code == 2 and "computing" not in err
    assert one_line(err) == f"gearsym: error: cannot reach the Dask scheduler at 127.0.0.1:{port}: no Dask " \
                            "scheduler answered within 1 s (TimeoutError; GEARSYM_DASK_TIMEOUT)"


def test_a_bad_timeout_setting_is_one_line(monkeypatch):
    code, err = gearsym(*TINY, "--scheduler", "tcp://127.0.0.1:1", timeout=60, GEARSYM_DASK_TIMEOUT="soon")
    assert code == 2
    assert one_line(err) == "gearsym: error: GEARSYM_DASK_TIMEOUT must be a positive number of seconds up to " \
                            "86400, not 'soon'"
    for bad in (-1, 0, float("nan"), float("inf"), 1e300, True):
        with pytest.raises(SettingsError, match=r"timeout must be a positive number of seconds up to 86400, not "):
            Executor(scheduler="tcp://127.0.0.1:1", timeout=bad)


# --- a real cluster --------------------------------------------------------------------------------

def cluster(**kwargs):
    return distributed.LocalCluster(threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0",
                                    worker_dashboard_address=":0", **kwargs)


@pytest.fixture(scope="module")
def empty():
    """A scheduler with no worker of its own: tests start worker processes (no nanny) and kill them."""
    with cluster(n_workers=0) as c:
        yield c


@pytest.fixture(scope="module")
def nannied():
    """One worker under a nanny, which restarts it when it dies; a chunk that kills its worker twice is
    given up (allowed-failures 1)."""
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        with cluster(n_workers=1) as c:
            yield c


def worker_of(address: str) -> subprocess.Popen:
    """A Dask worker process without a nanny (once killed, it stays dead), joined to ``address``."""
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny",
                               "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        with distributed.Client(address, timeout=60, set_as_default=False) as client:
            client.wait_for_workers(1, timeout=120)
    except BaseException:
        worker.kill()
        worker.wait()
        raise
    return worker


def test_a_scheduler_without_workers_is_one_line_before_the_work(empty):
    code, err = gearsym(*TINY, "--scheduler", empty.scheduler_address)
    assert code == 4 and "computing" not in err
    assert one_line(err) == f"gearsym: error: the Dask scheduler at {empty.scheduler_address} has no worker " \
                            f"(waited {TIMEOUT} s; GEARSYM_DASK_TIMEOUT)"


def test_a_killed_worker_keeps_the_points_done_and_resume_completes_the_table(empty, tmp_path, capsys):
    reference = tmp_path / "reference.csv"
    assert main([*MAP, "--out", str(reference)]) == 0
    address = empty.scheduler_address
    out = tmp_path / "plane.csv"
    worker = worker_of(address)
    try:
        run = subprocess.Popen([sys.executable, "-m", "gearsym.cli.main", *MAP, "--scheduler", address,
                                "--out", str(out)], cwd=ROOT, stderr=subprocess.PIPE, text=True,
                               env=os.environ | {"GEARSYM_DASK_TIMEOUT": TIMEOUT})
        try:
            wait_for(lambda: rows(partial_path(out)) >= 2 or run.poll() is not None, 120, "two rows")
            worker.kill()   # SIGKILL: no goodbye to the scheduler
            err = run.communicate(timeout=120)[1]
        finally:
            if run.poll() is None:
                run.kill()
                run.wait()
    finally:
        worker.kill()
        worker.wait()
    kept = rows(partial_path(out))
    assert run.returncode == 4, err
    assert one_line(err) == f"gearsym: error: the Dask cluster at {address} has had no worker " \
                            f"for {TIMEOUT} s (GEARSYM_DASK_TIMEOUT); {kept} of 12 points kept in " \
                            f"{partial_path(out)}; continue with the same command and --resume"
    assert 2 <= kept < 12 and not out.exists()
    worker = worker_of(address)   # a new worker, and the same command with --resume
    try:
        capsys.readouterr()
        assert main([*MAP, "--scheduler", address, "--out", str(out), "--resume"]) == 0
    finally:
        worker.kill()
        worker.wait()
    assert f"{kept} of 12 points already done" in capsys.readouterr().err
    assert out.read_bytes() == reference.read_bytes()


def square_but_die_once(folder, k):
    """k*k; but the first time point 2 is met, its worker dies (os._exit), as in a crash."""
    marker = Path(folder, "died")
    if k == 2 and not marker.exists():
        marker.touch()
        os._exit(1)
    return k * k


def always_die_on_two(k):
    if k == 2:
        os._exit(1)
    return k


def test_a_worker_lost_once_is_replaced_and_the_run_completes(nannied, tmp_path):
    executor = Executor(scheduler=nannied.scheduler_address, chunk=1, timeout=60)
    assert list(executor.map(square_but_die_once, range(5), shared=str(tmp_path))) == [0, 1, 4, 9, 16]
    assert (tmp_path / "died").exists()   # it did die


def test_a_point_that_kills_its_workers_is_one_clear_error(nannied):
    executor = Executor(scheduler=nannied.scheduler_address, chunk=1, timeout=60)
    # item 3 kills its worker; item 4, run beside it on that worker under load, can be the one given up on
    with pytest.raises(WorkerError, match=r"^Dask workers died computing item [34] of 4 \(or a point run beside it "
                                          r"on the same worker\); the scheduler gave up on it \(KilledWorker\)$"):
        list(executor.map(always_die_on_two, range(4)))


@pytest.mark.slow
def test_a_scheduler_killed_mid_run_keeps_the_points_done(tmp_path):
    info = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(info)], **quiet)
    worker = None
    out = tmp_path / "plane.csv"
    try:
        wait_for(info.exists, 60, "the scheduler")
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                   str(info), "--no-nanny", "--nthreads", "1", "--no-dashboard"], **quiet)
        import json

        wait_for(lambda: info.read_text().strip() and json.loads(info.read_text()).get("address"), 60, "its address")
        address = json.loads(info.read_text())["address"]
        run = subprocess.Popen([sys.executable, "-m", "gearsym.cli.main", *MAP, "--scheduler", address,
                                "--out", str(out)], cwd=ROOT, stderr=subprocess.PIPE, text=True,
                               env=os.environ | {"GEARSYM_DASK_TIMEOUT": TIMEOUT})
        try:
            wait_for(lambda: rows(partial_path(out)) >= 2 or run.poll() is not None, 120, "two rows")
            scheduler.send_signal(signal.SIGKILL)
            err = run.communicate(timeout=120)[1]
        finally:
            if run.poll() is None:
                run.kill()
                run.wait()
    finally:
        for proc in (scheduler, worker):
            if proc is not None:
                proc.kill()
                proc.wait()
    kept = rows(partial_path(out))
    assert run.returncode == 4, err
    line = one_line(err)
    assert line.startswith(f"gearsym: error: lost the connection to the Dask scheduler at {address} (")
    assert line.endswith(f"); {kept} of 12 points kept in {partial_path(out)}; continue with the same command and "
                         "--resume")
    assert 2 <= kept < 12


def test_the_dask_extra_error_class_is_a_settings_error():
    assert issubclass(SchedulerError, SettingsError) and WorkerError.exit_code == 4
