"""services/process_exit: a process that loaded Zenoh ends with its status and all its output."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import sys, logging
{imports}
from pega.services.process_exit import exit_process
logging.basicConfig(stream=sys.stderr)
logging.getLogger("t").warning("logged")
print("buffered, no newline", end="")
exit_process({code})
print("not reached")
"""


def _run(imports: str, code) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SCRIPT.format(imports=imports, code=code)],
                          capture_output=True, text=True, timeout=60)


def test_with_zenoh_loaded_the_status_and_the_output_survive():
    res = _run("import zenoh", 3)
    assert res.returncode == 3
    assert res.stdout == "buffered, no newline" and "logged" in res.stderr


def test_without_zenoh_it_is_sys_exit():
    res = _run("", None)
    assert res.returncode == 0 and res.stdout == "buffered, no newline"
    assert "zenoh" not in res.stderr
