"""Imported first by every benchmark: keep BLAS single-threaded.

The benchmarks compare single-threaded loops over small matrices. OpenBLAS would otherwise wake
its worker threads for the small matrix exponentials and solves, which on a busy machine costs
milliseconds of waiting per call and distorts the timings. Must run before numpy is imported;
an explicit ``OPENBLAS_NUM_THREADS`` / ``OMP_NUM_THREADS`` in the environment wins.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
