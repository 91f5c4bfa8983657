"""Benchmark of the multibody model: real-time factor per variant, phase breakdown, start times.

Prints human-readable lines, then ONE JSON object on the last line:
  rtf_rt, rtf_full      simulated s per wall-clock s, one core, braking scenario at 5.56 km/h
                        (the stiffest supported case) with per-frame recording
  rtf_rt_35, rtf_full_35   same at 35 km/h (lateral 850 N scenario)
  phase_ns_rt, phase_ns_full   sampled per-frame compute time per phase [ns]
  cold_start_s          import + model build + first frame in a fresh process with an empty cache
  warm_start_s          same with the compiled cache present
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
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    r = subprocess.run(
        [sys.executable, "-c", _START],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return float(r.stdout.strip().splitlines()[-1])


def _rtf(variant: str, scenario: str, seconds: float) -> tuple[float, dict[str, int]]:
    from rig_core.model import RigModel, load_scenario

    sc = load_scenario(scenario)
    m = RigModel(variant=variant, scenario=sc)  # type: ignore[arg-type]
    n = int(seconds * 1000)
    inp, rows = m.scenario_inputs(sc, 0, n)
    m.run(inp[:10], rows[:10])  # warm-up (compiled already; touch the caches)
    best = float("inf")
    for _ in range(3):
        m.reset()
        t0 = time.perf_counter()
        m.run(inp, rows)
        best = min(best, time.perf_counter() - t0)
    return n * 1e-3 / best, dict(m._phase_ns)


def main() -> int:
    """Run the benchmark; print lines and the JSON summary last."""
    with tempfile.TemporaryDirectory() as tmp:
        cold = _start_time(tmp)
        warm = _start_time(tmp)
    res: dict[str, object] = {"cold_start_s": round(cold, 3), "warm_start_s": round(warm, 3)}
    for variant, key in (("realtime", "rt"), ("full", "full")):
        rtf, ph = _rtf(variant, "braking", 2.0 if variant == "realtime" else 1.0)
        rtf35, _ = _rtf(variant, "lateral_850_front", 2.0 if variant == "realtime" else 1.0)
        res[f"rtf_{key}"] = round(rtf, 2)
        res[f"rtf_{key}_35"] = round(rtf35, 2)
        res[f"phase_ns_{key}"] = ph
        print(f"{variant:8s} RTF braking {rtf:7.1f}  RTF 35 km/h {rtf35:7.1f}  phases [ns] {ph}")
    print(f"cold start {cold:.2f} s, warm start {warm:.2f} s")
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
