"""The bounded teardown of a stopping node process (rig_tools.node_main.shutdown_deadline)."""

from __future__ import annotations

import subprocess
import sys
import time

_STUCK = """
import time
from rig_tools.node_main import shutdown_deadline

def teardown_that_hangs():
    time.sleep(30.0)

with shutdown_deadline(0.5):
    teardown_that_hangs()
print("not reached")
"""

_QUICK = """
import time
from rig_tools.node_main import shutdown_deadline

with shutdown_deadline(0.3):
    pass
time.sleep(1.0)  # past the deadline: it must have been cancelled
print("done")
"""


def _run(code: str) -> tuple[subprocess.CompletedProcess[str], float]:
    t0 = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    return done, time.monotonic() - t0


def test_a_stuck_teardown_ends_the_process_with_its_stacks() -> None:
    done, wall = _run(_STUCK)
    assert done.returncode == 1, (done.returncode, done.stderr)
    assert "not reached" not in done.stdout
    assert "teardown_that_hangs" in done.stderr, done.stderr  # where it hung
    assert wall < 10.0, wall  # the 30 s sleep was cut short


def test_a_teardown_that_finishes_in_time_changes_nothing() -> None:
    done, _ = _run(_QUICK)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "done"
    assert done.stderr == ""
