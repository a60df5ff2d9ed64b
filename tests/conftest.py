"""Shared test settings: no plot windows, a fixed hypothesis profile."""

from __future__ import annotations

import os
import signal

import matplotlib
from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")

# The interrupt tests send SIGINT/SIGTERM as a user's Ctrl-C or a supervisor would, to a
# command whose signals are not ignored. A suite started as a background job of a script
# (``pytest ... &``) inherits SIGINT ignored, its commands too, and the CLI rightly leaves an
# ignored signal ignored; restore the foreground disposition here, for this process and (being
# the default again at exec) for every process the tests start.
for _sig, _handler in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL)):
    if signal.getsignal(_sig) is signal.SIG_IGN:
        signal.signal(_sig, _handler)
matplotlib.use("Agg")

# CI is derandomized (a landing must not depend on the draw); local runs explore new examples.
settings.register_profile("webtension", max_examples=50, deadline=None,
                          derandomize=bool(os.environ.get("CI")),
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("webtension")
