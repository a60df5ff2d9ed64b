"""Shared test settings: no plot windows, a fixed hypothesis profile."""

from __future__ import annotations

import os

import matplotlib
from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")
matplotlib.use("Agg")

# CI is derandomized (a landing must not depend on the draw); local runs explore new examples.
settings.register_profile("webtension", max_examples=50, deadline=None,
                          derandomize=bool(os.environ.get("CI")),
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("webtension")
