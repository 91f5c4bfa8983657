"""The report writes every plot and computes its figures from known synthetic series."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rig_tools.report import (
    PLOTS,
    ReportError,
    RunData,
    friction_phases,
    timing_figures,
    write_report,
)


def _braking_run() -> RunData:
    t = np.arange(1, 8001) * 1e-3
    wet = t <= 4.0
    friction = np.where(wet, 1, 0)[:, None].repeat(4, axis=1)
    reference = np.where(wet, 0.2, 0.1)
    slip = np.stack([reference + 0.01, reference + 0.02], axis=1)
    compute = np.full(t.size, 200_000.0)
    compute[::1000] = 1_500_000.0  # 8 overruns
    lateness = np.zeros(t.size)
    lateness[::2000] = 300_000.0  # 4 frames late by 0.3 ms (> 10 % of 1 ms)
    return RunData(
        t=t,
        slip=slip,
        roller_speed=np.full((t.size, 4), 1.544),
        wheelset_speed=1.544 * (1.0 - slip),
        lateral=np.zeros((t.size, 2)),
        friction=friction,
        t_command=t,
        slip_reference=np.stack([reference, reference], axis=1),
        torque=np.full((t.size, 2), 10.0),
        t_contact=t[::10],
        adhesion=np.where(wet, 0.11, 0.19)[::10, None].repeat(4, axis=1),
        t_timing=t,
        compute_ns=compute,
        phase_ns=np.tile(compute[:, None] / 5, (1, 5)),
        lateness_ns=lateness,
        source="synthetic",
    )


def test_friction_phases_average_the_steady_half() -> None:
    wet, dry = friction_phases(_braking_run())
    assert (wet.condition, dry.condition) == ("wet", "dry")
    assert wet.slip_mean == pytest.approx((0.21, 0.22))
    assert dry.slip_mean == pytest.approx((0.11, 0.12))
    assert wet.slip_reference[0] == pytest.approx(0.2)
    assert wet.adhesion_mean == pytest.approx(0.11)
    assert dry.adhesion_mean == pytest.approx(0.19)


def test_timing_figures_count_overruns_and_late_frames() -> None:
    figures = timing_figures(_braking_run())
    assert figures["overruns"] == 8
    assert figures["late_frames"] == 4
    assert figures["late_frame_pct"] == pytest.approx(100 * 4 / 8000)
    assert figures["compute_ms_max"] == pytest.approx(1.5)


def test_report_writes_every_plot_and_a_summary(tmp_path: Path) -> None:
    written = write_report(_braking_run(), tmp_path / "report")
    names = {p.name for p in written}
    assert names == {f"{stem}.png" for stem in PLOTS} | {"summary.md"}
    for path in written:
        if path.suffix == ".png":  # a real image, not an empty canvas
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert path.stat().st_size > 10_000
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert "| wet |" in summary and "| dry |" in summary


def test_empty_run_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ReportError, match="no rig state"):
        write_report(RunData(source="empty"), tmp_path)
