"""Timing monitor node: proves (or disproves) that a run held real time.

Thin ROS shell over :mod:`rig_core.timing`. Streams it keeps (names used in the statuses,
the summary and the JSON file):

* ``sim_frame``: the simulator's (or rig's) frame loop from ``/rig/step_timing``: period of
  ``frame_start_ns``, the frame's own lateness and overrun, compute ``total_ns`` against the
  frame period (time reserve), sequence gaps.
* ``controller``: the brake controller callback from ``/rig/brake_command``: arrival period,
  ``compute_time_ns`` (reserve), state-to-command latency (matched by ``state_sequence``, or by
  stamp when it is 0); a command is late when its latency exceeds ``controller_deadline_ms``.
* ``/rig/state``, ``/rig/joint_states``, ``/rig/step_timing``: arrival period and jitter at the
  monitor, samples lost (sequence gaps; joint states carry no sequence, so the frame index is
  ``round(stamp / frame period)``).
* ``real_time_factor``: simulated time (state stamps) against the monitor's steady clock.

Publishes ``/diagnostics`` (one status ``timing_monitor: <stream>`` per stream) every
``report_period_s`` over the interval since the previous report, and at once when a check
(every ``check_period_s``) finds a level worse than the one last published; a summary
``DiagnosticStatus`` on ``/rig/timing_summary`` with each report; a JSON summary of the whole
run at shutdown (``summary_path``).
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from sensor_msgs.msg import JointState

from rig_core.timing import (
    LatencyMatcher,
    Level,
    RealTimeFactor,
    StreamConfig,
    StreamStats,
    StreamSummary,
    Thresholds,
    evaluate,
    evaluate_rtf,
)
from rig_msgs.msg import BrakeCommand, RigState, StepTiming
from rig_tools import contract, diagnostics
from rig_tools.node_main import run_node, spin_until_stopped
from rig_tools.params import (
    ConfigError,
    declare_bool,
    declare_float,
    declare_int,
    declare_str,
)

NODE_NAME = "timing_monitor"
SIM_FRAME = "sim_frame"
CONTROLLER = "controller"
RTF = "real_time_factor"
MS = 1_000_000


def _ms(ns: float | None) -> float | str:
    return "n/a" if ns is None else float(ns) / MS


class TimingMonitor(Node):
    """Keeps timing statistics of the loops and topics of a run and grades them."""

    def __init__(self, *, clock: Any = time.monotonic_ns, **node_kwargs: Any) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        self._steady = clock
        frame_ms = declare_float(
            self, "frame_period_ms", 1.0, "nominal frame period of the plant [ms]",
            low=0.01, high=1000.0,
        )
        ctrl_deadline_ms = declare_float(
            self, "controller_deadline_ms", 1.0,
            "state-to-command latency above which a command misses its frame [ms]",
            low=0.01, high=1000.0,
        )
        window = declare_int(
            self, "window", 10_000, "samples kept per stream for percentiles", low=100,
            high=1_000_000,
        )
        self.report_period = declare_float(
            self, "report_period_s", 1.0, "diagnostics report period [s]", low=0.1, high=60.0
        )
        check_period = declare_float(
            self, "check_period_s", 0.1, "how often levels are checked between reports [s]",
            low=0.01, high=60.0,
        )
        self.expect_real_time = declare_bool(
            self, "expect_real_time", True,
            "grade the real-time factor (false for fast or lockstep runs)",
        )
        history_depth = declare_int(
            self, "history_depth", 1000,
            "reader history per topic, so a busy interpreter does not drop samples that the "
            "monitor would then count as lost", low=1, high=1_000_000,
        )
        self.summary_path = declare_str(
            self, "summary_path", "timing_summary.json",
            "JSON summary written at shutdown (empty: none)",
        )
        self.thresholds = self._thresholds(
            period_warn_ns=int(declare_float(
                self, "period_warn_ms", 5.0, "largest period before WARN [ms]",
                low=0.01, high=1e5) * MS),
            period_error_ns=int(declare_float(
                self, "period_error_ms", 50.0, "largest period before ERROR [ms]",
                low=0.01, high=1e5) * MS),
            miss_percent_warn=declare_float(
                self, "miss_warn_percent", 1.0, "deadline misses before WARN [%]",
                low=1e-6, high=100.0),
            miss_percent_error=declare_float(
                self, "miss_error_percent", 10.0, "deadline misses before ERROR [%]",
                low=1e-6, high=100.0),
            lost_warn=declare_int(
                self, "lost_warn", 1, "samples lost per report before WARN", low=1, high=10**9),
            lost_error=declare_int(
                self, "lost_error", 100, "samples lost per report before ERROR", low=1,
                high=10**9),
            latency_warn_ns=int(declare_float(
                self, "latency_warn_ms", 5.0, "largest state-to-command latency before WARN [ms]",
                low=0.01, high=1e5) * MS),
            latency_error_ns=int(declare_float(
                self, "latency_error_ms", 50.0,
                "largest state-to-command latency before ERROR [ms]", low=0.01, high=1e5) * MS),
            reserve_warn_ns=int(declare_float(
                self, "reserve_warn_ms", 0.1, "smallest time reserve in a frame before WARN [ms]",
                low=0.0, high=1e3) * MS),
            rtf_warn=declare_float(
                self, "rtf_warn", 0.02, "|real-time factor - 1| before WARN", low=1e-6, high=1e3),
            rtf_error=declare_float(
                self, "rtf_error", 0.10, "|real-time factor - 1| before ERROR", low=1e-6,
                high=1e3),
            stale_ns=int(declare_float(
                self, "stale_timeout_s", 1.0, "no sample for this long -> STALE [s]",
                low=0.01, high=3600.0) * 1e9),
        )
        self.frame_ns = round(frame_ms * MS)
        self.controller_deadline_ns = round(ctrl_deadline_ms * MS)

        def stream(name: str, **kw: Any) -> StreamStats:
            return StreamStats(
                StreamConfig(name=name, nominal_period_ns=self.frame_ns, window=window, **kw),
                clock=self._steady,
            )

        self.streams: dict[str, StreamStats] = {
            SIM_FRAME: stream(SIM_FRAME),
            CONTROLLER: stream(CONTROLLER),
            contract.RIG_STATE: stream(contract.RIG_STATE),
            contract.JOINT_STATES: stream(contract.JOINT_STATES),
            contract.STEP_TIMING: stream(contract.STEP_TIMING),
        }
        self.matcher = LatencyMatcher(capacity=max(4096, window))
        self.rtf = RealTimeFactor(window=max(2, min(window, 5000)))
        self.published_levels: dict[str, int] = {}
        self.level_counts: dict[str, dict[str, int]] = {}
        self._last_report = self._steady()

        self.diag_pub = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, contract.COMMAND_QOS
        )
        self.summary_pub = self.create_publisher(
            DiagnosticStatus, contract.TIMING_SUMMARY, contract.COMMAND_QOS
        )
        qos = QoSProfile(
            reliability=contract.STREAM_QOS.reliability,
            durability=contract.STREAM_QOS.durability,
            history=HistoryPolicy.KEEP_LAST,
            depth=max(contract.STREAM_QOS.depth, history_depth),
        )
        self.create_subscription(StepTiming, contract.STEP_TIMING, self._on_timing, qos)
        self.create_subscription(RigState, contract.RIG_STATE, self._on_state, qos)
        self.create_subscription(JointState, contract.JOINT_STATES, self._on_joints, qos)
        self.create_subscription(BrakeCommand, contract.BRAKE_COMMAND, self._on_command, qos)
        self.create_timer(check_period, self._check)

    @staticmethod
    def _thresholds(**kwargs: Any) -> Thresholds:
        try:
            return Thresholds(**kwargs)
        except ValueError as exc:
            raise ConfigError(f"thresholds: {exc}") from exc

    # --- inputs -----------------------------------------------------------------------------
    def _on_timing(self, msg: Any) -> None:
        self.streams[contract.STEP_TIMING].record(sequence=msg.sequence)
        paced = msg.deadline_ns != 0
        self.streams[SIM_FRAME].record(
            t_ns=msg.frame_start_ns,
            sequence=msg.sequence,
            lateness_ns=msg.lateness_ns if paced else None,
            overrun=bool(msg.overrun),
            compute_ns=msg.total_ns,
        )

    def _on_state(self, msg: Any) -> None:
        now = self._steady()
        stamp = contract.stamp_to_ns(msg.header.stamp)
        self.streams[contract.RIG_STATE].record(t_ns=now, sequence=msg.sequence)
        self.matcher.state(sequence=msg.sequence, stamp_ns=stamp, t_ns=now)
        self.rtf.record(sim_ns=stamp, steady_ns=now)

    def _on_joints(self, msg: Any) -> None:
        frame = round(contract.stamp_to_ns(msg.header.stamp) / self.frame_ns)
        self.streams[contract.JOINT_STATES].record(sequence=frame)

    def _on_command(self, msg: Any) -> None:
        now = self._steady()
        latency = self.matcher.command(
            state_sequence=msg.state_sequence,
            stamp_ns=contract.stamp_to_ns(msg.header.stamp),
            t_ns=now,
        )
        self.streams[CONTROLLER].record(
            t_ns=now,
            compute_ns=msg.compute_time_ns,
            latency_ns=latency,
            lateness_ns=None if latency is None else latency - self.controller_deadline_ns,
        )

    # --- grading and reporting --------------------------------------------------------------
    def grade(self, scope: str = "interval") -> dict[str, tuple[Level, str, StreamSummary | None]]:
        """Level, reason and summary per stream (``real_time_factor`` has no summary)."""
        out: dict[str, tuple[Level, str, StreamSummary | None]] = {}
        for name, stats in self.streams.items():
            summary = stats.summary(scope)  # type: ignore[arg-type]
            level, reason = evaluate(summary, self.thresholds)
            out[name] = (level, reason, summary)
        rtf = self.rtf.recent()
        level, reason = evaluate_rtf(rtf, self.thresholds)
        state_age = self.streams[contract.RIG_STATE].age_ns()
        if state_age is None or state_age > self.thresholds.stale_ns:
            level, reason = Level.STALE, "no state"
        elif not self.expect_real_time and level in (Level.WARN, Level.ERROR):
            level = Level.OK
        out[RTF] = (level, reason, None)
        return out

    def _statuses(self, grades: dict[str, tuple[Level, str, StreamSummary | None]]) -> list[Any]:
        statuses = []
        for name, (level, reason, summary) in grades.items():
            values: dict[str, object] = {}
            if summary is not None:
                values = {
                    "samples": summary.samples,
                    "period_mean_ms": _ms(summary.period_mean_ns),
                    "period_p99_ms": _ms(summary.period_p99_ns),
                    "period_max_ms": _ms(summary.period_max_ns),
                    "jitter_ms": _ms(summary.jitter_ns),
                    "lateness_p99_ms": _ms(summary.lateness_p99_ns),
                    "lateness_max_ms": _ms(summary.lateness_max_ns),
                    "deadline_misses": summary.deadline_misses,
                    "deadline_miss_percent": summary.deadline_miss_percent,
                    "reserve_min_ms": _ms(summary.reserve_min_ns),
                    "samples_lost": summary.samples_lost,
                    "latency_mean_ms": _ms(summary.latency_mean_ns),
                    "latency_p99_ms": _ms(summary.latency_p99_ns),
                    "latency_max_ms": _ms(summary.latency_max_ns),
                    "age_ms": _ms(summary.age_ns),
                }
            else:
                values = {"recent": self.rtf.recent() or "n/a", "run": self.rtf.run() or "n/a"}
            statuses.append(diagnostics.status(f"{NODE_NAME}: {name}", int(level), reason, values))
        return statuses

    def _check(self) -> None:
        now = self._steady()
        grades = self.grade("interval")
        due = now - self._last_report >= int(self.report_period * 1e9)
        worse = any(
            int(level) > self.published_levels.get(name, int(Level.OK))
            for name, (level, _, _) in grades.items()
        )
        if due or worse:
            self.publish_report(grades, end_interval=due)

    def publish_report(
        self,
        grades: dict[str, tuple[Level, str, StreamSummary | None]],
        *,
        end_interval: bool,
    ) -> None:
        stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(diagnostics.array(stamp, *self._statuses(grades)))
        for name, (level, _, _) in grades.items():
            self.published_levels[name] = int(level)
            counts = self.level_counts.setdefault(name, {})
            key = diagnostics.LEVEL_NAMES[int(level)]
            counts[key] = counts.get(key, 0) + 1
        self.summary_pub.publish(self._summary_status(grades))
        if end_interval:
            self._last_report = self._steady()
            for stats in self.streams.values():
                stats.end_interval()

    def _summary_status(self, grades: dict[str, tuple[Level, str, StreamSummary | None]]) -> Any:
        worst = max(level for level, _, _ in grades.values())
        values: dict[str, object] = {}
        for name, stats in self.streams.items():
            run = stats.summary("run")
            values[f"{name} period_p99_ms"] = _ms(run.period_p99_ns)
            values[f"{name} period_max_ms"] = _ms(run.period_max_ns)
            values[f"{name} deadline_misses"] = run.deadline_misses
            values[f"{name} samples_lost"] = run.samples_lost
            if run.latency_max_ns is not None:
                values[f"{name} latency_p99_ms"] = _ms(run.latency_p99_ns)
            if run.reserve_min_ns is not None:
                values[f"{name} reserve_min_ms"] = _ms(run.reserve_min_ns)
        values["real_time_factor run"] = self.rtf.run() or "n/a"
        message = ", ".join(
            f"{name}: {diagnostics.LEVEL_NAMES[int(level)]}"
            for name, (level, _, _) in grades.items()
        )
        return diagnostics.status(f"{NODE_NAME}: summary", int(worst), message, values)

    def summary_dict(self) -> dict[str, object]:
        """The whole run as JSON-ready data (durations in ns, None where not measured)."""

        def clean(value: object) -> object:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            return value

        streams = {
            name: {k: clean(v) for k, v in stats.summary("run").as_dict().items()}
            for name, stats in self.streams.items()
        }
        return {
            "node": NODE_NAME,
            "frame_period_ns": self.frame_ns,
            "streams": streams,
            "real_time_factor": {"run": self.rtf.run(), "recent": self.rtf.recent()},
            "latency_matched": self.matcher.matched,
            "latency_unmatched": self.matcher.unmatched,
            "levels_published": self.level_counts,
        }

    def write_summary(self) -> Path | None:
        if not self.summary_path:
            return None
        path = Path(self.summary_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.summary_dict(), indent=2))
        tmp.replace(path)
        return path


def _monitor(node: TimingMonitor, stop: threading.Event) -> int:
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor()
    try:
        spin_until_stopped(node, stop=stop, executor=executor)
    finally:
        executor.shutdown()
        path = node.write_summary()
        if path is not None:
            node.get_logger().info(f"timing summary written to {path.resolve()}")
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_node(NODE_NAME, args, TimingMonitor, _monitor)


if __name__ == "__main__":
    sys.exit(main())
