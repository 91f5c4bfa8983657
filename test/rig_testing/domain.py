"""A ROS domain ID per test run, unique on this machine while the run lives."""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

# Fast DDS maps a domain to UDP ports 7400 + 250 * id; ids up to 101 keep every port below the
# Linux ephemeral range (32768+). 0 is the default domain of anything else on the machine: skip it.
_FIRST_ID = 1
_LAST_ID = 101


@dataclass
class DomainLease:
    """Holds the lock of one domain ID; the ID is free again when the lease is released."""

    domain_id: int
    _lock_file: IO[str]

    def release(self) -> None:
        if not self._lock_file.closed:
            fcntl.flock(self._lock_file, fcntl.LOCK_UN)
            self._lock_file.close()


def lease_domain_id(lock_dir: Path | None = None) -> DomainLease:
    """Take the first domain ID no other live test run on this machine holds.

    The lock is an flock on a file per ID, so it disappears with the process even on a hard kill.
    """
    directory = lock_dir or Path(tempfile.gettempdir()) / "rig-ros-domains"
    directory.mkdir(parents=True, exist_ok=True)
    start = _FIRST_ID + os.getpid() % (_LAST_ID - _FIRST_ID + 1)
    span = _LAST_ID - _FIRST_ID + 1
    for offset in range(span):
        domain_id = _FIRST_ID + (start - _FIRST_ID + offset) % span
        handle = open(directory / f"domain-{domain_id}.lock", "w")  # noqa: SIM115 - held for the run
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        handle.write(str(os.getpid()))
        handle.flush()
        return DomainLease(domain_id, handle)
    raise RuntimeError(
        f"no free ROS_DOMAIN_ID in {_FIRST_ID}..{_LAST_ID}: {span} test runs already hold one"
    )
