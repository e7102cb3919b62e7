"""The commands' JSON output: one strict JSON object (numbers or null, never NaN) with a
``schema_version`` and a ``units`` block naming the unit of every physical field, so that
scripts can rely on both.

``schema_version`` changes when a field is renamed, removed or changes its meaning (adding
a field keeps it).  The units of the measures: w_G and w̄_G are volumes of the normalized
acceleration ellipsoid, the product of m semi-axes of W_v̇⁻¹ v̇ (√kg·m/s² for the
translational and √(kg·m²)/s² for the rotational rows with the default W_v̇ = M_B^(−1/2));
η and ξ are dimensionless.
"""

from __future__ import annotations

import json

SCHEMA_VERSION = 1
MEASURE = "normalized acceleration volume (product of semi-axes of W_v̇⁻¹ v̇)"

RESULT_UNITS = {
    "f_I": "N", "f_I_total": "N", "f_I_max": "N", "f_hat": "1", "w_G": MEASURE,
    "w_bar": MEASURE, "w_G_reachable": MEASURE, "eta": "1", "friction_margin": "N",
    "min_margin": "N", "friction_safety": "1", "joint_angles": "rad", "joints": "rad",
    "object_position": "m", "object_angle": "rad", "object_rpy": "rad", "gravity": "m/s²",
    "direction": "1", "time_s": "s", "max_violation": "N", "kkt_residual": "1"}
COMMAND_UNITS = {
    "solve": RESULT_UNITS,
    "compare": dict(RESULT_UNITS, gain="1 (relative: full / basis − 1)"),
    "map": {"axes": "m (count for the third entry)", "rpy_deg": "deg", "gravity": "m/s²",
            "time_s": "s", "w_G": MEASURE, "w_bar": MEASURE},
    "place": {"object_position": "m", "object_angle": "rad", "object_rpy": "rad",
              "value": MEASURE, "default_value": MEASURE, "gain": "1 (relative)",
              "eta": "1", "time_s": "s", "theta": "m or rad (contact parameters)"},
    "trajectory": {"duration": "s", "min_uniform_duration": "s", "toppra_duration": "s",
                   "convex_duration": "s", "global_index": MEASURE, "worst_margin": "N",
                   "min_friction_margin": "N", "max_torque_ratio": "1",
                   "max_abs_tau_dot": "N·m/s", "time_s": "s"},
    "view": {"size_bytes": "bytes"},
    "capability": {},  # its result carries its own units block
    "metrics": {},  # likewise
    "error": {},
}


def emit(obj: dict, command: str) -> None:
    """Print ``obj`` as one strict JSON line with ``schema_version`` and the ``units`` of
    ``command`` (a ``units`` block the object has already is kept)."""
    out = {"schema_version": SCHEMA_VERSION, **obj}
    out.setdefault("units", COMMAND_UNITS[command])
    print(json.dumps(out, allow_nan=False))
