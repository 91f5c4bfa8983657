"""The brake controller node: PI slip control of both wheelsets over the rig topics.

Subscribes only to what a real rig publishes too (docs/interfaces.md):
    /rig/joint_states   control input (wheelset and roller angular speeds), stream QoS;
    /rig/state          only the sequence number and the health flag, paired by header.stamp;
    /rig/friction_condition  operator command, latched: picks the slip reference;
    ~/enable (std_msgs/Bool)  operator command: start (true) or stop (false) braking.
Publishes:
    /rig/brake_command  one per joint state received, header.stamp = the state's stamp,
                        state_sequence of the paired RigState (0 if none), the torques, the
                        slip references and the callback's compute time;
    /diagnostics        status "brake_controller: control" at diagnostics_period and on
                        every change of level.

The control law is rig_core.control (ROS-free); this node parses, calls it and publishes.

Threads: the **control thread** (the process's main thread) waits on the joint-state reader
itself (rig_tools.raw_io: no executor wake-up per sample), reads the few fields it needs from
the serialized sample, takes the RigStates received meanwhile, runs the law and publishes the
command as a preallocated serialized image. An **executor thread** serves the low-rate rest:
the watchdog and diagnostics timers, the parameter services, the friction and enable topics.
One lock keeps the two from interleaving on the controller's state.
"""

from __future__ import annotations

import gc
import math
import sys
import threading
import time
from collections import OrderedDict
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rig_tools.cdr import LayoutReader, MessageImage
from rig_tools.contract import (
    BRAKE_COMMAND,
    COMMAND_QOS,
    DIAGNOSTICS,
    FRICTION_CONDITION,
    JOINT_NAMES,
    JOINT_STATES,
    LATCHED_QOS,
    RIG_STATE,
    ROLLER_JOINTS,
    STREAM_QOS,
    WHEELSET_JOINTS,
    ns_to_stamp,
    writer_qos,
)
from rig_tools.node_main import run_node, spin_until_stopped
from rig_tools.params import (
    ConfigError,
    declare_bool,
    declare_float,
    declare_int,
    declare_str,
)
from rig_tools.raw_io import RawIo
from rig_tools.realtime import raise_other_threads, request_fifo
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from rig_core.control import (
    FLAG_TRUSTED,
    AntiWindup,
    BrakeTrigger,
    ControlConfigError,
    FrictionReference,
    LowSpeedAction,
    SlipController,
    SlipControllerConfig,
)
from rig_core.plant import FrictionCondition as Condition
from rig_msgs.msg import BrakeCommand, FrictionCondition, RigState
from rig_tools import cdr
from rig_tools import diagnostics as diag

NODE_NAME = "brake_controller"
STATUS_NAME = f"{NODE_NAME}: control"
#: Relative topic of the start/stop command: /brake_controller/enable by default.
ENABLE_TOPIC = "~/enable"
SAFE_OUTPUTS = ("release", "hold")
# Levels as ints (diagnostic_msgs gives bytes constants; rig_tools.diagnostics.status takes ints).
OK, WARN, ERROR = 0, 1, 2
_STATE_CACHE = 256  # RigState stamps kept for pairing
_STATES_GONE_NS = 500_000_000  # no RigState for 0.5 s: answer at once, state_sequence 0


class _CommandImage:
    """A serialized BrakeCommand with the header frame id of the joint states it answers."""

    def __init__(self, frame_id: str) -> None:
        msg = BrakeCommand()
        msg.header.frame_id = frame_id
        self.image = MessageImage(msg)
        view = self.image.view
        self.state_sequence = view("state_sequence")
        self.enable, self.command_type = view("enable"), view("command_type")
        self.torque, self.slip_reference = view("torque"), view("slip_reference")
        self.compute_time_ns = view("compute_time_ns")


class BrakeControllerNode(Node):
    """PI slip brake controller; parameters validated before anything is published."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        self._read_parameters()
        self._controller = SlipController(self._config)
        self._controller.warm_up()  # compile before the first joint state, not on it
        self._pub = self.create_publisher(BrakeCommand, BRAKE_COMMAND, writer_qos(BRAKE_COMMAND))
        self._diag_pub = self.create_publisher(
            diag.DiagnosticArray, DIAGNOSTICS, COMMAND_QOS
        )
        self._io = RawIo(self)
        self._joint_reader = self._io.reader(JointState, JOINT_STATES, STREAM_QOS)
        self._state_reader = self._io.reader(RigState, RIG_STATE, STREAM_QOS)
        self._joint_wait = self._io.wait_on([self._joint_reader])
        self._state_wait = self._io.wait_on([self._state_reader])
        self._joint_fields = LayoutReader(JointState, ["velocity"], check_strings=True)
        self._state_fields = LayoutReader(RigState, ["sequence", "healthy"])
        self._images: dict[str, _CommandImage] = {}
        self._image: _CommandImage | None = None
        self._joint_layouts = 0
        self.lock = threading.Lock()  # control thread against executor callbacks
        self.create_subscription(
            FrictionCondition, FRICTION_CONDITION, self._on_friction, LATCHED_QOS
        )
        self.create_subscription(Bool, ENABLE_TOPIC, self._on_enable, COMMAND_QOS)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._states: OrderedDict[int, tuple[int, bool]] = OrderedDict()
        self._last_state_rx_ns: int | None = None  # monotonic receipt of the last RigState
        self._index: tuple[list[int], list[int]] | None = None
        self._index_names: tuple[str, ...] = ()
        self._last_stamp_ns: int | None = None
        self._last_input_ns: int | None = None  # monotonic time of the last joint state
        self._plant_healthy = True
        self._input_state = "waiting"  # waiting | ok | invalid | stale | plant_fault
        self._input_detail = f"waiting for {JOINT_STATES}"
        self._level = WARN
        self._counts = {"commands": 0, "invalid_inputs": 0, "stale_events": 0, "unpaired": 0}
        self._compute_ns_max = 0
        self._compute_ns_last = 0
        self._last_ref: tuple[float, ...] = (math.nan, math.nan)
        self._last_diag_ns = 0
        self._last_tick_ns = time.monotonic_ns()
        self.create_timer(self._watchdog_period, self._on_watchdog)
        self.get_logger().info(
            f"ready: kp={self._config.kp:g} ki={self._config.ki:g} "
            f"tau={self._config.lag_time_constant:g}s torque_max={self._config.torque_max:g}N m "
            f"refs wet/dry={self._ref_values[0]:g}/{self._ref_values[1]:g} "
            f"braking={self._trigger.braking} start_speed={self._trigger.start_speed:g}m/s "
            f"safe_output={self._safe_output}"
        )

    # --- parameters ----------------------------------------------------------------------
    def _read_parameters(self) -> None:
        d = SlipControllerConfig()
        f = declare_float
        values: dict[str, Any] = {
            "kp": f(self, "kp", d.kp, "proportional gain [N m per unit slip]",
                    low=0.0, high=1e5),
            "ki": f(self, "ki", d.ki, "integral gain [N m per unit slip per s]",
                    low=0.0, high=1e6),
            "lag_time_constant": f(self, "lag_time_constant", d.lag_time_constant,
                                   "first-order lag on the torque command [s] (0: none)",
                                   low=0.0, high=10.0),
            "torque_min": f(self, "torque_min", d.torque_min,
                            "lowest brake torque while braking [N m]", low=0.0, high=1e4),
            "torque_max": f(self, "torque_max", d.torque_max,
                            "highest brake torque [N m]", low=1e-6, high=1e4),
            "torque_rate_limit": f(self, "torque_rate_limit", d.torque_rate_limit,
                                   "largest torque change per second [N m/s]",
                                   low=1e-6, high=1e9),
            "min_speed": f(self, "min_speed", d.min_speed,
                           "roller surface speed below which the slip estimate is not "
                           "trusted [m/s]", low=1e-6, high=100.0),
            "tracking_time_constant": f(self, "tracking_time_constant",
                                        d.tracking_time_constant,
                                        "back-calculation anti-windup time constant [s]",
                                        low=1e-6, high=10.0),
            "nominal_wheel_radius": f(self, "nominal_wheel_radius", d.nominal_wheel_radius,
                                      "nominal rolling radius r0 of the slip estimate [m]",
                                      low=1e-3, high=2.0),
            "roller_radius": f(self, "roller_radius", d.roller_radius,
                               "roller radius: v = roller angular speed * radius [m]",
                               low=1e-3, high=5.0),
        }
        values["anti_windup"] = declare_str(
            self, "anti_windup", d.anti_windup.name.lower(),
            "anti-windup: conditional (clamping) or back_calculation",
            choices=[m.name.lower() for m in AntiWindup if m is not AntiWindup.NONE],
        )
        values["low_speed_action"] = declare_str(
            self, "low_speed_action", d.low_speed_action.name.lower(),
            "below min_speed: release (torque to zero) or hold (keep the torque)",
            choices=[m.name.lower() for m in LowSpeedAction],
        )
        refs = (
            f(self, "slip_reference_wet", 0.2, "slip reference, wet condition [-] (paper: 0.2)",
              low=1e-3, high=0.99),
            f(self, "slip_reference_dry", 0.1, "slip reference, dry condition [-] (paper: 0.1)",
              low=1e-3, high=0.99),
            f(self, "slip_reference_custom", 0.1,
              "slip reference, CUSTOM condition without an override [-]", low=1e-3, high=0.99),
        )
        initial = declare_str(self, "initial_friction_condition", "dry",
                              "friction condition assumed until /rig/friction_condition "
                              "says otherwise", choices=["dry", "wet"])
        brake_on_start = declare_bool(self, "brake_on_start", False,
                                      "brake from the first joint state on")
        start_speed = f(self, "brake_start_speed", 0.0,
                        "roller surface speed that starts braking [m/s] (0: only by command; "
                        "paper: 5.56 km/h = 1.5444 m/s)", low=0.0, high=100.0)
        start_tol = f(self, "brake_start_tolerance", 0.02,
                      "half-width of the start speed band [m/s]", low=0.0, high=10.0)
        self._safe_output = declare_str(self, "safe_output", "release",
                                        "output on stale or invalid input: release or hold",
                                        choices=list(SAFE_OUTPUTS))
        self._input_timeout = f(self, "input_timeout", 0.2,
                                "no joint state for this long -> stale, safe output [s]",
                                low=1e-3, high=60.0)
        self._period = f(self, "control_period", 0.001,
                         "nominal frame period, used when the stamps give no step [s]",
                         low=1e-5, high=1.0)
        self._pairing_timeout = f(self, "state_pairing_timeout", 0.005,
                                  "how long a command waits for its RigState [s]",
                                  low=0.0, high=1.0)
        self._realtime_priority = declare_int(
            self, "realtime_priority", 0,
            "SCHED_FIFO priority of the control thread (0: normal scheduling; needs "
            "CAP_SYS_NICE or an rtprio limit, else a warning)", low=0, high=99,
        )
        self._wait_spin = f(self, "wait_spin", 0.0,
                            "poll for the next joint state this long [s] before blocking "
                            "(saves a thread wake-up per sample for up to that much CPU per "
                            "sample: for lockstep runs; 0: block at once)",
                            low=0.0, high=0.1)
        self._scheduling = "normal"
        self._diag_period = f(self, "diagnostics_period", 1.0,
                              "period of the diagnostics status [s]", low=0.01, high=60.0)
        self._watchdog_period = min(0.02, self._input_timeout / 2.0)
        try:
            self._config = SlipControllerConfig.from_mapping(values)
            self._reference = FrictionReference(
                wet=refs[0], dry=refs[1], custom=refs[2],
                initial=Condition.WET if initial == "wet" else Condition.DRY,
            )
            self._trigger = BrakeTrigger(
                start_speed=start_speed, tolerance=start_tol, braking=brake_on_start
            )
        except ControlConfigError as exc:
            raise ConfigError(f"parameter {exc}") from exc
        self._ref_values = refs

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Run-time changes: the slip references and braking on/off; the rest is fixed."""
        with self.lock:
            return self._set_parameters_locked(params)

    def _set_parameters_locked(self, params: list[Parameter]) -> SetParametersResult:
        refs = dict(zip(("slip_reference_wet", "slip_reference_dry", "slip_reference_custom"),
                        self._ref_values, strict=True))
        braking: bool | None = None
        for p in params:
            if p.name in refs:
                refs[p.name] = float(p.value)
            elif p.name == "brake_on_start":
                braking = bool(p.value)
            else:
                return SetParametersResult(
                    successful=False,
                    reason=f"{p.name} cannot change at run time (only slip_reference_* and "
                    "brake_on_start)",
                )
        try:
            new_ref = FrictionReference(
                wet=refs["slip_reference_wet"], dry=refs["slip_reference_dry"],
                custom=refs["slip_reference_custom"],
            )
        except ControlConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        # Keep the current per-wheel conditions under the new values.
        for wheel, cond in enumerate(self._reference.conditions):
            new_ref.apply(wheel=wheel, condition=cond)
        self._reference = new_ref
        self._ref_values = (refs["slip_reference_wet"], refs["slip_reference_dry"],
                            refs["slip_reference_custom"])
        if braking is not None:
            self._set_braking(braking, source="parameter brake_on_start")
        return SetParametersResult(successful=True)

    # --- inputs --------------------------------------------------------------------------
    def _on_friction(self, msg: FrictionCondition) -> None:
        with self.lock:
            self._on_friction_locked(msg)

    def _on_friction_locked(self, msg: FrictionCondition) -> None:
        try:
            self._reference.apply(
                wheel=int(msg.wheel), condition=int(msg.condition),
                override=float(msg.slip_reference),
            )
        except ControlConfigError as exc:
            self.get_logger().warning(f"ignored {FRICTION_CONDITION}: {exc}")
            return
        self.get_logger().info(
            f"friction condition wheel {msg.wheel} -> {Condition(msg.condition).name}; "
            f"slip references {self._reference.wheelset_references().tolist()}"
        )

    def _on_enable(self, msg: Bool) -> None:
        with self.lock:
            self._on_enable_locked(msg)

    def _on_enable_locked(self, msg: Bool) -> None:
        self._set_braking(bool(msg.data), source=ENABLE_TOPIC)

    def _set_braking(self, on: bool, *, source: str) -> None:
        if on != self._trigger.braking:
            self.get_logger().info(f"braking {'on' if on else 'off'} ({source})")
        self._trigger.command(on)
        if on:
            self._trigger.rearm()

    # --- the control thread ----------------------------------------------------------------
    def control_loop(self, stop: threading.Event) -> None:
        """Answer every joint state until ``stop`` is set (the control thread's whole life)."""
        gc.freeze()  # the start-up heap stays: a full collection need not walk it
        if self._realtime_priority:
            self._scheduling = request_fifo(self._realtime_priority)
            if self._scheduling.startswith("SCHED_FIFO") and self._realtime_priority > 1:
                # the executor and the middleware threads just below: a lock or the GIL they
                # hold is released as soon as possible
                n = raise_other_threads(self._realtime_priority - 1)
                self._scheduling += f" (+{n} I/O threads at {self._realtime_priority - 1})"
            self.get_logger().info(f"control thread scheduling: {self._scheduling}")
        while not stop.is_set():
            if not self._joint_wait.wait(0.1, spin_s=self._wait_spin):
                continue
            for data, _received in self._joint_reader.take():
                with self.lock:
                    self._take_states()
                    stamp_ns = self._on_joint_state(data)
                self._pair_and_publish(stamp_ns)

    def _take_states(self) -> None:
        """File the RigStates received since the last call (sequence and health by stamp)."""
        for data, _received in self._state_reader.take():
            sequence, healthy = self._state_fields.read(data)
            self._states[cdr.stamp_ns(data)] = (sequence, bool(healthy))
            if len(self._states) > _STATE_CACHE:
                self._states.popitem(last=False)
            self._plant_healthy = bool(healthy)
            self._last_state_rx_ns = time.monotonic_ns()

    def _joint_index(self, names: list[str]) -> tuple[list[int], list[int]] | None:
        try:
            return (
                [names.index(j) for j in WHEELSET_JOINTS],
                [names.index(j) for j in ROLLER_JOINTS],
            )
        except ValueError:
            return None

    def _on_joint_state(self, data: bytes) -> int:
        """Compute the answer to one serialized joint state into the command image; returns
        the stamp [ns] it answers."""
        t0 = time.perf_counter_ns()
        stamp_ns = cdr.stamp_ns(data)
        self._last_input_ns = time.monotonic_ns()
        fields = self._joint_fields
        (vel,) = fields.read(data)
        if fields.relayouts != self._joint_layouts:  # new names or frame id: index them once
            self._joint_layouts = fields.relayouts
            msg = fields.message
            self._index = self._joint_index(list(msg.name))
            self._index_names = tuple(msg.name)
            frame_id = str(msg.header.frame_id)
            if frame_id not in self._images:
                self._images[frame_id] = _CommandImage(frame_id)
            self._image = self._images[frame_id]
        image = self._image
        assert image is not None
        index = self._index
        problem = ""
        if index is None:
            problem = (
                f"joint state lacks joints {list(JOINT_NAMES)} (has {list(self._index_names)})"
            )
        elif len(vel) != len(self._index_names):
            problem = (
                f"joint state has {len(vel)} velocities for {len(self._index_names)} joints"
            )
        else:
            # plain floats: numpy on 2 or 4 values costs microseconds per call at 1 kHz
            speeds = vel.tolist()
            ws = [speeds[i] for i in index[0]]
            rs = [speeds[i] for i in index[1]]
            if not all(map(math.isfinite, ws)) or not all(map(math.isfinite, rs)):
                problem = "joint state velocities not finite (NaN or infinite)"
        image.image.set_stamp(stamp_ns)
        if problem or not self._plant_healthy:
            self._counts["invalid_inputs"] += 1
            self._set_input_state("invalid" if problem else "plant_fault",
                                  problem or f"{RIG_STATE} reports the plant unhealthy")
            enable, command_type, safe_torque = self._safe_values()
            image.enable[0], image.command_type[0] = enable, command_type
            image.torque[:] = safe_torque
            image.slip_reference[:] = math.nan
            self._last_stamp_ns = None
        else:
            dt = self._period
            if self._last_stamp_ns is not None:
                step = (stamp_ns - self._last_stamp_ns) * 1e-9
                if 0.0 < step <= self._input_timeout:
                    dt = step
            self._last_stamp_ns = stamp_ns
            v = sum(rs) / len(rs) * self._config.roller_radius
            braking = self._trigger.update(v)
            refs = self._reference.wheelset_reference_values
            torque = self._controller.step(
                dt=dt, wheelset_speed=ws, roller_speed=rs, slip_reference=refs, braking=braking
            )
            image.enable[0] = braking
            if braking:
                image.command_type[0] = BrakeCommand.TYPE_TORQUE
                image.torque[:] = torque
                image.slip_reference[:] = refs
            else:
                # The rig releases at once on RELEASE; the law restarts from zero to match.
                self._controller.reset()
                image.command_type[0] = BrakeCommand.TYPE_RELEASE
                image.torque[:] = 0.0
                image.slip_reference[:] = math.nan
            self._last_ref = refs
            if self._input_state != "ok":
                self._set_input_state("ok", "valid input")
        elapsed = time.perf_counter_ns() - t0
        image.compute_time_ns[0] = min(elapsed, 2**32 - 1)
        self._compute_ns_last = elapsed
        self._compute_ns_max = max(self._compute_ns_max, elapsed)
        return stamp_ns

    def _pair_and_publish(self, stamp_ns: int) -> None:
        """Publish the command image with the sequence of the RigState of ``stamp_ns``; waits
        for that state at most state_pairing_timeout (outside the lock), then sends 0."""
        state = self._states.get(stamp_ns)
        waited = False
        if state is None and self._pairing_timeout > 0.0 and self._states_flowing():
            waited = True
            deadline = time.monotonic() + self._pairing_timeout
            while state is None:
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    break
                self._state_wait.wait(remaining)
                with self.lock:
                    self._take_states()
                state = self._states.get(stamp_ns)
        image = self._image
        assert image is not None
        with self.lock:
            image.state_sequence[0] = 0 if state is None else state[0]
            if state is None and waited:
                self._counts["unpaired"] += 1
            self._pub.publish(image.image.payload())
            self._counts["commands"] += 1

    def _states_flowing(self) -> bool:
        """Whether RigStates arrive at all (else commands go out unpaired at once)."""
        return (
            self._last_state_rx_ns is not None
            and time.monotonic_ns() - self._last_state_rx_ns < _STATES_GONE_NS
        )

    def _safe_values(self) -> tuple[bool, int, tuple[float, float]]:
        """The configured safe output (enable, command type, torques): release (zero torque,
        law reset) or hold (the last torque)."""
        if self._safe_output == "release":
            self._controller.reset()
            return False, BrakeCommand.TYPE_RELEASE, (0.0, 0.0)
        torque = self._controller.torque
        return True, BrakeCommand.TYPE_HOLD, (float(torque[0]), float(torque[1]))

    def _fill_safe(self, cmd: BrakeCommand) -> None:
        cmd.enable, cmd.command_type, torque = self._safe_values()
        cmd.torque = list(torque)
        cmd.slip_reference = [math.nan, math.nan]

    def _publish(self, cmd: BrakeCommand) -> None:
        self._pub.publish(cmd)
        self._counts["commands"] += 1

    def destroy_node(self) -> None:
        self._io.destroy()
        super().destroy_node()

    # --- watchdog and diagnostics --------------------------------------------------------
    def _on_watchdog(self) -> None:
        with self.lock:
            self._watchdog_tick()

    def _watchdog_tick(self) -> None:
        now = time.monotonic_ns()
        # A late tick means this process was starved: joint states may be queued unread, so
        # no stale verdict on this tick (it would be a false alarm that resets the law).
        late_ns = (self._watchdog_period + self._input_timeout / 2) * 1e9
        on_time = now - self._last_tick_ns <= late_ns
        self._last_tick_ns = now
        if (
            on_time
            and self._last_input_ns is not None
            and now - self._last_input_ns > self._input_timeout * 1e9
        ):
            if self._input_state != "stale":
                self._counts["stale_events"] += 1
                self._set_input_state(
                    "stale", f"no {JOINT_STATES} for more than {self._input_timeout:g} s"
                )
                self._last_stamp_ns = None
            cmd = BrakeCommand()
            ns_to_stamp(self.get_clock().now().nanoseconds, cmd.header.stamp)
            self._fill_safe(cmd)
            self._publish(cmd)
        if now - self._last_diag_ns >= self._diag_period * 1e9:
            self._publish_diagnostics()

    def _set_input_state(self, state: str, detail: str) -> None:
        self._input_state = state
        self._input_detail = detail
        level = {"ok": OK, "waiting": WARN, "stale": WARN}.get(state, ERROR)
        if state != "ok":
            self.get_logger().warning(f"{state}: {detail}; safe output {self._safe_output}")
        else:
            self.get_logger().info("input valid again")
        if level != self._level:
            self._level = level
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        self._last_diag_ns = time.monotonic_ns()
        c = self._controller
        slip = c.slip_estimate
        trusted = [bool(fl & FLAG_TRUSTED) for fl in c.flags]
        message = self._input_detail
        if self._input_state == "ok" and self._trigger.braking and not all(trusted):
            message = "braking; speed below min_speed, slip estimate not trusted"
        elif self._input_state == "ok":
            message = "braking" if self._trigger.braking else "idle (not braking)"
        values: dict[str, object] = {
            "input": self._input_state,
            "braking": self._trigger.braking,
            "safe_output": self._safe_output,
            "torque_front": float(c.torque[0]),
            "torque_rear": float(c.torque[1]),
            "slip_estimate_front": float(slip[0]),
            "slip_estimate_rear": float(slip[1]),
            "slip_reference_front": float(self._last_ref[0]),
            "slip_reference_rear": float(self._last_ref[1]),
            "compute_time_last_ns": self._compute_ns_last,
            "compute_time_max_ns": self._compute_ns_max,
            "scheduling": self._scheduling,
            **self._counts,
        }
        status: DiagnosticStatus = diag.status(STATUS_NAME, self._level, message, values)
        self._diag_pub.publish(diag.array(self.get_clock().now().to_msg(), status))


def _control(node: BrakeControllerNode, stop: threading.Event) -> int:
    from rclpy.experimental import EventsExecutor

    # The control thread must get the GIL back quickly from the executor thread (default 5 ms).
    sys.setswitchinterval(5e-4)
    executor = EventsExecutor()
    io_thread = threading.Thread(
        target=spin_until_stopped, args=(node,), kwargs={"stop": stop, "executor": executor},
        name="executor", daemon=True,
    )
    io_thread.start()
    try:
        node.control_loop(stop)
    finally:
        stop.set()
        io_thread.join(2.0)
        executor.shutdown()
    return 0


def main(args: list[str] | None = None) -> int:
    """``ros2 run rig_brake brake_controller [--ros-args --params-file FILE]``.

    SIGINT and SIGTERM end the spin loop through a stop event (rig_tools.node_main), then the
    node is destroyed and the context shut down; exit code 0. A bad parameter: one line, 2.
    """
    return run_node(NODE_NAME, args, BrakeControllerNode, _control)


if __name__ == "__main__":
    sys.exit(main())
