"""Robot processes forked by the fork server (services/robot_forks.py) instead of started as new
interpreters: the launcher's side.

``ForkServer`` starts the server with ``subprocess`` and asks it for robots; each robot is a
``ForkedProcess`` with the part of ``subprocess.Popen`` the launcher uses (pid, poll, wait,
send_signal, terminate, kill, returncode). Signals go through the server, which sends them only
to children it has not reaped, so a reused PID is never hit. If the server itself is gone, a
robot counts as ended once its PID no longer runs a process of the colony (deploy.processes).
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from .processes import _child_env, _runs_for


class ForkServer:
    """One fork server for the robots of the colony in ``out`` (its log: ``log_path``)."""

    def __init__(self, out: Path, log_path: Path):
        self.out = out
        log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(log_path, "ab") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "pega.services.robot_forks", "--config",
                                          str(out / "config.toml")], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=log, env=_child_env(), text=True, bufsize=1)
        self.pid = self.proc.pid
        self._cond = threading.Condition()
        self._replies: list[dict] = []
        self._exits: dict[int, int] = {}
        self._ask = threading.Lock()  # one request and its answer at a time
        self._reader = threading.Thread(target=self._read, name="fork-server", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            try:
                msg = json.loads(line)
            except ValueError:
                continue
            with self._cond:
                if "exit" in msg:
                    self._exits[int(msg["exit"])] = int(msg["code"])
                else:
                    self._replies.append(msg)
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def fork(self, args: list[str], log_path: Path, timeout_s: float = 60.0) -> "ForkedProcess":
        """A robot running ``services.robot_node`` with ``args``, its output in ``log_path``;
        RuntimeError if the server cannot make it."""
        log_path.parent.mkdir(parents=True, exist_ok=True)
        with self._ask:
            self._send({"argv": args, "log": str(log_path)})
            with self._cond:
                if not self._cond.wait_for(lambda: self._replies or not self.alive(), timeout_s) or not self._replies:
                    raise RuntimeError("the robot fork server did not answer")
                reply = self._replies.pop(0)
        if "pid" not in reply:
            raise RuntimeError(f"the robot fork server: {reply.get('error', reply)}")
        return ForkedProcess(self, int(reply["pid"]), args)

    def _send(self, msg: dict) -> None:
        try:
            self.proc.stdin.write(json.dumps(msg) + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, ValueError, OSError):
            pass

    def exit_code(self, pid: int) -> int | None:
        """The robot's exit code once it ended, else None."""
        with self._cond:
            if pid in self._exits:
                return self._exits[pid]
        if not self.alive() and not self._reader.is_alive() and not _runs_for(pid, self.out, ""):
            return -signal.SIGKILL  # the server is gone and so is the robot: its code is lost
        return None

    def wait_exit(self, pid: int, timeout: float | None) -> int | None:
        """Wait up to ``timeout`` seconds (None: for ever) for the robot's exit code."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            self._cond.wait_for(lambda: pid in self._exits or not self._reader.is_alive(), timeout)
        while True:  # the server gone: watch the PID itself
            code = self.exit_code(pid)
            if code is not None or (deadline is not None and time.monotonic() >= deadline):
                return code
            time.sleep(0.05)

    def signal(self, pid: int, sig: int) -> None:
        """Signal a robot through the server; with the server gone, directly while its PID still
        runs a process of the colony."""
        if self.alive():
            self._send({"signal": pid, "sig": int(sig)})
        elif _runs_for(pid, self.out, ""):
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass

    def close(self, timeout_s: float = 15.0) -> None:
        """End the server's input: it stops the robots it still has and exits."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


class ForkedProcess:
    """A forked robot, with the ``subprocess.Popen`` methods the launcher uses."""

    def __init__(self, server: ForkServer, pid: int, args: list[str]):
        self.server, self.pid, self.args = server, pid, args
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = self.server.exit_code(self.pid)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            self.returncode = self.server.wait_exit(self.pid, timeout)
        if self.returncode is None:
            raise subprocess.TimeoutExpired(self.args, timeout)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            self.server.signal(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class RobotStarter:
    """Starts the robot processes of the colony in ``out``: forked by a fork server (started on
    first use, its log beside the robots'), or, when that cannot be used, each as a new
    interpreter (deploy.processes.spawn), with a warning once."""

    def __init__(self, out: Path, logs: Path):
        self.out, self.logs = out, logs
        self.server: ForkServer | None = None
        self.usable = True

    def start(self, args: list[str], log_path: Path):
        """Robot process ``services.robot_node ARGS``, its output in ``log_path``."""
        from .processes import spawn

        if self.usable:
            try:
                if self.server is None or not self.server.alive():
                    self.server = ForkServer(self.out, self.logs / "robot-forks.log")
                return self.server.fork(args, log_path)
            except (OSError, RuntimeError) as exc:
                logging.getLogger("pega.launcher").warning(
                    "robot fork server unusable (%s): robots start as new processes", exc)
                self.usable = False
        return spawn("pega.services.robot_node", args, log_path)

    def pids(self) -> list[int]:
        """The fork server's PID while it runs (for ``pids.json``)."""
        return [self.server.pid] if self.server is not None and self.server.alive() else []

    def close(self) -> None:
        if self.server is not None:
            self.server.close()
