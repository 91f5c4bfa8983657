"""Validation of the rig model against the paper (Shrestha, Spiryagin, Wu 2020), ROS-free.

Public API::

    from rig_core.validation import run_validation, ValidationReport, Row, linear_stability
    report = run_validation(variants=("realtime", "full"), quick=False, plot_dir=None)
    print(report.to_text()); report.to_json(); report.passed

Command line: ``python -m rig_core.validation [--quick] [--json] [--plots DIR]``;
calibration: ``python -m rig_core.validation.calibrate``.
"""

from rig_core.validation.linear import LinearStability, ModeAtSpeed, linear_stability
from rig_core.validation.report import Row, ValidationReport, run_validation

__all__ = [
    "LinearStability",
    "ModeAtSpeed",
    "Row",
    "ValidationReport",
    "linear_stability",
    "run_validation",
]
