"""Drivers of the schemes other than the default solver: the paper's Eulerian scheme and the
SciPy-BDF reference path.

Each turns a scene (any object with the attributes of sweep.scene.Scene: mu0, mu, fd_star, beta,
omega_ratio, alpha, chi, times, grid) into the kernels' plain arrays and scalars, runs them, and
reads the result back into a dict with run_scene's keys where they mean the same, the status
from the one table of kernels/status.py.
"""

from __future__ import annotations

import math
import time

import numpy as np

from kernels import grid as grid_mod
from kernels import params, state, status
from kernels.eulerian import loop as euler_loop
from kernels.eulerian import model as euler_model
from kernels.reference import BDFOptions, integrate

from .physics import radii

# The paper's scheme: its time-integration tolerance is rtol * PAPER_TIME_TOL_FACTOR.  Measured
# (free drying, 20/40/80 cells): the solid-volume drift, pure time-integration error (the
# semi-discrete scheme conserves solid to round-off), is 7e-3/3e-3/1.5e-3 at a step tolerance of
# 1e-3, 3e-4/2e-4/1e-4 at 1e-5; with 1e-3 the 20- and 40-cell runs come to rest away from a_eq
# (status stalled).
PAPER_TIME_TOL_FACTOR = 0.01


def solve_paper(scene, cells: int, rtol: float = 1e-3, max_steps: int = 2_000_000, h0: float = 1e-14) -> dict:
    """Solve ``scene`` with the paper's Eulerian scheme (kernels/eulerian) on ``cells`` cells.

    rtol: accuracy target of the time integration; the step tolerance is rtol * PAPER_TIME_TOL_FACTOR.
    Only fd_star, mu0, mu, beta, omega_ratio, alpha, chi of the scene are read (not its cells,
    rtol, method or grid).

    Keys as run_scene's where they mean the same; max_s_theta is the larger of the cell-centred
    maximum (max_s_theta_cells) and the surface value (a^2 - 1)/J_s (max_s_theta_surface).
    fd_initial is F_d(0+) (= min(free, F_d*)), fd_free_initial the grid's free outflow at t = 0.
    """
    w, al, ch, beta = scene.omega_ratio, scene.alpha, scene.chi, scene.beta
    a0, aeq = radii(scene)
    xf, xc, vol = euler_model.geometry(cells)
    y = np.empty(cells + 1)
    y[:cells] = 1.0 - 1.0 / a0**3
    y[cells] = a0
    obs = state.EULER_OBS.new()
    sc = params.Scratch(
        np.zeros((euler_model.N_WORK_ROWS, cells)),
        np.zeros((euler_loop.NVEC, cells + 1)),
        np.zeros(euler_model.N_SURF),
        np.zeros(2),
    )
    mat = params.material(w=w, alpha=al, chi=ch, beta=beta)
    amb = params.ambient(mu_star=scene.mu, fd_star=float(scene.fd_star))
    tol = rtol * PAPER_TIME_TOL_FACTOR
    ctl = params.control(a0=a0, a_eq=aeq, tol=tol, h0=h0, t_max=math.inf, max_steps=int(max_steps))
    t0 = time.perf_counter()
    st = euler_loop.solve_loop(y, params.EulerGeometry(xf, xc, vol), mat, amb, ctl, obs, sc)
    wall = time.perf_counter() - t0
    rb = state.EULER_OBS.readback(obs)
    return {
        "a0": float(a0),
        "a_eq": float(aeq),
        **rb,
        "max_at_surface": bool(rb["max_s_theta_surface"] >= rb["max_s_theta_cells"]),
        "wall_s": wall,
        "method": "paper-euler",
        "integrator": "rkc2",
        "grid": "paper",
        "cells": int(cells),
        "rtol": float(rtol),
        "time_tol": float(tol),
        "status": status.word(st),
        "status_code": int(st),
        "message": status.message(st),
    }


def solve_reference(
    scene,
    cells: int = 400,
    rtol: float = 1e-9,
    atol: float | None = None,
    grid: str | None = None,
    r_skin: float | None = None,
    **limits,
) -> dict:
    """Integrate one scene with SciPy BDF (kernels/reference.py); returns run_scene's keys
    (method = "scipy-bdf").

    ``atol`` defaults to rtol * 1e-3 (state v = r^3/3 is O(0.01..70)).  ``r_skin``: the skin grid
    of kernels.grid.skin_faces instead of ``grid`` (default: the scene's).  ``limits``: the fields
    of kernels.reference.BDFOptions (settle, t_max, first_step, max_steps, max_wall, modes,
    max_restarts); ``max_wall`` (s) aborts with status "budget".
    """
    opts = BDFOptions(**limits)
    kind = grid or scene.grid
    a0, aeq = radii(scene)
    R_f = grid_mod.reference_faces(cells, kind) if r_skin is None else grid_mod.skin_faces(cells, r_skin)
    dvref, Rc = grid_mod.geometry(R_f)
    y0 = grid_mod.uniform_state(R_f, a0**3)
    atol = rtol * 1e-3 if atol is None else atol
    mat = params.material(w=scene.omega_ratio, alpha=scene.alpha, chi=scene.chi, beta=scene.beta)
    # as a numpy.record (the same numba type as the plain record): kernels.reference.integrate
    # also reads its fields in Python, by attribute (tests/kernels/test_state.py runs it)
    amb = np.array([params.ambient(mu_star=scene.mu, fd_star=scene.fd_star)]).view(np.recarray)[0]
    r = integrate(
        params.problem(params.Geometry(dvref, Rc), mat, amb),
        y0,
        a0,
        aeq,
        scene.times,
        rtol,
        atol,
        opts,
    )
    code = r["status_code"]
    opt = state.nan2none
    return {
        "a0": float(a0),
        "a_eq": float(aeq),
        "a_final": r["a_final"],
        "t_final": r["t_final"],
        "max_s_theta": r["max_s_theta"],
        "t_max_s_theta": r["t_max_s_theta"],
        "r_max_s_theta": r["r_max_s_theta"],
        "max_at_surface": r["max_at_surface"],
        "t_crossover": opt(r["t_crossover"]),
        "t50": opt(r["t50"]),
        "t90": opt(r["t90"]),
        "t99": opt(r["t99"]),
        "a_at": [opt(x) for x in r["a_at"]],
        "fd_initial": r["fd_initial"],
        "fd_max": r["fd_max"],
        "steps": r["steps"],
        "rejected": 0,  # not exposed by scipy's BDF
        "rhs_evals": r["rhs_evals"],
        "wall_s": r["wall_s"],
        "method": "scipy-bdf",
        "cells": int(cells),
        "grid": kind,
        "status": status.word(code),
        "status_code": int(code),
        "message": status.message(code),
        "rtol": float(rtol),
        "atol": float(atol),
        "events": r["events"],
        "lu_restarts": r["lu_restarts"],
        "min_J": r["min_J"],
        "ever_capped": r["ever_capped"],
        "jac_evals": r["jac_evals"],
    }
