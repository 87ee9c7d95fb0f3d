"""Quasi-static limit (appendix Quasi-static model): tiny F_d* keeps the sphere uniform."""

import math
from dataclasses import replace

import numpy as np
import pytest

from kernels.quasistatic import quasistatic_scene
from solver.physics import quasi_static_error
from solver.policy import DEFAULT_POLICY
from sweep.scene import Scene, run_scene

QS_MAX = 2.0 / (3.0 * math.sqrt(3.0))


def qs(scene, a0, aeq):
    out = np.zeros(7)
    quasistatic_scene(a0, aeq, scene.fd_star, out)
    return out


def test_closed_form_maximum_is_2_over_3_sqrt3_at_sqrt3():
    out = np.zeros(7)
    quasistatic_scene(5.99444, 1.067191, 1.0, out)
    assert out[0] == pytest.approx(QS_MAX, rel=1e-14)
    assert out[2] == pytest.approx(math.sqrt(3.0))
    assert out[1] == pytest.approx(5.99444 - math.sqrt(3.0))


def test_full_model_at_fd_star_1_is_quasi_static():
    sc = Scene(fd_star=1.0, cells=40)
    r = run_scene(sc)
    assert r["status"] == "ok"
    assert r["max_s_theta"] == pytest.approx(0.3850, abs=1e-3)
    out = qs(sc, r["a0"], r["a_eq"])
    assert r["max_s_theta"] == pytest.approx(out[0], rel=1e-3)
    assert r["t_crossover"] == pytest.approx(out[3], rel=2e-3)
    assert r["t99"] == pytest.approx(out[6], rel=2e-3)
    assert r["t_max_s_theta"] == pytest.approx(out[1], rel=1e-2)


def test_quasi_static_model_fails_far_from_its_limit():
    """At F_d* = 1e4 the sphere is far from uniform: the closed form must be visibly wrong."""
    sc = Scene(fd_star=1e4, cells=40)
    r = run_scene(sc)
    out = qs(sc, r["a0"], r["a_eq"])
    assert r["max_s_theta"] > 5 * out[0]


MATERIALS = [dict(), dict(beta=2.5), dict(beta=1.0), dict(omega_ratio=5e-4), dict(chi=0.0), dict(mu=-2e4)]


@pytest.mark.parametrize("kw", MATERIALS, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()) or "default")
def test_quasi_static_error_model_predicts_the_measured_error(kw):
    """The shortcut's criterion rests on err = qs_c F_d*/D(J*) (solver.policy): check it against the full model."""
    sc = Scene(fd_star=3.0, rtol=1e-5, method="rosenbrock", **kw)
    full = run_scene(sc)
    measured = abs(qs(sc, full["a0"], full["a_eq"])[0] / full["max_s_theta"] - 1)
    predicted = quasi_static_error(sc)
    assert 0.5 * predicted < measured < 1.5 * predicted


@pytest.mark.parametrize("kw", MATERIALS, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()) or "default")
def test_quasi_static_shortcut_is_used_only_within_tolerance(kw):
    probe = Scene(fd_star=1.0, **kw)
    fd_edge = probe.rtol / (DEFAULT_POLICY.qs_safety * quasi_static_error(probe))  # largest F_d* the shortcut takes
    inside = Scene(fd_star=0.99 * fd_edge, **kw)
    r = run_scene(inside)
    assert r["method"] == "quasi-static"
    full = run_scene(inside.replace(method="rosenbrock", rtol=1e-5))
    for key in ("max_s_theta", "t_crossover", "t99"):
        assert r[key] == pytest.approx(full[key], rel=inside.rtol), key
    outside = run_scene(Scene(fd_star=1.5 * fd_edge, **kw))
    assert outside["method"] == "rosenbrock"


def test_the_shortcut_follows_the_policy():
    """The shortcut's range is the policy's (qs_c, qs_safety): with qs_c = 0 (an estimate of no
    error) run_scene takes the closed form even at F_d* = 1e4, where the default policy solves."""
    sc = Scene(fd_star=1e4)
    assert run_scene(sc)["method"] == "rosenbrock"
    r = run_scene(sc, policy=replace(DEFAULT_POLICY, qs_c=0.0))
    assert r["method"] == "quasi-static" and r["steps"] == 0 and r["max_s_theta_err"] == 0.0
