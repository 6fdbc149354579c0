"""Unit conversions shared by the physics, the FMUs and the orchestrator, written once."""

from __future__ import annotations

import math

__all__ = ["RPM_PER_RAD_S", "RAD_S_PER_RPM"]

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)  # r/min per rad/s
RAD_S_PER_RPM = 2.0 * math.pi / 60.0  # rad/s per r/min
