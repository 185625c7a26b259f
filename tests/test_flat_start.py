"""``python -m benchmarks.flat_start``: its runs are valid ``simulate`` command lines and
its verdict is computed from the runs."""

from __future__ import annotations

import shlex

from benchmarks import flat_start
from bottomfollow.designer.cli.sim import simulate_inputs


def test_commands_parse_and_carry_the_case() -> None:
    cfg, sb, opts, _ = simulate_inputs(shlex.split(flat_start.command(20.0, 5.0, 0.8)), {})
    assert cfg.name == "paper_sinusoid" and opts.t_final == flat_start.T_FINAL_S
    assert "--latency-error 0.8" in flat_start.command(20.0, 5.0, 0.8)
    assert "--latency-error" not in flat_start.command(20.0, 5.0, 0.0)
    # the flat lead: the seabed at the start equals the seabed 20 m on
    assert sb.depth_at(0.0) == sb.depth_at(19.0)


def test_verdict_follows_the_runs() -> None:
    def case(alt: float) -> dict:
        run = {"lead_m": 0.0, "altitude0_m": 5.0, "altitude_min_m": alt, "e_ss_inf_m": 0.1,
               "contact": alt < 0.0, "command": ""}
        return {"latency_error_s": 0.0, "clearance_m": 2.0, "runs": [run],
                "contacts": int(alt < 0.0), "below_clearance": int(alt < 2.0),
                "not_converged": 0}
    assert "): pass" in flat_start.markdown([case(3.0)])
    assert "): FAIL" in flat_start.markdown([case(1.0)])
    assert "CONTACT" in flat_start.markdown([case(-0.5)])
