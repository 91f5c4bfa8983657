"""Real-time timing statistics, ROS-free: integer nanoseconds, injected clock, ring buffers."""

from rig_core.timing.levels import Level, Thresholds, evaluate, evaluate_rtf
from rig_core.timing.ring import RingBuffer
from rig_core.timing.stats import (
    MISSING,
    Clock,
    LatencyMatcher,
    RealTimeFactor,
    SeriesStats,
    StreamConfig,
    StreamStats,
    StreamSummary,
)

__all__ = [
    "MISSING",
    "Clock",
    "LatencyMatcher",
    "Level",
    "RealTimeFactor",
    "RingBuffer",
    "SeriesStats",
    "StreamConfig",
    "StreamStats",
    "StreamSummary",
    "Thresholds",
    "evaluate",
    "evaluate_rtf",
]
