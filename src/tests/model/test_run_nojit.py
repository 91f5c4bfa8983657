"""Batch runner, output files, and the kernels without JIT (NUMBA_DISABLE_JIT=1)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from rig_core.model import RECORD_COLUMNS, ModelError
from rig_core.model.run import main, run_scenario, summary, write_result


def test_run_writes_npz_and_csv(tmp_path, params):
    res = run_scenario("braking", params=params, duration=0.05)
    assert res.healthy and res.data.shape == (50, len(RECORD_COLUMNS))
    assert res.column("time")[-1] == pytest.approx(0.05)
    npz = write_result(res, tmp_path / "b.npz")
    d = np.load(npz)
    assert list(d["columns"]) == list(RECORD_COLUMNS)
    np.testing.assert_array_equal(d["data"], res.data)
    csv = write_result(res, tmp_path / "b.csv")
    back = np.loadtxt(csv, delimiter=",", skiprows=1)
    np.testing.assert_allclose(back, res.data, rtol=1e-15)
    frame = pd.read_csv(csv)  # the same file as a researcher's pandas session sees it
    assert list(frame.columns) == list(RECORD_COLUMNS)
    np.testing.assert_allclose(frame.to_numpy(), res.data, rtol=1e-15)
    with pytest.raises(ModelError, match="refusing to overwrite"):
        write_result(res, csv)
    assert "real-time factor" in summary(res)


def test_main_exit_codes(tmp_path, capsys):
    assert main(["--list"]) == 0
    assert main(["nope", "--quiet"]) == 2
    assert main(["braking", "--duration", "0.01", "--quiet", "--out", str(tmp_path / "x.npz")]) == 0
    assert "braking" in capsys.readouterr().out


_SCRIPT = """
import json, numpy as np
from rig_core.model import RigModel, load_scenario
sc = load_scenario("braking")
m = RigModel(variant="realtime", scenario=sc)
inp, rows = m.scenario_inputs(sc, 200, 3)
m.run(inp, rows)
print(json.dumps(m.state.tolist()))
"""


def test_kernels_match_without_jit():
    env = dict(os.environ)
    outs = []
    for flag in ("0", "1"):
        env["NUMBA_DISABLE_JIT"] = flag
        r = subprocess.run(
            [sys.executable, "-c", _SCRIPT],
            env=env,
            capture_output=True,
            text=True,
            timeout=240,
            check=True,
        )
        outs.append(np.array(json.loads(r.stdout.strip().splitlines()[-1])))
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-9, atol=1e-13)
