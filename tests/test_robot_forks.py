"""The robot fork server (services/robot_forks.py, deploy/forks.py): robots forked from one loaded
image, never with Zenoh loaded, signalled only while they are its unreaped children."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

from pega.deploy.forks import ForkServer
from pega.schemas.config import ColonyConfig, to_toml
from pega.services import bus


def _ppid(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def test_the_preloaded_image_has_no_zenoh():
    code = "import sys; from pega.services import robot_forks as f; f._preload(); print('zenoh' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr
    assert "numpy" in subprocess.run([sys.executable, "-c", code.replace("'zenoh' in sys.modules", "sorted(sys.modules)")],
                                     capture_output=True, text=True, timeout=120).stdout


def test_forked_robots_report_their_exit_and_only_own_children_are_signalled(tmp_path, reaper):
    server = ForkServer(tmp_path, tmp_path / "logs" / "forks.log")
    reaper.append(server.pid)
    bad = server.fork(["--config", str(tmp_path / "nope.toml"), "--connect", "tcp/127.0.0.1:9", "--id", "0"],
                      tmp_path / "logs" / "bad.log")
    reaper.append(bad.pid)
    assert bad.wait(60) == 2  # the robot's own one-line error, from the forked image
    assert "nope.toml" in (tmp_path / "logs" / "bad.log").read_text()

    cfg = tmp_path / "config.toml"
    cfg.write_text(to_toml(ColonyConfig()))
    waiting = server.fork(["--config", str(cfg), "--connect", bus.free_endpoint(), "--id", "0"],
                          tmp_path / "logs" / "robot.log")  # nobody listens there: it waits for its router
    reaper.append(waiting.pid)
    assert waiting.poll() is None and _ppid(waiting.pid) == server.pid
    stranger = subprocess.Popen(["sleep", "60"])
    reaper.append(stranger.pid)
    server.signal(stranger.pid, signal.SIGKILL)  # not its child: ignored
    again = server.fork(["--config", str(tmp_path / "nope.toml"), "--connect", "tcp/127.0.0.1:9", "--id", "0"],
                        tmp_path / "logs" / "bad2.log")  # a round trip after the request above
    reaper.append(again.pid)
    assert again.wait(60) == 2 and stranger.poll() is None
    waiting.terminate()
    assert waiting.wait(30) is not None and waiting.poll() == waiting.returncode
    server.close()
    assert server.proc.returncode == 0
