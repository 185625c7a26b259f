"""The status flags of every controller: one registry for the regulator and the baselines.

``bf_step`` of the generated C returns these bits (``BF_FLAG_*`` in
``bf_controller.h``), the Python reference returns the same, and the
baselines ``simple`` and ``pid`` (Python and the C simulation core, where they
are ``SIM_FLAG_*`` of the generated ``sim_layout.h``) set the ones that apply to
them, so the ``flags`` column of a simulation log means the same whatever the
controller.
"""

from __future__ import annotations

#: Status bits (bit mask), in bit order.
FLAGS: dict[str, int] = {
    "ALT_STALE": 1 << 0,
    "ALT_INVALID": 1 << 1,
    "DEPTH_INVALID": 1 << 2,
    "Q_SATURATED": 1 << 3,
    "U_SATURATED": 1 << 4,
    "PITCH_ENVELOPE": 1 << 5,
    "TABLE_CLAMPED": 1 << 6,
    "REINIT": 1 << 7,
    "ALT_OUTAGE": 1 << 8,
    "BAD_ARGUMENT": 1 << 9,
    "ALT_OUTLIER": 1 << 10,
    "DEPTH_ERROR_BOUNDED": 1 << 11,
    "ALT_FLOOR": 1 << 12,
    "OUTPUT_GUARD": 1 << 13,
    "CLEARANCE": 1 << 14,
    "MODEL_RESET": 1 << 15,
}

#: One-line meaning of each flag (emitted beside the C ``#define``).
FLAG_DOCS: dict[str, str] = {
    "ALT_STALE": "no new altimeter sample this period (altitude_fresh == 0)",
    "ALT_INVALID": "fresh altitude rejected: NaN/Inf, <= 0 or > altitude_max",
    "DEPTH_INVALID": "depth NaN/Inf or |depth| > depth_max: observer ran open loop",
    "Q_SATURATED": "q_ref limited to +/- q_max",
    "U_SATURATED": "u_ref limited to +/- u_max",
    "PITCH_ENVELOPE": "q_ref limited by the pitch envelope k_env (+/-theta_env - eta_theta)",
    "TABLE_CLAMPED": ("exo-state estimate outside the table: simple law on the measured "
                      "seabed (bf_step_range: the table at the box edge)"),
    "REINIT": "a state was non-finite or beyond state_max: observers re-initialised",
    "ALT_OUTAGE": "no valid altitude for longer than the outage time: climb, then hold depth",
    "BAD_ARGUMENT": "NULL controller pointer",
    "ALT_OUTLIER": "fresh altitude rejected by the innovation gate (outlier)",
    "DEPTH_ERROR_BOUNDED": "depth error fed to K bounded (capture glide)",
    "ALT_FLOOR": "measured altitude deficit drives K (seabed estimate lags or is off the table)",
    "OUTPUT_GUARD": "the final guard replaced a non-finite u_ref or q_ref (NaN reached the law)",
    "CLEARANCE": ("the clearance layer raised q_ref: a pull-up started now would come within "
                  "its band of clearance_m (docs/clearance.md)"),
    "MODEL_RESET": ("bf_step_range: echoes gated in a row agreed with each other, not with "
                    "the seabed model: the estimator re-seeded on the last "
                    "(docs/seabed-model.md, Model rejection)"),
}


def c_defines(prefix: str) -> list[str]:
    """``#define <prefix><NAME> 0x....u`` lines, in bit order (unsigned constants)."""
    width = max(len(n) for n in FLAGS)
    return [f"#define {prefix}{name}{' ' * (width - len(name) + 1)}0x{bit:04X}u"
            for name, bit in sorted(FLAGS.items(), key=lambda kv: kv[1])]
