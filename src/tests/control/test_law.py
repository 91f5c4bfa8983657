"""Unit tests of the slip control law (rig_core.control.law) against closed forms and an oracle."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

from rig_core.control import (
    FLAG_RATE_LIMITED,
    FLAG_SATURATED,
    FLAG_TRUSTED,
    AntiWindup,
    ControlError,
    LowSpeedAction,
    SlipController,
    SlipControllerConfig,
    slip_estimate,
)
from rig_core.control.law import _reference_step

R0 = 0.115
RR = 0.200
V = 5.56 / 3.6  # paper's braking speed [m/s]


def speeds_for(slip: float, v: float = V) -> tuple[np.ndarray, np.ndarray]:
    """Wheelset and roller angular speeds that give ``slip`` at surface speed ``v``."""
    omega = (1.0 - slip) * v / R0
    return np.array([omega, omega]), np.full(4, v / RR)


def open_loop(ctrl: SlipController, *, slip: float, ref: float, n: int, dt: float = 1e-3,
              braking: bool = True) -> np.ndarray:
    ws, rs = speeds_for(slip)
    return np.array([
        ctrl.step(dt=dt, wheelset_speed=ws, roller_speed=rs, slip_reference=[ref, ref],
                  braking=braking)[0]
        for _ in range(n)
    ])


def cfg(**kw: object) -> SlipControllerConfig:
    base: dict[str, object] = {"torque_max": 1e3, "torque_rate_limit": math.inf}
    base.update(kw)
    return SlipControllerConfig(**base)  # type: ignore[arg-type]


# --- slip estimate --------------------------------------------------------------------------
def test_slip_estimate_closed_form() -> None:
    for lam in (-0.05, 0.0, 0.1, 0.2, 0.9):
        omega = (1 - lam) * V / R0
        assert slip_estimate(omega, V, R0, 0.2) == pytest.approx(lam, abs=1e-14)


@pytest.mark.parametrize("v", [0.0, 1e-300, -1e-12, -V, 0.1999999, math.nan, math.inf])
def test_slip_estimate_not_trusted_below_threshold(v: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert math.isnan(slip_estimate(10.0, v, R0, 0.2))


def test_slip_estimate_nan_omega_and_threshold_edge() -> None:
    assert math.isnan(slip_estimate(math.nan, V, R0, 0.2))
    assert slip_estimate(0.0, 0.2, R0, 0.2) == 1.0  # exactly at the threshold: trusted


# --- lag, integral, step response -----------------------------------------------------------
@pytest.mark.parametrize("dt", [1e-3, 2.5e-4])
def test_lag_time_constant_exact_discretisation(dt: float) -> None:
    # P only, constant error: y(t) = kp e (1 - exp(-t / tau)) exactly at the samples
    # (zero-order-hold discretisation of the lag is exact for a held input).
    tau, kp, e = 0.02, 100.0, 0.1
    ctrl = SlipController(cfg(kp=kp, ki=0.0, lag_time_constant=tau))
    n = round(0.1 / dt)
    y = open_loop(ctrl, slip=0.1, ref=0.2, n=n, dt=dt)
    t = dt * np.arange(1, n + 1)
    np.testing.assert_allclose(y, kp * e * (1 - np.exp(-t / tau)), rtol=1e-12, atol=1e-12)
    k_tau = round(tau / dt) - 1
    assert y[k_tau] / (kp * e) == pytest.approx(1 - math.exp(-1), rel=1e-12)


def test_integral_ramp_and_pi_step_response() -> None:
    # I only, no lag: the output ramps with slope ki * e (forward Euler of the integral; the
    # output of step k uses the integral up to step k - 1).
    ki, e, dt = 500.0, 0.05, 1e-3
    ctrl = SlipController(cfg(kp=0.0, ki=ki, lag_time_constant=0.0))
    y = open_loop(ctrl, slip=0.15, ref=0.2, n=200)
    np.testing.assert_allclose(y, ki * e * dt * np.arange(200), rtol=1e-12, atol=1e-12)
    # PI with lag: continuous solution kp e (1 - exp(-t/tau)) + ki e (t - tau (1 - exp(-t/tau)))
    # with the discretisation error O(ki e dt).
    kp, tau = 80.0, 0.01
    ctrl = SlipController(cfg(kp=kp, ki=ki, lag_time_constant=tau))
    y = open_loop(ctrl, slip=0.15, ref=0.2, n=300)
    t = dt * np.arange(1, 301)
    g = 1 - np.exp(-t / tau)
    cont = kp * e * g + ki * e * (t - tau * g)
    assert np.max(np.abs(y - cont)) <= 1.01 * ki * e * dt


def test_kernel_matches_oracle_in_every_mode() -> None:
    rng = np.random.default_rng(7)
    for aw in AntiWindup:
        for low in LowSpeedAction:
            c = SlipControllerConfig(anti_windup=aw, low_speed_action=low, torque_max=15.0)
            ctrl = SlipController(c)
            state = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
            for k in range(600):
                v = rng.uniform(-0.1, 2.0) if k % 50 < 45 else 0.0
                ws = (1 - rng.uniform(-0.1, 0.5, 2)) * v / R0
                rs = np.full(4, v / RR) * rng.uniform(0.98, 1.02, 4)
                ref = [0.2, 0.1] if k % 200 else [math.nan, 0.1]
                braking = k % 300 > 10
                dt = float(rng.choice([1e-3, 5e-4, 2e-3]))
                got = ctrl.step(dt=dt, wheelset_speed=ws, roller_speed=rs, slip_reference=ref,
                                braking=braking)
                want = _reference_step(config=c, state=state, dt=dt, wheelset_speed=list(ws),
                                       roller_speed=list(rs), slip_reference=ref,
                                       braking=braking)
                np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def test_kernel_same_numbers_without_jit() -> None:
    script = textwrap.dedent(
        """
        import numpy as np
        from rig_core.control import SlipController, SlipControllerConfig
        c = SlipController(SlipControllerConfig(torque_max=12.0))
        out = []
        for k in range(400):
            v = 1.5 if k < 350 else 0.05
            ws = np.array([(1 - 0.05 - 1e-4 * k) * v / 0.115, (1 - 0.3) * v / 0.115])
            out.append(c.step(dt=1e-3, wheelset_speed=ws, roller_speed=np.full(4, v / 0.2),
                              slip_reference=[0.2, 0.1], braking=True))
        print(repr(np.array(out).tolist()))
        """
    )
    results = []
    for jit_off in ("0", "1"):
        env = {**os.environ, "NUMBA_DISABLE_JIT": jit_off}
        r = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        results.append(np.array(eval(r.stdout.strip().splitlines()[-1])))
    np.testing.assert_allclose(results[0], results[1], rtol=1e-13, atol=1e-13)
    assert results[0].max() > 1.0  # the run did brake


# --- limits ---------------------------------------------------------------------------------
def test_torque_limits_hold_for_any_error() -> None:
    c = SlipControllerConfig(torque_min=2.0, torque_max=15.0, torque_rate_limit=math.inf,
                             lag_time_constant=0.0)
    ctrl = SlipController(c)
    y = open_loop(ctrl, slip=0.0, ref=0.2, n=500)
    assert y.max() == 15.0 and ctrl.flags[0] & FLAG_SATURATED
    y = open_loop(ctrl, slip=0.9, ref=0.2, n=500)
    assert y.min() == 2.0 and y[-1] == 2.0  # torque_min while braking
    y = open_loop(ctrl, slip=0.9, ref=0.2, n=5, braking=False)
    assert y[-1] == 0.0  # released when braking stops


def test_rate_limit_bounds_every_step_and_sets_the_ramp() -> None:
    rate, dt = 400.0, 1e-3
    ctrl = SlipController(SlipControllerConfig(kp=1000.0, ki=0.0, torque_max=30.0,
                                               torque_rate_limit=rate, lag_time_constant=0.0,
                                               anti_windup=AntiWindup.CONDITIONAL))
    y = np.concatenate([[0.0], open_loop(ctrl, slip=0.0, ref=0.2, n=200)])
    steps = np.diff(y)
    assert np.all(np.abs(steps) <= rate * dt * (1 + 1e-12))
    # While far from the demand the ramp is exactly the rate limit, then it stops at the limit.
    np.testing.assert_allclose(steps[:70], rate * dt, rtol=1e-12)
    assert y[-1] == 30.0
    y2 = np.concatenate([[y[-1]], open_loop(ctrl, slip=0.0, ref=0.2, n=50, braking=False)])
    np.testing.assert_allclose(np.diff(y2)[:70], -rate * dt, rtol=1e-12)
    assert ctrl.flags[0] & FLAG_RATE_LIMITED


@pytest.mark.parametrize("aw", [AntiWindup.CONDITIONAL, AntiWindup.BACK_CALCULATION])
def test_anti_windup_leaves_saturation_at_once(aw: AntiWindup) -> None:
    # 2 s of a positive error with the output pinned at torque_max, then a negative error:
    # with anti-windup the output leaves the limit within a few steps; without it the
    # integrator needs (accumulated excess) / (ki |e|) seconds to unwind.
    def leave_time(mode: AntiWindup) -> float:
        c = SlipControllerConfig(kp=100.0, ki=1000.0, torque_max=15.0, anti_windup=mode)
        ctrl = SlipController(c)
        open_loop(ctrl, slip=0.0, ref=0.2, n=2000)
        y = open_loop(ctrl, slip=0.25, ref=0.2, n=3000)
        below = np.nonzero(y < 15.0 - 1e-9)[0]
        return (below[0] + 1) * 1e-3 if below.size else math.inf

    t_aw, t_none = leave_time(aw), leave_time(AntiWindup.NONE)
    assert t_aw <= 0.005
    # Without protection: I ~ ki * 0.2 * 2 s = 400 N m, unwound at ki * 0.05 = 50 N m/s.
    assert t_none > 2.0


# --- zero speed -----------------------------------------------------------------------------
def test_zero_speed_releases_without_blow_up() -> None:
    ctrl = SlipController(SlipControllerConfig(low_speed_action=LowSpeedAction.RELEASE))
    y = open_loop(ctrl, slip=0.0, ref=0.2, n=300)
    assert y[-1] > 5.0
    torques = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for v in np.linspace(V, 0.0, 200).tolist() + [0.0] * 200 + [-0.1] * 10:
            ws = np.array([0.9 * v / R0] * 2)
            torques.append(ctrl.step(dt=1e-3, wheelset_speed=ws, roller_speed=np.full(4, v / RR),
                                     slip_reference=[0.2, 0.2], braking=True)[0])
    torques_a = np.array(torques)
    assert np.all(np.isfinite(torques_a))
    assert 0.0 <= torques_a[-1] < 1e-4  # decays through the lag towards zero
    assert math.isnan(ctrl.slip_estimate[0]) and not ctrl.flags[0] & FLAG_TRUSTED
    np.testing.assert_array_equal(ctrl.integrator, [0.0, 0.0])


def test_zero_speed_hold_keeps_the_torque() -> None:
    ctrl = SlipController(SlipControllerConfig(low_speed_action=LowSpeedAction.HOLD))
    y = open_loop(ctrl, slip=0.19, ref=0.2, n=400)
    integ = ctrl.integrator
    for _ in range(300):
        t = ctrl.step(dt=1e-3, wheelset_speed=[0.0, 0.0], roller_speed=np.zeros(4),
                      slip_reference=[0.2, 0.2], braking=True)
    # The demand is held; the output converges to it through the lag (demand == y at rest).
    assert t[0] == pytest.approx(ctrl.step(dt=1e-3, wheelset_speed=[0.0, 0.0],
                                           roller_speed=np.zeros(4),
                                           slip_reference=[0.2, 0.2], braking=True)[0])
    assert abs(t[0] - y[-1]) < 0.05 * y[-1] + 0.5
    np.testing.assert_array_equal(ctrl.integrator, integ)


def test_step_rejects_bad_arguments() -> None:
    ctrl = SlipController(SlipControllerConfig())
    for dt in (0.0, -1e-3, math.nan):
        with pytest.raises(ControlError, match="dt"):
            ctrl.step(dt=dt, wheelset_speed=[0, 0], roller_speed=[0] * 4,
                      slip_reference=[0.2, 0.2], braking=True)
    with pytest.raises(ControlError, match="shape"):
        ctrl.step(dt=1e-3, wheelset_speed=[0, 0, 0], roller_speed=[0] * 4,
                  slip_reference=[0.2, 0.2], braking=True)
    for bad in (5.0, np.zeros((2, 2)), ["a", "b"]):  # a scalar must not broadcast
        with pytest.raises(ControlError, match=r"shapes wheelset_speed"):
            ctrl.step(dt=1e-3, wheelset_speed=bad, roller_speed=[0] * 4,
                      slip_reference=[0.2, 0.2], braking=True)
    # lists and arrays give the same torque
    a = SlipController(SlipControllerConfig())
    b = SlipController(SlipControllerConfig())
    args = {"dt": 1e-3, "braking": True}
    ta = a.step(wheelset_speed=[9.0, 9.5], roller_speed=[8.0] * 4, slip_reference=[0.1, 0.2],
                **args)
    tb = b.step(wheelset_speed=np.array([9.0, 9.5]), roller_speed=np.full(4, 8.0),
                slip_reference=np.array([0.1, 0.2]), **args)
    np.testing.assert_array_equal(ta, tb)


def test_warm_up_leaves_the_controller_as_new() -> None:
    from rig_core.control import SlipController, SlipControllerConfig

    controller = SlipController(SlipControllerConfig())
    controller.warm_up()
    assert np.all(controller.torque == 0.0)
    assert np.all(controller.integrator == 0.0)
    assert np.all(np.isnan(controller.slip_estimate))
