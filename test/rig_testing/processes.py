"""Node processes for tests: the rig launcher's process groups, always stopped at teardown."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from rig_tools.launcher import ManagedProcess, ProcessSet, executable_path

#: A started process (kept under the harness's historical name).
NodeProcess = ManagedProcess

__all__ = ["NodeProcess", "ProcessGroup", "executable_path", "process_group", "wait_for"]


class ProcessGroup(ProcessSet):
    """All processes a test started; the fixture stops them even when the test fails."""


def wait_for(predicate: Callable[[], bool], timeout: float, interval: float = 0.02) -> bool:
    """Poll ``predicate()`` until it holds or ``timeout`` seconds passed."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


@contextmanager
def process_group(log_dir: Path, env: Mapping[str, str]) -> Iterator[ProcessGroup]:
    group = ProcessGroup(log_dir, env)
    try:
        yield group
    finally:
        group.stop_all()
