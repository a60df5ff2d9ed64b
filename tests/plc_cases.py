"""One configuration per exported PLC block, shared by the tests that execute the blocks.

Limits are tight enough that ``verify.signal_vectors`` saturates the output.
"""

from __future__ import annotations

from typing import Any

TOL = 1e-9
LIMITS = {"output_min": -0.03, "output_max": 0.03, "rate_limit": 20.0, "stale_samples": 4}

#: One configuration per block.
CASES: dict[str, dict[str, Any]] = {
    "pi": {"kp": 0.01, "ki": 0.5, "output_min": -0.02, "output_max": 0.02},
    "pi-industrial": {"kp": 0.01, "ki": 0.5, **LIMITS},
    "imc": {"kp": 0.005, "kimc": 0.02, "frequency": 2.7, **LIMITS},
    "repetitive": {"kp": 0.005, "ki": 0.05, "gain": 0.3, "period_samples": 60, "lead": 2,
                   "q_taps": "0.1,0.2,0.4,0.2,0.1", "learning_b": "0.001",
                   "learning_a": "1,-0.99", **LIMITS},
    "dancer-trim": {"kp": 2.0, "ki": 5.0, "kd": 0.05, "derivative_filter": 0.01,
                    "centre": 0.0, "speed_proportional": 1.0, "trim_limit": 0.05,
                    "output_max": 2.1, "stale_samples": 3},
    "load-cell-pi": {"kp": 0.01, "ki": 0.1, "direction": -1.0, "trim_limit": 0.05,
                     "rate_limit": 5.0},
    "harmonic-imc": {"kp": 0.002, "circumference": 0.38, "harmonics": "1,2",
                     "gains": "0.01,0.005", "table_freq": "0.5,2,4,6,8,12",
                     "table_phase": "0.1,0.0,-0.3,-0.5,-0.8,-1.0",
                     "table_gain": "1.0,1.2,1.5,2.0,2.5,3.0", "leakage": 1e-4, **LIMITS},
    "taper": {"kind": "hyperbolic", "reference": 80.0, "core_diameter": 0.1, "taper": 0.6},
    "diameter": {"core_diameter": 0.08, "max_diameter": 0.2, "thickness": 5e-5,
                 "filter_time": 0.02, "min_angular_speed": 1.0},
}
