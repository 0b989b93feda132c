"""`--scheduler`: sweeps and runs on a real Dask cluster (a `dask scheduler` and `dask worker`
processes on loopback, stopped by PID): the records equal a local sweep's, a worker killed in
the middle of a run and a scheduler killed in the middle of a sweep lose and double nothing,
and a worker that cannot see the output directory is refused."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pega.cli import main as pega_main
from pega.deploy.cluster import HOLD_ENV

from .conftest import records

BIN = Path(sys.executable).parent
FAST = str(Path(__file__).with_name("cluster-fast.toml"))  # a short evaluation and seek
SWEEP = ["sweep", "--config", FAST, "--sizes", "1,2", "--method", "pega,random", "--runs", "2", "--generations", "2",
         "--transport", "inproc", "--quiet"]
RUN = ["run", "--config", FAST, "--robots", "2", "--runs", "3", "--generations", "3", "--seed", "4",
       "--transport", "inproc", "--quiet"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(pred, timeout=60.0, what="") -> None:
    """Poll ``pred`` (a file appearing, a process exiting) until it holds; fail after ``timeout``."""
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"gave up waiting for {what}"
        time.sleep(0.05)


class Cluster:
    """A scheduler and workers on loopback; every process goes to the test's reaper."""

    def __init__(self, tmp: Path, reaper: list[int]):
        self.tmp, self.reaper = tmp, reaper
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.workers: list[subprocess.Popen] = []
        self.scheduler = None

    def _start(self, args: list[str], log: str, env: dict | None = None, prefix=()) -> subprocess.Popen:
        with open(self.tmp / log, "ab") as f:
            p = subprocess.Popen([*prefix, str(BIN / "dask"), *args], stdout=f, stderr=f, stdin=subprocess.DEVNULL,
                                 env={**os.environ, **(env or {})}, cwd=self.tmp)
        self.reaper.append(p.pid)
        return p

    def start_scheduler(self) -> None:
        self.scheduler = self._start(["scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                      "--no-dashboard"], "scheduler.log")

    def start_workers(self, n: int, env: dict | None = None, prefix=()) -> list[subprocess.Popen]:
        new = [self._start(["worker", self.address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                            "--no-dashboard", "--local-directory", str(self.tmp / "dask-scratch")],
                           f"worker-{len(self.workers) + k}.log", env, prefix) for k in range(n)]
        self.workers += new
        self.wait_workers(len(new))
        return new

    def wait_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout="60s", set_as_default=False) as client:
            client.wait_for_workers(n, timeout=60)

    @staticmethod
    def kill(p: subprocess.Popen) -> None:
        p.send_signal(signal.SIGKILL)
        p.wait()

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p is not None and p.poll() is None:
                self.kill(p)
        self.workers = []


@pytest.fixture
def cluster(tmp_path, reaper):
    c = Cluster(tmp_path, reaper)
    c.start_scheduler()
    yield c
    c.stop()


def pega(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "pega.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def jsonl_files(root: Path) -> dict[str, list[dict]]:
    """Every generations.jsonl under ``root`` (merged and per run), without pids."""
    return {str(p.relative_to(root)): records(p) for p in sorted(root.rglob("generations.jsonl"))}


def finished(root: Path) -> dict[str, tuple[int, int]]:
    """(inode of the run directory, mtime of its summary) of every finished run under ``root``."""
    return {str(p.parent.relative_to(root)): (p.parent.stat().st_ino, p.stat().st_mtime_ns)
            for p in root.glob("*/n*/runs/[0-9]*/summary.json")}


def started(root: Path) -> dict[str, int]:
    """How many attempts each run of the sweep in ``root`` had (the cells' logs/cluster.log)."""
    count: dict[str, int] = {}
    for log in root.glob("*/n*/logs/cluster.log"):
        for line in log.read_text().splitlines():
            run, what = line.split(" run ")[1].split(": ")
            if what.startswith("start"):
                key = str(log.parent.parent.relative_to(root) / "runs" / f"{int(run):03d}")
                count[key] = count.get(key, 0) + 1
    return count


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The reference: SWEEP and RUN run here, without a cluster."""
    root = tmp_path_factory.mktemp("local")
    assert pega_main([*SWEEP, "--jobs", "1", "--out", str(root / "sweep")]) == 0
    assert pega_main([*RUN, "--out", str(root / "run")]) == 0
    return {"sweep": jsonl_files(root / "sweep"), "run": records(root / "run" / "generations.jsonl")}


def test_bad_scheduler_address_is_one_line_and_exit_2(tmp_path):
    res = pega(*SWEEP, "--out", str(tmp_path / "s"), "--scheduler", f"tcp://127.0.0.1:{free_port()}")
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "cannot reach the Dask scheduler" in res.stderr, res.stderr
    assert not (tmp_path / "s").exists(), "nothing is written without a scheduler"
    res = pega(*RUN, "--out", str(tmp_path / "r"), "--scheduler", "127.0.0.1:8786")
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "tcp://HOST:PORT" in res.stderr


def test_records_on_the_cluster_equal_local_ones(cluster, tmp_path, local):
    private = tmp_path / "private"
    private.mkdir()
    if shutil.which("unshare") and subprocess.run(["unshare", "-m", "true"]).returncode == 0:
        # a worker whose view of `private` is an empty tmpfs of its own: it must refuse the work
        lonely = cluster.start_workers(1, prefix=["unshare", "-m", "sh", "-c",
                                                  f"mount -t tmpfs tmpfs {private} && exec \"$0\" \"$@\""])
        res = pega(*SWEEP, "--out", str(private / "s"), "--scheduler", cluster.address)
        assert res.returncode == 2, res.stderr
        assert res.stderr.count("\n") == 1 and f"cannot see the output directory {private / 's'}" in res.stderr
        cluster.kill(lonely[0])
        cluster.workers.remove(lonely[0])
    cluster.start_workers(2)
    res = pega(*SWEEP, "--out", str(tmp_path / "sweep"), "--scheduler", cluster.address)
    assert res.returncode == 0, res.stderr
    assert jsonl_files(tmp_path / "sweep") == local["sweep"]
    res = pega(*RUN, "--out", str(tmp_path / "run"), "--scheduler", cluster.address)
    assert res.returncode == 0, res.stderr
    assert records(tmp_path / "run" / "generations.jsonl") == local["run"]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["scheduler"] == cluster.address and summary["failed_runs"] == []


def held_pid(hold: Path) -> int:
    wait_until(lambda: (hold / "held").exists(), what="a task to signal it started")
    return int((hold / "held").read_text())


def test_a_worker_killed_mid_run_loses_and_doubles_nothing(cluster, tmp_path, local):
    hold = tmp_path / "hold"
    hold.mkdir()
    cluster.start_workers(2, env={HOLD_ENV: str(hold)})
    out = tmp_path / "sweep"
    client = subprocess.Popen([sys.executable, "-m", "pega.cli", *SWEEP, "--out", str(out),
                               "--scheduler", cluster.address], stderr=subprocess.PIPE, text=True)
    try:
        pid = held_pid(hold)  # that worker is in the middle of a run: one record written, staged
        [staged] = [log.parent.parent / "runs" / line.rpartition(" ")[2]
                    for log in out.glob("*/n*/logs/cluster.log") for line in log.read_text().splitlines()
                    if f" pid {pid} " in line and ": start in " in line]
        assert (staged / "generations.jsonl").read_text().count("\n") >= 1
        [victim] = [w for w in cluster.workers if w.pid == pid]
        cluster.kill(victim)
        _, err = client.communicate(timeout=120)
    finally:
        if client.poll() is None:
            client.kill()
    assert client.returncode == 0, err
    assert jsonl_files(out) == local["sweep"], "a run's records were lost, doubled or half-written"
    assert sorted(started(out).values()) == [1] * 7 + [2], "the lost run was done again, once, the rest once"
    assert not list(out.rglob("*.tmp")), "the lost attempt's staging directory is left"


def test_a_scheduler_killed_mid_sweep_reruns_only_unfinished_runs(cluster, tmp_path, local):
    hold = tmp_path / "hold"
    hold.mkdir()
    cluster.start_workers(2, env={HOLD_ENV: str(hold)})
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "pega.cli", *SWEEP, "--out", str(out), "--scheduler", cluster.address]
    client = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        held_pid(hold)  # one worker holds its run; the other goes on with the rest
        wait_until(lambda: finished(out), what="a finished run")
        cluster.kill(cluster.scheduler)
        _, err = client.communicate(timeout=120)
    finally:
        if client.poll() is None:
            client.kill()
    assert client.returncode == 1, err
    assert err.strip().splitlines()[-1].startswith("pega sweep: error: lost the Dask scheduler"), err
    assert "Traceback" not in err, err
    cluster.stop()  # the held worker too: nothing writes any more
    before, attempts = finished(out), started(out)
    assert 0 < len(before) < 8, before
    cluster.start_scheduler()  # the same address: the same command
    cluster.start_workers(2)
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    after, again = finished(out), started(out)
    assert len(after) == 8
    assert {k: after[k] for k in before} == before, "finished runs were replaced"
    assert {k: again[k] for k in before} == {k: attempts[k] for k in before}, "finished runs were done again"
    assert all(again[k] == attempts.get(k, 0) + 1 for k in after if k not in before), again
    assert jsonl_files(out) == local["sweep"]
