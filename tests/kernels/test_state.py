"""The named compiled state (kernels/state.py) and the one status table (kernels/status.py).

Specified here:
- every observable of the compiled solver's record has a readback key, every readback key that
  a study can write has an entry in sweep/meta.py (and no diagnostic claims one), and the
  quasi-static shortcut returns exactly the keys of a solver run: adding an observable is one
  field in kernels.state plus one meta entry, and this test names whatever else is missing;
- the loop resets every field of the record to its declared initial value;
- the surface porosity at the crossover (phi_s_crossover) is the equilibrium porosity at t_c, as
  the paper finds (Sec. IV.B: t_c "agrees with the time at which the porosity reaches its
  equilibrium value at the surface");
- the memoised reference grid a ladder reuses comes out of every solve as it went in;
- one status table: each code has one word and one message, every scheme's result and the
  result file's flag_meanings use it.
"""

import math

import numpy as np
import pytest

from kernels import grid, params, solve, state, status
from kernels.laws import a_eq
from solver.driver import run_quasi_static, solve_on_grid
from solver.resolution import resolve
from solver.schemes import solve_paper, solve_reference
from sweep import meta
from sweep.scene import Scene, run_scene


def _meta_names():
    return set(meta.OBSERVABLES) | set(meta.BOOKKEEPING) | set(meta.RENAMED)


def test_every_observable_is_read_back_declared_and_in_the_quasi_static_result():
    """The one test that ties the layout, the readback, sweep.meta and the quasi-static result."""
    sc = Scene(fd_star=1e4)
    run = solve_on_grid(sc, 24, 1e-3, trace_rows=4)
    keys = state.OBS.keys()
    assert len(keys) == state.NOBS == len(state.OBS.dtype.names)
    missing = [k for k in keys if k not in run]
    assert not missing, f"observables without a readback key in a solver run: {missing}"
    for f in state.OBS.fields:
        if f.study:
            assert f.out in _meta_names(), f"{f.out} reaches studies but has no sweep/meta.py entry"
        else:
            assert f.out not in meta.OBSERVABLES, f"{f.out} is a diagnostic of the layout but declared in meta"
    for f in state.EULER_OBS.fields:
        if f.study:
            assert f.out in _meta_names(), f.out
    # the quasi-static shortcut (F_d* = 1e-2 takes it) returns a solver run's keys, no more, no fewer
    qs = run_quasi_static(Scene(fd_star=1e-2))
    full = run_scene(Scene(fd_star=1e2, rtol=1e-2))
    assert qs["method"] == "quasi-static" and full["method"] == "rosenbrock"
    assert set(qs) == set(full), (sorted(set(full) - set(qs)), sorted(set(qs) - set(full)))
    # and the paper's scheme reads back every field of its own layout
    paper = solve_paper(Scene(fd_star=1e4), 16, 1e-2)
    assert set(state.EULER_OBS.keys()) <= set(paper)


def test_the_loop_resets_every_field_to_its_declared_initial_value():
    """A record full of garbage gives the same run as a fresh one (obs is reset from OBS.init)."""
    cells = 24
    R_f = grid.reference_faces(cells)
    dvref, Rc = grid.geometry(R_f)
    a0, aeq = a_eq(0.0, 1.28e-4, 250.0, 0.4), a_eq(-5e3, 1.28e-4, 250.0, 0.4)
    out = []
    for fill in (None, 123.0):
        obs = state.OBS.new()
        if fill is not None:
            obs.view(np.float64)[:] = fill
        v = grid.uniform_state(R_f, a0**3)
        ctl = params.control(a0=a0, a_eq=aeq, tol=1e-3, h0=1e-14, t_max=1e6, max_steps=10**6, settle=1e-5)
        st = solve.solve_scene(
            solve.M_ROS34,
            v,
            params.Geometry(dvref, Rc),
            params.material(w=1.28e-4, alpha=250.0, chi=0.4, beta=1.5),
            params.ambient(mu_star=-5e3, fd_star=1e4),
            ctl,
            params.Outputs(np.zeros(0), np.zeros(0), np.zeros((0, state.NTRACE_COLS)), obs),
            state.scratch(cells),
            solve.NO_SNAPSHOTS(cells),
        )
        assert st == status.S_OK
        out.append(obs.copy())
    np.testing.assert_array_equal(out[0].view(np.float64), out[1].view(np.float64))
    # and the initial values are what the layout declares (a free-drying run never sets these)
    fresh = state.OBS.new()[0]
    assert math.isnan(fresh["t_crossover"]) and fresh["max_s_theta"] == -math.inf and fresh["min_J"] == math.inf


def test_surface_porosity_at_the_crossover_is_the_equilibrium_porosity():
    """F_d* = 1e4, default settings: phi_s(t_c) = 1 - 1/J_eq to 1.2e-4 relative (measured 1.13e-4
    on 24..192 cells and on the default ladder: the surface state at mu_star still feels
    a(t_c) > a_eq), while it fell from 0.99 at t = 0+.  The value is the one the trace records
    at the accepted state on t_c."""
    sc = Scene(fd_star=1e4)
    r = run_scene(sc)
    phi_eq = 1.0 - 1.0 / r["a_eq"] ** 3
    assert r["phi_s_crossover"] == pytest.approx(phi_eq, rel=1.2e-4)
    assert r["phi_s_crossover"] != phi_eq
    # the finest grid's value (not extrapolated), the one its trace records at t_c
    _, _, tol = resolve(sc)
    fine = solve_on_grid(sc, r["cells"], tol, trace_rows=100_000)
    assert fine["phi_s_crossover"] == r["phi_s_crossover"]
    tr, T = fine["trace"], state.Trace
    assert tr[0, T.PHI_S] > 0.9
    on_tc = tr[:, T.T] == fine["t_crossover"]
    assert on_tc.sum() == 1 and tr[on_tc, T.PHI_S][0] == fine["phi_s_crossover"]
    # free drying is never evaporation-limited: no crossover, no porosity there
    assert solve_on_grid(Scene(), 24, 1e-3)["phi_s_crossover"] is None


def test_one_status_table_for_every_scheme_and_the_result_file():
    codes = [c for c, _, _ in status.ROWS]
    words = [w for _, w, _ in status.ROWS]
    assert len(set(codes)) == len(codes) and len(set(words)) == len(words)
    assert all(" " not in w for w in words)  # CF flag_meanings tokens
    assert codes == sorted(codes)
    # every scheme reports its status through the table
    runs = [
        solve_on_grid(Scene(fd_star=1e4), 24, 1e-3),
        solve_paper(Scene(fd_star=1e4), 16, 1e-2),
        solve_reference(Scene(mu0=-5e3, mu=-4.3e3), cells=10, rtol=1e-4),
        solve_reference(Scene(mu0=-5e3, mu=-4.3e3), cells=10, rtol=1e-4, max_wall=0.0),
    ]
    for r in runs:
        assert r["status"] == status.word(r["status_code"]) and r["message"] == status.message(r["status_code"])
    assert [r["status"] for r in runs] == ["ok", "ok", "ok", "budget"]
    # the status variable of a result file lists the whole table
    attrs = meta.attrs_of("status")
    assert list(attrs["flag_values"]) == codes
    assert attrs["flag_meanings"].split() == words
    assert meta.STATUS_WORDS[meta.STATUS_EXCEPTION] == "exception"


def test_a_solve_leaves_the_memoised_reference_grid_as_it_was():
    # solver.driver.reference_grid hands the same arrays to every solve on that grid: the
    # kernels must only read them (a write would leak from one scene into the next)
    from solver.driver import reference_grid

    R_f, dvref, Rc = reference_grid(24, "clustered")
    before = [a.copy() for a in (R_f, dvref, Rc)]
    fields = solve_on_grid(Scene(fd_star=1e4), 24, 1e-3, fields_at=(1e-4,))
    solve_on_grid(Scene(mu0=-5e3, mu=-4.3e3), 24, 1e-3)
    for a, b in zip((R_f, dvref, Rc), before):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(R_f, grid.reference_faces(24, "clustered"))
    fields["R_f"][:] = 0.0  # a caller's copy: the memoised faces stay
    np.testing.assert_array_equal(reference_grid(24, "clustered")[0], before[0])
