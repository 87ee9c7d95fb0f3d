"""Protocols in stages (sweep.protocol, solver.stages), verified as the single-stage scene was:

- a one-stage protocol is today's scene, bit for bit (the same kernel calls on the same ladder);
- two identical consecutive stages are one long stage, within the error estimates;
- the reference path (SciPy BDF, kernels/reference.py) with the same stages agrees on the same
  grid to its tolerance, for a drying schedule and a swelling-drying cycle;
- a stage file written by stage_file_text reads back to the same protocol.
"""

from __future__ import annotations

import math

import pytest
from support import SCENE_SCALARS

from solver.stages import solve_stages_reference
from sweep.protocol import (
    Protocol,
    ProtocolError,
    Stage,
    protocol,
    protocol_from_mapping,
    run_protocol,
    single,
    stage_file_text,
)
from sweep.scene import Scene, run_scene

SAME = SCENE_SCALARS + (
    "max_at_surface",
    "max_s_theta_err",
    "t_crossover_err",
    "t99_err",
    "levels",
    "steps",
    "resolved",
)


@pytest.mark.parametrize(
    "kw",
    [
        dict(cells=96, fd_star=1e4, times=(0.0, 1e-4, 3e-4, 1e-3, 5.0)),  # one grid, capped then free
        dict(fd_star=1e3, times=(1e-4, 3e-3)),  # the grid ladder, evaporation-limited
        dict(mu0=-5e3, mu=0.0, times=(1e-4, 1e-2), rtol=3e-3),  # the ladder, swelling
    ],
)
def test_one_stage_protocol_is_the_scene_bit_for_bit(kw):
    sc = Scene(**kw)
    a = run_scene(sc)
    b = run_protocol(single(sc))
    assert a["status"] == b["status"] == "ok"
    for k in SAME:
        assert a.get(k) == b.get(k), k
    # a(t): the scene interpolates each cell's volume between accepted steps (its dense output), a
    # protocol the surface radius a(t) over the same steps: the same numbers to round-off
    for k in ("a_at", "a_at_err"):
        xs, ys = a.get(k), b.get(k)
        assert len(xs) == len(ys), k
        for x, y in zip(xs, ys):
            assert (x is None and y is None) or x == pytest.approx(y, rel=1e-12, abs=1e-15), (k, x, y)
    (st,) = b["stages"]
    assert st["max_s_theta"] == a["max_s_theta"] and st["a_end"] == a["a_final"]


def _close(x, y, err, rtol):
    return abs(x - y) <= err + rtol * abs(y)


def test_two_identical_stages_are_one_long_stage():
    sc = Scene(fd_star=1e3, times=(1e-4, 2e-3, 4e-3))
    one = run_scene(sc)
    two = run_protocol(protocol([(sc.mu, 1e3, 2e-3), (sc.mu, 1e3, math.inf)], times=sc.times))
    assert two["status"] == "ok" and two["resolved"] == 1 and len(two["stages"]) == 2
    s1, s2 = two["stages"]
    assert s1["t_end"] == 2e-3 and s2["t_start"] == 2e-3 and s2["a_start"] == pytest.approx(s1["a_end"], abs=1e-2)
    for k in ("max_s_theta", "t99", "t90", "t50"):
        assert _close(two[k], one[k], one[k + "_err"] + two[k + "_err"], 1e-3), (k, two[k], one[k])
    for x, y, e1, e2 in zip(two["a_at"], one["a_at"], two["a_at_err"], one["a_at_err"]):
        assert _close(x, y, e1 + e2, 1e-4), (x, y)
    # the second stage starts where the first ended: the radius at the boundary is a(2e-3) of one stage
    assert _close(s1["a_end"], one["a_at"][1], one["a_at_err"][1] + 1e-3, 1e-3)


def test_two_identical_stages_on_one_grid_agree_to_the_time_tolerance():
    kw = dict(cells=48, rtol=1e-6, times=(1e-4, 3e-3))
    one = run_scene(Scene(fd_star=1e3, **kw))
    two = run_protocol(protocol([(-5e3, 1e3, 1e-3), (-5e3, 1e3, math.inf)], **kw))
    for k in ("max_s_theta", "t99", "a_final"):
        assert two[k] == pytest.approx(one[k], rel=2e-5), k
    assert two["a_at"] == pytest.approx(one["a_at"], rel=2e-6)


REFERENCE_CASES = {
    # drying fast, then slowly: the stage switch drops the surface stress, the slow stage dries on
    "fast-then-slow": dict(mu0=0.0, stages=[(-5e3, 1e4, 2e-4), (-5e3, 1e3, math.inf)], times=(1e-4, 5e-4, 2e-3)),
    # a cycle: swelling from the dry state, cut off half-way, then evaporation-limited drying
    "swell-then-dry": dict(mu0=-5e3, stages=[(0.0, math.inf, 2e-3), (-5e3, 3e3, math.inf)], times=(1e-3, 3e-3)),
}


@pytest.mark.parametrize("name", sorted(REFERENCE_CASES))
def test_protocol_agrees_with_the_reference_path(name):
    case = dict(REFERENCE_CASES[name])
    stages = case.pop("stages")
    p = protocol(stages, cells=48, rtol=1e-7, **case)
    ours = run_protocol(p)
    ref = solve_stages_reference(p, cells=48, rtol=1e-9)
    assert ours["status"] == "ok" and ref["status_code"] == 0
    assert ours["max_s_theta"] == pytest.approx(ref["max_s_theta"], rel=2e-5)
    for k in ("t50", "t90", "t99"):  # None for the cycle back to its start: no change of a to pass
        assert (ours[k] is None) == (ref[k] is None) == (name == "swell-then-dry")
        assert ours[k] is None or ours[k] == pytest.approx(ref[k], rel=1e-4), k
    assert ours["a_at"] == pytest.approx(ref["a_at"], rel=2e-5)
    for s, r in zip(ours["stages"], ref["stages"]):
        assert s["max_s_theta"] == pytest.approx(r["max_s_theta"], rel=2e-5)
        if math.isfinite(s["duration"]):
            assert s["a_end"] == pytest.approx(r["a_end"], rel=2e-5)
        else:  # ours stops settled (1e-5 of the stage's change left), the reference runs on to t = 1
            assert abs(s["a_end"] - r["a_end"]) <= 1e-5 * abs(s["a_start"] - s["a_eq"]) + 1e-9


def test_stage_file_round_trip():
    p = protocol(
        [(-5e3, 2.5e4, 1e-4), (-5e3, 1234.5678901234, 3e-4), (-5e3, math.inf, math.inf)],
        beta=1.7,
        times=(1e-4,),
    )
    import tomllib

    q, _ = protocol_from_mapping(tomllib.loads(stage_file_text(p)))
    assert q == p


@pytest.mark.parametrize(
    "doc, words",
    [
        ({"stages": [{"mu": -5e3, "duration": math.inf}, {"mu": 0.0}]}, "only for the last stage"),
        ({"stages": [{"mu": -5e3, "rh": "40 %"}]}, "exactly one of mu and rh"),
        ({"stages": [{"mu": -5e3, "speed": 3}]}, "unknown key 'speed'"),
        ({"stages": [{"mu": -5e3, "duration": -1.0}]}, "must be > 0"),
        ({"stages": [{"mu": -5e3, "drying_rate": "1 mm/h"}]}, "needs the dry radius"),
        ({"stages": []}, "no [[stages]]"),
        ({"stages": [{"mu": -5e3, "fd_star": 0.0}]}, "fd_star = 0"),
    ],
)
def test_bad_stage_files_name_what_is_wrong(doc, words):
    with pytest.raises(ProtocolError, match=None) as e:
        protocol_from_mapping(doc)
    assert words in str(e.value)


def test_protocol_rejects_the_paper_grid():
    with pytest.raises(ProtocolError, match="grid = paper"):
        Protocol(Scene(grid="paper"), (Stage(-5e3),))
