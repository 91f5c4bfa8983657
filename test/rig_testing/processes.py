"""Start node processes in their own process groups and always stop them."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path


def executable_path(package: str, executable: str) -> Path:
    """Where ``ros2 run package executable`` would find the program (lib/<package>/<executable>)."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / executable
    if not path.is_file():
        raise FileNotFoundError(
            f"executable {executable!r} of package {package!r} not found at {path}"
        )
    return path


class NodeProcess:
    """One node (or any) process, leader of its own process group, output captured to a file."""

    def __init__(
        self,
        argv: Sequence[str | os.PathLike[str]],
        *,
        log_path: Path,
        env: Mapping[str, str] | None = None,
        cwd: Path | None = None,
    ) -> None:
        self.argv = [str(a) for a in argv]
        self.log_path = log_path
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.popen = subprocess.Popen(
            self.argv,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=dict(env) if env is not None else None,
            cwd=cwd,
            start_new_session=True,  # own process group: we signal exactly what we started
        )

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def send_signal(self, sig: int) -> None:
        """Send ``sig`` to the process group of this process (only what we started)."""
        if self.alive():
            with suppress(ProcessLookupError):
                os.killpg(self.popen.pid, sig)

    def wait(self, timeout: float) -> int | None:
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Signal, wait, escalate to SIGKILL of the group; returns the exit code. Idempotent."""
        if self._log.closed:
            return self.popen.wait()
        self.send_signal(sig)
        code = self.wait(timeout)
        if code is None:
            self.send_signal(signal.SIGKILL)
            code = self.popen.wait(timeout=10.0)
        # Anything left in the group (children that outlived their parent) goes too.
        with suppress(ProcessLookupError, PermissionError):
            os.killpg(self.popen.pid, signal.SIGKILL)
        self._log.close()
        return code


class ProcessGroup:
    """All processes a test started; ``stop_all`` is called by the fixture even on failure."""

    def __init__(self, log_dir: Path, env: Mapping[str, str]) -> None:
        self.log_dir = log_dir
        self.env = dict(env)
        self.processes: list[NodeProcess] = []

    def start(
        self,
        argv: Sequence[str | os.PathLike[str]],
        *,
        name: str,
        env: Mapping[str, str] | None = None,
    ) -> NodeProcess:
        merged = {**self.env, **(env or {})}
        proc = NodeProcess(argv, log_path=self.log_dir / f"{name}.log", env=merged)
        self.processes.append(proc)
        return proc

    def start_node(
        self,
        package: str,
        executable: str,
        *,
        name: str | None = None,
        ros_args: Sequence[str] = (),
        args: Sequence[str] = (),
        env: Mapping[str, str] | None = None,
    ) -> NodeProcess:
        """Start an installed node as ``ros2 run`` would."""
        argv: list[str | os.PathLike[str]] = [executable_path(package, executable), *args]
        if ros_args:
            argv += ["--ros-args", *ros_args]
        return self.start(argv, name=name or executable, env=env)

    def stop_all(self, timeout: float = 10.0) -> None:
        for proc in reversed(self.processes):
            proc.stop(timeout=timeout)


def wait_for(predicate: object, timeout: float, interval: float = 0.02) -> bool:
    """Poll ``predicate()`` until true or ``timeout`` seconds passed."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():  # type: ignore[operator]
            return True
        time.sleep(interval)
    return bool(predicate())  # type: ignore[operator]


@contextmanager
def process_group(log_dir: Path, env: Mapping[str, str]) -> Iterator[ProcessGroup]:
    group = ProcessGroup(log_dir, env)
    try:
        yield group
    finally:
        group.stop_all()
