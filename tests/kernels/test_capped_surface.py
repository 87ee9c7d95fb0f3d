"""The evaporation-limited surface state: the direct solve in J_s (capped_surface_state, used by
the observers) against the nested solve in mu (capped_surface_mu), on real capped states."""

import math

import numpy as np
import pytest

from kernels import grid, params, solve, state
from kernels.fv import CAPPED, capped_surface_mu, capped_surface_state, flux_at_surface_z, rhs_mode, surface_flux
from kernels.laws import a_eq, surface_residual
from kernels.state import Surf

W, ALPHA, CHI = 1.28e-4, 250.0, 0.4


def capped_state(fd_star, beta, cells, t_end):
    """A state of the capped phase (solve_scene run to t_end), its rhs work and surf."""
    a0, aeq = a_eq(0.0, W, ALPHA, CHI), a_eq(-5e3, W, ALPHA, CHI)
    R_f = grid.reference_faces(cells)
    dvref, Rc = grid.geometry(R_f)
    v = grid.uniform_state(R_f, a0**3)
    pb = params.problem_of(dvref, Rc, w=W, alpha=ALPHA, chi=CHI, beta=beta, mu_star=-5e3, fd_star=fd_star)
    ctl = params.control(a0=a0, a_eq=aeq, tol=1e-4, h0=1e-14, t_max=t_end, max_steps=10**6, settle=1e-5)
    out = params.Outputs(np.zeros(0), np.zeros(0), np.zeros((0, state.NTRACE_COLS)), state.OBS.new())
    solve.solve_scene(
        solve.M_ROS34, v, pb.geo, pb.mat, pb.amb, ctl, out, state.scratch(cells), solve.NO_SNAPSHOTS(cells)
    )
    work, _, surf, _ = state.scratch(cells)
    f = np.zeros(cells)
    surf[Surf.JS] = 2.0
    assert rhs_mode(v, pb, CAPPED, work, surf, f) == 0
    assert surf[Surf.F_FREE] > fd_star  # still capped: the free outflow exceeds the limit
    return work, surf


@pytest.mark.parametrize("fd_star,frac", [(1e2, 0.3), (1e3, 0.5), (1e4, 0.2), (1e4, 0.8), (1e5, 0.5), (1e6, 0.9)])
@pytest.mark.parametrize("beta", [1.0, 1.85])
def test_direct_and_nested_capped_surface_agree(fd_star, frac, beta):
    t_c_guess = {1e2: 0.049, 1e3: 0.0049, 1e4: 4.5e-4, 1e5: 2.5e-5, 1e6: 4.6e-7}[fd_star]
    cells = 48
    work, surf = capped_state(fd_star, beta, cells, frac * t_c_guess * (0.5 if beta < 1.5 else 1.0))
    a, Js_free = surf[Surf.A], surf[Surf.JS]
    mat = params.material(w=W, alpha=ALPHA, chi=CHI, beta=beta)
    amb = params.ambient(mu_star=-5e3, fd_star=fd_star)
    out1, out2 = np.zeros(2), np.zeros(2)
    mu_direct = capped_surface_state(a, fd_star, work, mat, Js_free, out1)
    mu_nested = capped_surface_mu(a, amb, work, mat, Js_free, out2)
    assert mu_direct > -5e3
    assert mu_direct == pytest.approx(mu_nested, rel=1e-9, abs=1e-9)
    assert out1[0] == pytest.approx(out2[0], rel=1e-10)
    # the state found is on the surface curve and carries exactly the capped outflow
    assert abs(surface_residual(out1[0], a, mu_direct, W, ALPHA, CHI)) < 1e-8 * max(1.0, abs(mu_direct))
    # The outflow is a small difference (mu_s - m_N ~ 1e-2 of mu's size), so it is ~100x more
    # sensitive than J_s: J_s to 1e-10 (above) means the flux to ~1e-8, for both solvers.
    q = flux_at_surface_z(math.log(out1[0] - 1.0), a, work, mat, np.zeros(2))
    assert q == pytest.approx(a * a * fd_star, rel=1e-7)
    q2 = surface_flux(mu_direct, a, work, mat, out1[0], np.zeros(2))
    assert q2 == pytest.approx(a * a * fd_star, rel=1e-7)
