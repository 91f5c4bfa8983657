"""``rig_sim_node``: the core multibody model behind the rig_msgs topic contract.

Threads:
    * the **loop thread** owns the model; per 1 ms frame it takes the brake commands received
      since the last frame straight from the middleware (a polled raw reader, rig_tools.raw_io),
      advances the model one frame (four 0.25 ms steps inside the model) and publishes the
      frame's messages as preallocated serialized images (rig_sim.frame_messages), all stamped
      with the simulated time of the frame;
    * an **executor thread** (EventsExecutor) does only the low-rate I/O: it copies friction
      changes and forces into thread-safe hand-overs, serves the services and publishes the
      periodic /diagnostics;
    * the **main thread** waits for SIGINT/SIGTERM (or the end of a run with
      ``exit_when_done``) and shuts everything down in order.

Life cycle (plain methods, ``main`` runs them in order, like a lifecycle node that auto-activates):
``configure()`` declares and checks the parameters, builds the model and the I/O (a bad
parameter raises :class:`~rig_sim.config.ConfigError` before anything is published);
``activate()`` starts the loop; ``deactivate()`` stops it.

Topics, QoS and semantics: docs/interfaces.md and docs/rig_sim.md.
"""

from __future__ import annotations

import gc
import math
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rig_tools.cdr import LayoutReader
from rig_tools.dds_profile import use_project_profile
from rig_tools.node_main import install_stop_handlers, shutdown_deadline
from rig_tools.raw_io import RawIo, system_to_steady_offset_ns
from rig_tools.realtime import raise_other_threads, request_fifo
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rig_core.pacing import (
    BrakeArbiter,
    CommandMailbox,
    CommandState,
    DeadlinePacer,
    LatencyHistogram,
    RawBrakeCommand,
    RejectReason,
    check_brake_command,
)
from rig_core.plant import N_ROLLERS, FrameOutput
from rig_core.plant import FrictionCondition as PlantFriction
from rig_msgs.msg import BrakeCommand, ExternalForce, FrictionCondition
from rig_msgs.srv import ApplyForce, SetFriction
from rig_sim.config import ConfigError, Mode, SimConfig, declare_config
from rig_sim.frame_messages import FrameMessages
from rig_tools import cdr, contract, diagnostics

NODE_NAME = "rig_sim"
STATUS_NAME = "rig_sim: plant"
SET_FRICTION_SERVICE = "/rig_sim/set_friction"
APPLY_FORCE_SERVICE = "/rig_sim/apply_force"

_NS = 1_000_000_000
#: Diagnostic levels as ints (rig_tools.diagnostics.OK etc. are the message's bytes constants,
#: while rig_tools.diagnostics.status() takes an int).
_OK, _WARN, _ERROR = 0, 1, 2
#: Frames whose publish time is kept for the loop-latency match (a ring indexed by sequence).
_PUBLISH_RING = 4096
#: fast mode (and lockstep frames without a wait) yield the GIL every this many frames
_YIELD_FRAMES = 50
#: A frame is "late" when it is published more than this fraction of the period after its
#: deadline (the issue's 10 % criterion).
LATE_FRACTION = 0.1


class RigSimNode(Node):
    """The simulator node (see the module docstring for threads and life cycle)."""

    def __init__(
        self,
        *,
        model_factory: Callable[[SimConfig], tuple[Any, Any]] | None = None,
        scenario_names: tuple[str, ...] | None = None,
        context: Any = None,
        parameter_overrides: list[Any] | None = None,
        dds_profile: str = "not reported (node built outside rig_sim_node)",
    ) -> None:
        """Args:
        model_factory: builds ``(model, scenario)`` from the configuration (tests inject a
            small fake plant; None: the core's RigModel and scenario).
        scenario_names: allowed scenario names with a ``model_factory``.
        context: rclpy context (None: the default one).
        parameter_overrides: ``rclpy.parameter.Parameter`` values (tests).
        dds_profile: the Fast DDS profile the process uses (rig_tools.dds_profile), for the
            status.
        """
        super().__init__(NODE_NAME, context=context, parameter_overrides=parameter_overrides)
        self._model_factory = model_factory
        self._scenario_names = scenario_names
        self.cfg: SimConfig | None = None
        self._stop = threading.Event()
        self.finished = threading.Event()
        self._thread: threading.Thread | None = None
        self._diag_lock = threading.Lock()
        self.dds_profile = dds_profile

    # ---------------------------------------------------------------------------------------
    # configure / activate / deactivate
    # ---------------------------------------------------------------------------------------
    def configure(self) -> None:
        """Declare and check parameters, build the model and the I/O. Raises ConfigError."""
        if self._model_factory is not None:
            cfg = declare_config(self, scenarios=self._scenario_names)
            self.model, self.scenario = self._model_factory(cfg)
        else:
            from rig_core.model import RigModel, list_scenarios, load_parameters, load_scenario
            from rig_core.model.errors import ModelError

            cfg = declare_config(self, scenarios=tuple(list_scenarios()))
            try:
                params = load_parameters(cfg.model_parameters or None)
                self.scenario = load_scenario(cfg.scenario)
                self.model = RigModel(params=params, variant=cfg.variant, scenario=self.scenario)
            except (ModelError, ValueError, OSError, KeyError) as exc:
                raise ConfigError(f"could not build the model: {exc}") from exc
        if not math.isclose(self.model.frame_period, cfg.frame_period, rel_tol=1e-9):
            raise ConfigError(
                f"parameter frame_period={cfg.frame_period!r} invalid: allowed "
                f"{self.model.frame_period!r} s, the model's step_size * steps_per_frame "
                "(change the model_parameters file to change it)"
            )
        self.cfg = cfg
        self.period_ns = round(cfg.frame_period * _NS)
        self.steps_per_frame = int(self.model.steps_per_frame)
        self.body_index = {name: i for i, name in enumerate(self.model.body_names)}
        self.friction_sets = tuple(self.model.friction_set_names)
        self._default_sets = _default_friction_sets(self.model)

        self.arbiter = BrakeArbiter(timeout=cfg.command_timeout, safe_state=cfg.safe_state)
        self.pacer = DeadlinePacer(
            period_ns=self.period_ns,
            max_backlog=cfg.max_backlog_frames,
            spin_ns=round(cfg.spin_margin * _NS),
        )
        self.mailbox = CommandMailbox(capacity=256)
        self._friction_requests: deque[tuple[int, int, str]] = deque()
        self._force_requests: deque[tuple[int, np.ndarray, float]] = deque()
        n_bodies = len(self.model.body_names)
        self._op_force = np.zeros((n_bodies, 3))
        self._op_force_end = np.full(n_bodies, -math.inf)
        self._op_force_last_end = -math.inf  # the latest end: a scalar test per frame
        self._friction_override = np.full(N_ROLLERS, -1, dtype=np.int64)
        self._has_override = False
        self._set_name_cache: dict[tuple[int, ...], str] = {}
        self._custom_set = [""] * N_ROLLERS
        self._friction_now = np.zeros(N_ROLLERS, dtype=np.int64)

        # Loop statistics (written by the loop thread, read by the diagnostics timer).
        self.frames = 0
        self.stat_frames = 0  # frames counted in the statistics (after the warm-up)
        self._latency_on = cfg.statistics_warmup <= 0.0
        self.late_frames = 0
        self.overruns = 0
        self.lockstep_timeouts = 0
        self._lockstep_waiting_failed = False
        self.sim_time = 0.0
        self.fault = ""
        self.loop_wall_s = 0.0
        self.run_wall_s = 0.0
        self.max_lateness_ns = 0
        self.scheduling = "normal"  # the loop thread's policy (realtime_priority)
        self._last_level: int | None = None
        self._publish_ns = np.zeros(_PUBLISH_RING, dtype=np.int64)
        self._publish_seq = np.zeros(_PUBLISH_RING, dtype=np.int64)
        self.latency_total = LatencyHistogram(bin_ns=10_000, max_ns=200_000_000)
        self.latency_window = LatencyHistogram(bin_ns=10_000, max_ns=200_000_000)
        self.late_unmatched = 0

        stream = QoSProfile(
            reliability=contract.STREAM_QOS.reliability,
            durability=contract.STREAM_QOS.durability,
            history=contract.STREAM_QOS.history,
            depth=cfg.stream_depth,
        )
        from rig_msgs.msg import ContactStates, RigState, StepTiming

        self.pub_joint = self.create_publisher(JointState, contract.JOINT_STATES, stream)
        self.pub_state = self.create_publisher(RigState, contract.RIG_STATE, stream)
        self.pub_timing = self.create_publisher(StepTiming, contract.STEP_TIMING, stream)
        self.pub_contacts = self.create_publisher(ContactStates, contract.CONTACTS, stream)
        self.pub_diag = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, contract.COMMAND_QOS
        )
        self.pub_clock = None
        if cfg.publish_clock and cfg.mode is not Mode.REALTIME:
            self.pub_clock = self.create_publisher(Clock, contract.CLOCK, contract.CLOCK_QOS)
        # Brake commands are taken by the loop thread itself at the start of each frame (and
        # waited for in lockstep) from a reader no executor spins: no executor wake-up and no
        # hand-over between threads per command (rig_tools.raw_io).
        self._io = RawIo(self)
        command_qos = QoSProfile(
            reliability=contract.COMMAND_QOS.reliability,
            durability=contract.COMMAND_QOS.durability,
            history=contract.COMMAND_QOS.history,
            depth=max(contract.COMMAND_QOS.depth, 256),
        )
        self.command_reader = self._io.reader(BrakeCommand, contract.BRAKE_COMMAND, command_qos)
        self._command_wait = self._io.wait_on([self.command_reader])
        self._lockstep_spin = cfg.lockstep_spin
        self._command_fields = LayoutReader(
            BrakeCommand, ["state_sequence", "enable", "command_type", "torque"]
        )
        self.create_subscription(
            FrictionCondition,
            contract.FRICTION_CONDITION,
            self._on_friction,
            contract.LATCHED_QOS,
        )
        self.create_subscription(
            ExternalForce, contract.EXTERNAL_FORCE, self._on_force, contract.COMMAND_QOS
        )
        self.create_service(SetFriction, SET_FRICTION_SERVICE, self._srv_set_friction)
        self.create_service(ApplyForce, APPLY_FORCE_SERVICE, self._srv_apply_force)
        self.create_timer(1.0 / cfg.diagnostics_rate, self._publish_diagnostics)

        points = 1 if cfg.variant == "realtime" else 3
        self.msgs = FrameMessages(points_per_wheel=points)
        # Compile and reset before the loop starts (numba JIT happens here, not in frame 1).
        self._out0 = self.model.reset()
        self.msgs.reset(self._out0)
        self.get_logger().info(
            f"configured: variant={cfg.variant} scenario={cfg.scenario} mode={cfg.mode.value} "
            f"period={cfg.frame_period * 1e3:g} ms ({self.steps_per_frame} steps) "
            f"command_timeout={cfg.command_timeout:g} s safe_state={cfg.safe_state.value} "
            f"duration={cfg.duration:g} s"
        )

    def destroy_node(self) -> None:
        io = getattr(self, "_io", None)
        if io is not None:
            io.destroy()
        super().destroy_node()

    def activate(self) -> None:
        """Start the loop thread."""
        assert self.cfg is not None, "configure() first"
        self._stop.clear()
        self._thread = threading.Thread(target=self._run_guarded, name="rig_sim_loop", daemon=True)
        self._thread.start()

    def deactivate(self, timeout: float = 5.0) -> None:
        """Stop the loop thread (idempotent)."""
        self._stop.set()
        if self.cfg is not None:
            self._command_wait.wake()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    # ---------------------------------------------------------------------------------------
    # Brake commands (loop thread)
    # ---------------------------------------------------------------------------------------
    def _take_commands(self) -> None:
        """Move the brake commands received since the last call into the mailbox."""
        to_steady = system_to_steady_offset_ns()
        for data, received in self.command_reader.take():
            self._on_command(data, received + to_steady)

    def _wait_for_answer(self, sequence: int, timeout: float) -> bool:
        """Lockstep: take commands until one answers frame ``sequence`` (or later); False on
        timeout or stop."""
        deadline = time.monotonic() + timeout
        while True:
            self._take_commands()
            if self.mailbox.latest_answer >= sequence:
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0.0 or self._stop.is_set():
                return False
            self._command_wait.wait(remaining, spin_s=self._lockstep_spin)

    def _on_command(self, data: bytes, now: int) -> None:
        """One serialized BrakeCommand received at ``now`` [ns, monotonic]."""
        stamp_ns = cdr.stamp_ns(data)
        state_sequence, enable, command_type, torque = self._command_fields.read(data)
        seq = state_sequence
        if seq == 0 and stamp_ns > 0:
            seq = stamp_ns // self.period_ns  # frame k has the stamp k * period here
        i = seq % _PUBLISH_RING
        if self._latency_on and seq > 0 and self._publish_seq[i] == seq:
            latency = now - int(self._publish_ns[i])
            self.latency_total.add(latency)
            self.latency_window.add(latency)
        self.mailbox.put(
            RawBrakeCommand(
                stamp_ns=stamp_ns,
                state_sequence=state_sequence,
                answers=seq,
                enable=bool(enable),
                command_type=command_type,
                torque=(float(torque[0]), float(torque[1])),
                received_ns=now,
            )
        )

    # ---------------------------------------------------------------------------------------
    # I/O callbacks (executor thread)
    # ---------------------------------------------------------------------------------------

    def _check_friction(self, wheel: int, condition: int, parameter_set: str) -> str:
        if not -1 <= wheel < N_ROLLERS:
            return f"wheel={wheel} out of range: -1 (all) or 0..{N_ROLLERS - 1}"
        if condition not in (c.value for c in PlantFriction):
            return f"condition={condition} invalid: 0 (DRY), 1 (WET) or 2 (CUSTOM)"
        if condition == PlantFriction.CUSTOM and parameter_set not in self.friction_sets:
            allowed = ", ".join(self.friction_sets)
            return f"parameter_set={parameter_set!r} invalid: one of {allowed}"
        return ""

    def _on_friction(self, msg: FrictionCondition) -> None:
        error = self._check_friction(int(msg.wheel), int(msg.condition), msg.parameter_set)
        if error:
            self.get_logger().warning(f"friction condition rejected: {error}")
            return
        self._friction_requests.append((int(msg.wheel), int(msg.condition), msg.parameter_set))

    def _srv_set_friction(self, req: Any, resp: Any) -> Any:
        error = self._check_friction(int(req.wheel), int(req.condition), req.parameter_set)
        if not error:
            self._friction_requests.append((int(req.wheel), int(req.condition), req.parameter_set))
        resp.success = not error
        resp.message = error or "applied from the next frame"
        return resp

    def _check_force(self, body: str, force: Any, duration: float) -> str:
        if body not in self.body_index:
            return f"body={body!r} invalid: one of {', '.join(self.body_index)}"
        if not all(math.isfinite(float(f)) for f in force):
            return f"force={list(force)} not finite"
        if not math.isfinite(duration):
            return f"duration={duration} not finite"
        return ""

    def _queue_force(self, body: str, force: Any, duration: float) -> None:
        vec = np.array([float(f) for f in force], dtype=np.float64)
        self._force_requests.append((self.body_index[body], vec, float(duration)))

    def _on_force(self, msg: ExternalForce) -> None:
        error = self._check_force(msg.body, msg.force, float(msg.duration))
        if error:
            self.get_logger().warning(f"external force rejected: {error}")
            return
        self._queue_force(msg.body, msg.force, float(msg.duration))

    def _srv_apply_force(self, req: Any, resp: Any) -> Any:
        error = self._check_force(req.body, req.force, float(req.duration))
        if not error:
            self._queue_force(req.body, req.force, float(req.duration))
        resp.success = not error
        resp.message = error or "applied from the next frame"
        return resp

    # ---------------------------------------------------------------------------------------
    # diagnostics (both threads; serialised by a lock)
    # ---------------------------------------------------------------------------------------
    def _level_and_message(self) -> tuple[int, str]:
        if self.fault:
            return _ERROR, f"integration stopped: {self.fault}"
        if self.arbiter.state is CommandState.STALE:
            safe = self.cfg.safe_state.value if self.cfg else "?"
            if self._lockstep_waiting_failed:
                return _WARN, f"lockstep answer timed out: safe state ({safe})"
            return _WARN, f"brake command stale: safe state ({safe})"
        if self._lockstep_waiting_failed:
            return _WARN, "lockstep answer timed out"
        if self.finished.is_set():
            return _OK, f"run finished at t={self.sim_time:.3f} s"
        if self.arbiter.state is CommandState.NO_COMMAND:
            return _OK, "running, no brake command yet (brakes released)"
        return _OK, "running"

    def _publish_diagnostics(self) -> None:
        if self.cfg is None:
            return
        with self._diag_lock:
            level, message = self._level_and_message()
            self._last_level = level
            cfg = self.cfg
            frames = self.frames
            values: dict[str, object] = {
                "mode": cfg.mode.value,
                "variant": cfg.variant,
                "scenario": cfg.scenario,
                "sim_time": self.sim_time,
                "frames": frames,
                "command_state": self.arbiter.state.value,
                "applied_torque_front": float(self.arbiter.applied[0]),
                "applied_torque_rear": float(self.arbiter.applied[1]),
                "commands_accepted": self.arbiter.accepted,
                "commands_rejected": self.arbiter.rejected_total,
                **{f"rejected_{r.value}": self.arbiter.rejected[r] for r in RejectReason},
                "last_reject": self.arbiter.last_reject_detail,
                # Plant time [ns] at which the last valid command was taken (-1: none).
                "last_command_time_ns": round(self.arbiter.last_valid_time * _NS)
                if math.isfinite(self.arbiter.last_valid_time)
                and self.arbiter.last_valid_time > -1.0
                else -1,
                "stale_events": self.arbiter.stale_events,
                "recoveries": self.arbiter.recoveries,
                "commands_dropped": self.mailbox.dropped,
                "scheduling": self.scheduling,
                "dds_profile": self.dds_profile,
                "lockstep_timeouts": self.lockstep_timeouts,
                "late_frames": self.late_frames,
                "statistics_frames": self.stat_frames,
                "late_frame_pct": 100.0 * self.late_frames / self.stat_frames
                if self.stat_frames
                else 0.0,
                "overruns": self.overruns,
                "max_lateness_ms": self.max_lateness_ns * 1e-6,
                "resyncs": self.pacer.resyncs if cfg.mode is Mode.REALTIME else 0,
                "loop_latency_p50_ms": self.latency_window.quantile(0.5) * 1e-6,
                "loop_latency_p99_ms": self.latency_window.quantile(0.99) * 1e-6,
                "loop_latency_count": self.latency_total.count,
                "loop_latency_total_p50_ms": self.latency_total.quantile(0.5) * 1e-6,
                "loop_latency_total_p99_ms": self.latency_total.quantile(0.99) * 1e-6,
                "loop_wall_s": self.loop_wall_s,
                "real_time_factor": self.sim_time / self.loop_wall_s
                if self.loop_wall_s > 0
                else 0.0,
                "finished": self.finished.is_set(),
                "fault": self.fault,
            }
            self.latency_window.reset()
            msg = diagnostics.array(
                self.get_clock().now().to_msg(),
                diagnostics.status(STATUS_NAME, level, message, values),
            )
            self.pub_diag.publish(msg)

    def _diagnostics_on_change(self) -> None:
        level, _ = self._level_and_message()
        if level != self._last_level:
            self._publish_diagnostics()

    # ---------------------------------------------------------------------------------------
    # the loop (loop thread)
    # ---------------------------------------------------------------------------------------
    def _run_guarded(self) -> None:
        try:
            self._run()
        except Exception as exc:  # a bug in the loop: report, stop integrating, stay alive
            self.fault = f"loop error: {type(exc).__name__}: {exc}"
            self.get_logger().error(self.fault)
            self._diagnostics_on_change()

    def _apply_requests(self, now: float) -> None:
        while self._friction_requests:
            wheel, condition, name = self._friction_requests.popleft()
            wheels = range(N_ROLLERS) if wheel < 0 else (wheel,)
            self._has_override = True
            self._set_name_cache.clear()
            for w in wheels:
                self._friction_override[w] = condition
                if condition == PlantFriction.CUSTOM:
                    self._custom_set[w] = name
                    self.model.set_friction_set(w, name)
            self.get_logger().info(
                f"t={now:.3f} s: friction of wheel {wheel} -> "
                f"{PlantFriction(condition).name}{' ' + name if name else ''}"
            )
        while self._force_requests:
            body, vec, duration = self._force_requests.popleft()
            if duration <= 0.0:
                self._op_force[body] = 0.0
                self._op_force_end[body] = -math.inf
            else:
                self._op_force[body] = vec
                self._op_force_end[body] = now + duration
        self._op_force_last_end = float(self._op_force_end.max())

    def _friction_set_name(self) -> str:
        names = []
        for w in range(N_ROLLERS):
            cond = int(self._friction_now[w])
            if cond == PlantFriction.CUSTOM:
                names.append(self._custom_set[w] or "custom")
            else:
                names.append(self._default_sets.get(cond, PlantFriction(cond).name.lower()))
        return names[0] if len(set(names)) == 1 else ",".join(names)

    def _wait_for_listeners(self) -> None:
        """Before frame 1: wait until ``start_subscribers`` subscribers listen to the state."""
        cfg = self.cfg
        assert cfg is not None
        if cfg.start_subscribers <= 0:
            return
        deadline = time.monotonic() + cfg.lockstep_start_timeout
        while not self._stop.is_set() and time.monotonic() < deadline:
            if self.pub_state.get_subscription_count() >= cfg.start_subscribers:
                time.sleep(0.2)  # let the subscribers' side finish matching too
                return
            time.sleep(0.02)
        if not self._stop.is_set():
            self.get_logger().warning(
                f"only {self.pub_state.get_subscription_count()} of {cfg.start_subscribers} "
                f"state subscribers after {cfg.lockstep_start_timeout:g} s, starting anyway"
            )

    def _wait_for_controller(self) -> None:
        """Lockstep: wait until a command publisher and a state subscriber are matched."""
        cfg = self.cfg
        assert cfg is not None
        deadline = time.monotonic() + cfg.lockstep_start_timeout
        while not self._stop.is_set() and time.monotonic() < deadline:
            if (
                self.command_reader.subscription.get_publisher_count() > 0
                and self.pub_joint.get_subscription_count() > 0
            ):
                time.sleep(0.2)  # let both directions finish matching
                self.get_logger().info("lockstep: controller connected, starting")
                return
            time.sleep(0.02)
        if not self._stop.is_set():
            self.get_logger().warning(
                f"lockstep: no controller after {cfg.lockstep_start_timeout:g} s, starting anyway"
            )

    def _run(self) -> None:
        cfg = self.cfg
        assert cfg is not None
        model = self.model
        msgs = self.msgs
        arbiter = self.arbiter
        period_ns = self.period_ns
        dt = cfg.frame_period
        late_ns = round(LATE_FRACTION * period_ns)
        realtime = cfg.mode is Mode.REALTIME
        lockstep = cfg.mode is Mode.LOCKSTEP
        stop = self._stop
        out: FrameOutput = self._out0
        t_prev = float(out.sim_time)
        self.sim_time = t_prev
        base_seq = int(out.sequence)  # 0 after reset
        steps = self.steps_per_frame
        # Everything built so far (modules, the model, compiled kernels) lives for the whole
        # run: move it out of the collector's reach, so a full collection in the loop does not
        # walk the start-up heap (tens of ms with numba and numpy loaded).
        gc.freeze()
        # Real-time scheduling only where the loop keeps a wall-clock schedule: fast mode never
        # sleeps, and in lockstep a FIFO loop would only preempt the middleware threads that
        # bring the controller's answer.
        if cfg.realtime_priority and realtime:
            self.scheduling = request_fifo(cfg.realtime_priority)
            if self.scheduling.startswith("SCHED_FIFO") and cfg.realtime_priority > 1:
                n = raise_other_threads(cfg.realtime_priority - 1)
                self.scheduling += f" (+{n} I/O threads at {cfg.realtime_priority - 1})"
            log = self.get_logger().info if "FIFO" in self.scheduling.split("(")[0] else (
                self.get_logger().warning)
            log(f"loop thread scheduling: {self.scheduling}")
        self._wait_for_listeners()
        if lockstep:
            self._wait_for_controller()
        self._diagnostics_on_change()
        t_wall0 = time.monotonic_ns()
        self.pacer.start(at_ns=t_wall0)
        duration = cfg.duration
        warmup = cfg.statistics_warmup
        set_names: dict[tuple[int, ...], str] = {}  # friction per wheel -> RigState.friction_set
        held: list[RawBrakeCommand] = []  # lockstep: answers to frames not due yet
        seq_done = 0  # sequence of the last published frame
        self._set_name_cache = set_names
        while not stop.is_set():
            if realtime:
                slot = self.pacer.next_slot()
                woke = slot.woke_ns
                deadline = slot.deadline_ns
            else:
                woke = time.monotonic_ns()
                deadline = 0
            # --- commands and operator inputs, at the start of the frame --------------------
            self._take_commands()
            raws = self.mailbox.drain()
            if lockstep:
                # Apply exactly the answers up to frame (last frame - lag), in order; later
                # answers wait for their frame, so the run does not depend on timing.
                limit = seq_done - cfg.lockstep_lag
                raws = held + raws
                held = [r for r in raws if r.answers > limit]
                raws = [r for r in raws if r.answers <= limit]
            for raw in raws:
                arbiter.offer(
                    check_brake_command(
                        enable=raw.enable,
                        command_type=raw.command_type,
                        torque=raw.torque,
                        max_torque=cfg.max_brake_torque,
                    ),
                    now=t_prev,
                )
            torque = arbiter.torque_at(t_prev)
            if self._friction_requests or self._force_requests:
                self._apply_requests(t_prev)
            inputs = self.scenario.inputs_at(t_prev)
            inputs.brake_torque = torque.copy()
            if self._has_override:
                override = self._friction_override
                inputs.friction = np.where(override >= 0, override, inputs.friction)
            friction = inputs.friction
            key = tuple(friction.tolist())
            set_name = set_names.get(key)
            if set_name is None:
                self._friction_now[:] = friction
                set_name = set_names[key] = self._friction_set_name()
            if self._op_force_last_end > t_prev:
                active = self._op_force_end > t_prev
                extra = self._op_force * active[:, None]
                base = inputs.external_force
                inputs.external_force = extra if base is None else np.asarray(base) + extra
            # --- the frame ------------------------------------------------------------------
            t_model0 = time.monotonic_ns()
            out = model.advance(1, inputs)
            t_model1 = time.monotonic_ns()
            if not out.healthy:
                self.fault = out.fault or "model reported an unhealthy state"
                self.get_logger().error(
                    f"t={out.sim_time:.4f} s: numerical fault, integration stopped: {self.fault}"
                )
            seq = int(out.sequence) - base_seq
            stamp_ns = round(float(out.sim_time) * _NS)
            msgs.fill(
                out,
                stamp_ns=stamp_ns,
                dt=dt,
                friction=friction,
                friction_set=set_name,
            )
            # The state first: a controller woken by the joint state finds its pair waiting.
            self.pub_state.publish(msgs.state_payload())
            self.pub_joint.publish(msgs.joint_payload())
            published = time.monotonic_ns()
            i = seq % _PUBLISH_RING
            self._publish_ns[i] = published
            self._publish_seq[i] = seq
            if seq % cfg.contact_rate_divider == 0:
                self.pub_contacts.publish(msgs.fill_contacts(out, stamp_ns=stamp_ns))
            if self.pub_clock is not None:
                self.pub_clock.publish(msgs.fill_clock(stamp_ns))
            # --- timing of the frame --------------------------------------------------------
            phases = out.phase_ns
            now = time.monotonic_ns()
            lateness = now - deadline if realtime else 0
            total = now - woke
            overrun = total > period_ns
            self.pub_timing.publish(msgs.fill_timing(
                stamp_ns=stamp_ns, sequence=seq, steps=steps, period_ns=period_ns,
                overrun=overrun,
                int64_fields=(
                    woke, deadline, lateness,
                    phases.get("contact", 0), phases.get("couplings", 0), phases.get("mass", 0),
                    phases.get("integrator", 0), phases.get("output", 0) + (now - t_model1),
                    total,
                ),
            ))
            seq_done = seq
            self.frames += 1
            if t_prev >= warmup:
                self.stat_frames += 1
                if realtime and lateness > late_ns:
                    self.late_frames += 1
                if realtime and lateness > self.max_lateness_ns:
                    self.max_lateness_ns = lateness
                if overrun:
                    self.overruns += 1
                self._latency_on = True
            t_prev = float(out.sim_time)
            self.sim_time = t_prev
            self.loop_wall_s = (now - t_wall0) * 1e-9
            del t_model0
            if self.fault:
                self._diagnostics_on_change()
                return
            if duration > 0.0 and t_prev >= duration - 0.5 * dt:
                self.finished.set()
                self.get_logger().info(
                    f"run finished: {t_prev:.3f} s simulated in {self.loop_wall_s:.3f} s wall "
                    f"(real-time factor {t_prev / max(self.loop_wall_s, 1e-9):.2f}), "
                    f"{self.frames} frames, {self.late_frames} late"
                )
                self._publish_diagnostics()
                return
            # --- lockstep: wait for the controller's answer to this frame -------------------
            wait_for = seq - cfg.lockstep_lag
            if lockstep and wait_for >= 1 and wait_for % cfg.lockstep_divider == 0:
                answered = self._wait_for_answer(wait_for, cfg.lockstep_timeout)
                if stop.is_set():
                    break
                if not answered:
                    self.lockstep_timeouts += 1
                    arbiter.expire()
                self._lockstep_waiting_failed = not answered
            elif not realtime and seq % _YIELD_FRAMES == 0:
                # Let the I/O thread take the GIL: a loop that only lets go of it inside short
                # C calls (publish, take) takes it straight back, and the services starve.
                # Not every frame: each yield is a context switch (~75 us here).
                time.sleep(0)
            self._diagnostics_on_change()


def _default_friction_sets(model: Any) -> dict[int, str]:
    """Names of the sets the model maps DRY and WET to (its contact.dry_set / contact.wet_set)."""
    names: dict[int, str] = {}
    params = getattr(model, "parameters", None)
    keys = ((PlantFriction.DRY, "contact.dry_set"), (PlantFriction.WET, "contact.wet_set"))
    for cond, key in keys:
        try:
            names[int(cond)] = str(params.s(key))  # type: ignore[union-attr]
        except (AttributeError, KeyError, TypeError, ValueError):
            names[int(cond)] = cond.name.lower()
    return names


def main(args: list[str] | None = None) -> int:
    """Console script ``rig_sim_node``: configure, activate, run until SIGINT/SIGTERM."""
    dds_profile = use_project_profile()  # before rclpy.init: Fast DDS reads it at start-up
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = install_stop_handlers()
    # The loop thread must get the GIL back quickly after its sleep (default switch: 5 ms).
    sys.setswitchinterval(2e-4)
    logger = rclpy.logging.get_logger(NODE_NAME)
    node: RigSimNode | None = None
    executor: Any = None
    spin_thread: threading.Thread | None = None
    code = 0
    try:
        node = RigSimNode(dds_profile=dds_profile)
        logger.info(f"DDS profile: {dds_profile}")
        try:
            node.configure()
        except ConfigError as exc:
            logger.fatal(str(exc))
            return 2
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor()
        executor.add_node(node)

        def _spin() -> None:
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.1)

        spin_thread = threading.Thread(target=_spin, name="rig_sim_io", daemon=True)
        spin_thread.start()
        node.activate()
        assert node.cfg is not None
        exit_when_done = node.cfg.exit_when_done
        while not stop.wait(0.05):
            if exit_when_done and node.finished.is_set():
                break
            if not spin_thread.is_alive():
                logger.error("executor thread ended unexpectedly")
                code = 1
                break
        return code
    finally:
        stop.set()
        # The loop thread's join may take up to 5 s (deactivate); the teardown after it is
        # bounded, so a stuck middleware call ends the process with its stacks in the log.
        if node is not None:
            node.deactivate()
        with shutdown_deadline():
            if spin_thread is not None:
                spin_thread.join(2.0)
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
