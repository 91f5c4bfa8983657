"""Benchmark of the multibody model: real-time factor per variant, phase breakdown, start times.

Prints human-readable lines, then ONE JSON object on the last line:
  rtf_rt, rtf_full      simulated s per wall-clock s, one core, braking scenario at 5.56 km/h
                        (the stiffest supported case) with per-frame recording (batch ``run``)
  rtf_rt_35, rtf_full_35   same at 35 km/h (lateral 850 N scenario)
  rtf_*_cpu             the same figures on thread CPU time (less sensitive to other load)
  advance_us_rt, advance_us_full   wall time of one ``advance(1, inputs)`` call [us] (the
                        node's per-frame path: validation, kernel call, FrameOutput)
  phase_ns_rt, phase_ns_full   sampled per-frame compute time per phase [ns]
  cold_start_s          import + model build + first frame in a fresh process with empty numba
                        and contact-table caches
  warm_start_s          same with both caches present (best of two runs)
  load_avg_start, load_avg_end   1-minute load average of the machine (os.getloadavg)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

_START = """
import time; t0 = time.perf_counter()
from rig_core.model import RigModel, load_scenario
sc = load_scenario("braking"); m = RigModel(variant="realtime", scenario=sc)
m.advance(1, sc.inputs_at(0.0)); print(time.perf_counter() - t0)
"""


def _start_time(cache_dir: str) -> float:
    env = dict(
        os.environ,
        NUMBA_CACHE_DIR=cache_dir,
        RIG_CORE_CONTACT_CACHE_DIR=os.path.join(cache_dir, "contact_tables"),
    )
    r = subprocess.run(
        [sys.executable, "-c", _START],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return float(r.stdout.strip().splitlines()[-1])


def _rtf(variant: str, scenario: str, seconds: float) -> tuple[float, float, dict[str, int]]:
    """(wall RTF, CPU RTF, phase_ns) of a batch run, best of 3."""
    from rig_core.model import RigModel, load_scenario

    sc = load_scenario(scenario)
    m = RigModel(variant=variant, scenario=sc)  # type: ignore[arg-type]
    n = int(seconds * 1000)
    inp, rows = m.scenario_inputs(sc, 0, n)
    m.run(inp[:10], rows[:10])  # warm-up (compiled already; touch the caches)
    best = float("inf")
    best_cpu = float("inf")
    for _ in range(3):
        m.reset()
        t0 = time.perf_counter()
        c0 = time.thread_time()
        m.run(inp, rows)
        best_cpu = min(best_cpu, time.thread_time() - c0)
        best = min(best, time.perf_counter() - t0)
    return n * 1e-3 / best, n * 1e-3 / best_cpu, dict(m._phase_ns)


def _advance_us(variant: str, n: int = 2000) -> float:
    """Mean wall time of advance(1) over n frames [us], best of 3 passes."""
    from rig_core.model import RigModel, load_scenario

    sc = load_scenario("lateral_850_front")
    m = RigModel(variant=variant, scenario=sc)  # type: ignore[arg-type]
    u = sc.inputs_at(0.0)
    m.advance(1, u)
    best = float("inf")
    for _ in range(3):
        m.reset()
        t0 = time.perf_counter()
        for _ in range(n):
            m.advance(1, u)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6


def main() -> int:
    """Run the benchmark; print lines and the JSON summary last."""
    load0 = os.getloadavg()[0]
    res: dict[str, object] = {}
    # speed first, start times last: the cold start's compile burst slows the next seconds
    for variant, key in (("realtime", "rt"), ("full", "full")):
        secs = 2.0 if variant == "realtime" else 1.0
        rtf, rtf_cpu, ph = _rtf(variant, "braking", secs)
        rtf35, rtf35_cpu, _ = _rtf(variant, "lateral_850_front", secs)
        adv = _advance_us(variant)
        res[f"rtf_{key}"] = round(rtf, 2)
        res[f"rtf_{key}_35"] = round(rtf35, 2)
        res[f"rtf_{key}_cpu"] = round(rtf_cpu, 2)
        res[f"rtf_{key}_35_cpu"] = round(rtf35_cpu, 2)
        res[f"advance_us_{key}"] = round(adv, 1)
        res[f"phase_ns_{key}"] = ph
        print(
            f"{variant:8s} RTF braking {rtf:7.1f} (cpu {rtf_cpu:7.1f})  RTF 35 km/h {rtf35:7.1f} "
            f"(cpu {rtf35_cpu:7.1f})  advance(1) {adv:6.1f} us  phases [ns] {ph}"
        )
    with tempfile.TemporaryDirectory() as tmp:
        cold = _start_time(tmp)
        warm = min(_start_time(tmp), _start_time(tmp))
    res["cold_start_s"] = round(cold, 3)
    res["warm_start_s"] = round(warm, 3)
    print(f"cold start {cold:.2f} s, warm start {warm:.2f} s")
    res["load_avg_start"] = round(load0, 2)
    res["load_avg_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
