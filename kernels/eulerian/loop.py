"""The compiled time loop of the paper's Eulerian scheme (kernels/eulerian) and its observers.

RKC2 steps (``steps``) with an error norm on phi and a, the spectral radius refreshed every
RHO_EVERY accepted steps and after every rejection or switch; surface modes FREE/CAPPED with
located switches (``_locate_switch``: Illinois on the step length, kernels.roots).  Observables
go to a record (kernels.state.EULER_OBS), the status to a code of kernels/status.py.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..fv import AUTO, CAPPED, FREE
from ..observe import close_run, max_index, reset
from ..params import Problem
from ..rkc import S_MAX, rkc2_h_max, rkc2_stages
from ..roots import falsi_point, illinois_update, step_bracket
from ..state import EULER_OBS_INIT
from ..status import S_DOMAIN, S_HMIN, S_INIT, S_MAXSTEPS, S_OK, S_STALLED
from .model import Surf, Work, capped_surface_J, rhs, solid_volume
from .steps import NVEC, Vec, err_norm, rkc2_step, spectral_radius  # noqa: F401 -- NVEC: the scratch rows

__all__ = ["NVEC", "Switch", "Vec", "solve_loop"]

SETTLE = 1e-4  # settled when |a - a_eq| <= SETTLE |a0 - a_eq|
EVENT_TOL = 1e-6  # a located switch has |F_free - target| <= EVENT_TOL F_d*
RHO_EVERY = 25  # accepted steps between spectral-radius updates


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def _observe(y, t, mode, pb, work, surf, tmp, o, solid0):
    """Fold the accepted state y (work/surf from an rhs call at y) into the record o."""
    n = y.shape[0] - 1
    a = y[n]
    best, ib = max_index(work[Work.ST])
    if best > o.max_s_theta_cells:
        o.max_s_theta_cells = best
        o.t_max_s_theta_cells = t
        o.r_max_s_theta_cells = work[Work.RC, ib]
    if mode == CAPPED:
        capped_surface_J(y, pb.amb, pb.mat, work, surf[Surf.JS], tmp)
        Js = tmp[0]
    else:
        Js = surf[Surf.JS]
    ss = (a * a - 1.0) / Js
    if ss > o.max_s_theta_surface:
        o.max_s_theta_surface = ss
        o.t_max_s_theta_surface = t
    m = max(best, ss)
    if m > o.max_s_theta:
        o.max_s_theta = m
        o.t_max_s_theta = t
    fd = -surf[Surf.ADOT]
    if fd > o.fd_max:
        o.fd_max = fd
        o.t_fd_max = t
    for i in range(n):
        if y[i] < o.phi_min:
            o.phi_min = y[i]
        if y[i] > o.phi_max:
            o.phi_max = y[i]
    sv = solid_volume(y, pb.geo.vol)
    d = abs(sv - solid0) / solid0
    if d > o.solid_drift:
        o.solid_drift = d
    o.solid_final = sv


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def _linear_crossing(tk, frac, a0, dA, t_old, t, a_old, a_new):
    """tk, or, while tk is NaN, the time in the step [t_old, t] where a crosses a0 + frac dA
    (linear between the accepted states) if it does."""
    if tk != tk:
        target_a = a0 + frac * dA
        if (a_new - target_a) * dA >= 0.0:
            return t_old + (t - t_old) * (target_a - a_old) / (a_new - a_old)
    return tk


class Switch(NamedTuple):
    """The bracket of a surface-mode switch: g(0) = g0 < 0 and g(h) = g1 >= -ctol, where
    g = sign (c - target), c = F_free - F_d*; located to |g| <= ctol."""

    g0: float
    g1: float
    sign: float
    target: float
    ctol: float


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def _locate_switch(y, f0, h, t, rho, sw, mode, pb, sc):
    """The surface-mode switch inside the accepted step of length h: Illinois regula falsi
    (kernels.roots) on g(h) = sg (c(h) - target), c = F_free - F_d*, from the bracket sw
    (Switch) until |g| <= ctol; a trial that leaves the domain shrinks the bracket.  If no
    point gets within ctol, the bracket's end past the switch is taken.  The rows YNEW/FNEW of
    sc.vec and sc.work/sc.surf describe the step found.  Returns (its length, 1 if that step failed
    else 0, rhs calls)."""
    g0, g1, sg, target, ctol = sw
    fd_star = pb.amb.fd_star
    work = sc.work
    surf = sc.surf
    vecs = sc.vec
    nrhs = 0
    hlo, hhi, glo, ghi, side = step_bracket(h, g0, g1)
    hh = h
    ok = abs(ghi) <= ctol
    for _ in range(60):
        if ok:
            break
        hh = falsi_point(hlo, hhi, glo, ghi)
        if not (hh > hlo and hh < hhi):
            hh = 0.5 * (hlo + hhi)
        s2 = rkc2_stages(hh, rho, S_MAX)
        st2 = rkc2_step(y, f0, hh, s2, mode, pb, work, surf, vecs)
        nrhs += s2
        if st2 != 0:
            hhi = hh
            continue
        gx = sg * (surf[Surf.F_FREE] - fd_star - target)
        if abs(gx) <= ctol:
            ok = True
            break
        # the bracket with its positive end first (g(hhi) > 0 > g(hlo))
        hhi, hlo, ghi, glo, side = illinois_update(hh, gx, hhi, hlo, ghi, glo, side)
        if hhi - hlo <= 1e-14 * max(t, hhi):
            break
    if not ok:
        # the last trial is not within ctol: take the bracket end past the switch
        s2 = rkc2_stages(hhi, rho, S_MAX)
        st2 = rkc2_step(y, f0, hhi, s2, mode, pb, work, surf, vecs)
        nrhs += s2
        if st2 != 0:
            return hhi, 1, nrhs
        hh = hhi
    return hh, 0, nrhs


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def solve_loop(y, geo, mat, amb, ctl, obs, sc):
    """Integrate the paper's scheme from y (uniform equilibrium at t = 0) until settled.

    Whole loop in nopython.  Surface modes FREE/CAPPED with located switches: CAPPED -> FREE
    (the release; t_c) when F_free falls to F_d*; FREE -> CAPPED when F_free rises to
    (1 + rtol) F_d* (the margin avoids chattering where F_free grazes F_d*).
    geo: kernels.params.EulerGeometry; mat, amb: MATERIAL and AMBIENT records; ctl: the CONTROL
    record (a0, a_eq, tol: the step tolerance, h0, max_steps: accepted plus rejected steps).
    obs: a record of kernels.state.EULER_OBS (every field is reset here); sc: a
    kernels.params.Scratch of work (model.N_WORK_ROWS, N), vec (NVEC, N + 1), surf
    (model.N_SURF,), tmp (2,).  Returns a status code of kernels/status.py.
    """
    pb = Problem(geo, mat, amb)
    work, vecs, surf, tmp = sc
    fd_star = amb.fd_star
    a0, aeq, rtol, max_steps = ctl.a0, ctl.a_eq, ctl.tol, ctl.max_steps
    n1 = y.shape[0]
    n = n1 - 1
    f0 = vecs[Vec.F0]
    ynew = vecs[Vec.YNEW]
    fnew = vecs[Vec.FNEW]
    errv = vecs[Vec.ERR]
    eig = vecs[Vec.EIG]
    o = reset(obs, EULER_OBS_INIT)
    nrhs = 0
    has_cap = fd_star < math.inf
    surf[Surf.JS] = y[n] ** 3
    # int64 modes and counts, not literal constants: a literal argument is a compiled
    # specialisation of its own (tests/kernels/test_params.py checks one build per function)
    if rhs(y, np.int64(AUTO), pb, work, surf, f0) != 0:
        return S_INIT
    nrhs += 1
    o.fd_free_initial = surf[Surf.F_FREE]
    mode = CAPPED if surf[Surf.CAPPED] > 0.5 else FREE
    o.capped_at_start = 1.0 if mode == CAPPED else 0.0
    o.fd_initial = -surf[Surf.ADOT]
    solid0 = solid_volume(y, geo.vol)
    t = 0.0
    _observe(y, t, mode, pb, work, surf, tmp, o, solid0)
    c = surf[Surf.F_FREE] - fd_star if has_cap else -math.inf
    dA = aeq - a0
    a_scale = abs(dA)
    for i in range(n1):
        eig[i] = 0.0
    rho = spectral_radius(y, f0, mode, pb, work, surf, vecs, np.int64(50))
    nrhs += 50
    o.rho_evals += 1
    if rho <= 0.0:
        return S_INIT
    o.rho_max = rho
    h = ctl.h0
    since_rho = 0
    rejected_last = False
    need_rho = False
    steps = 0
    rejects = 0
    events = 0
    status = S_MAXSTEPS
    while steps + rejects < max_steps:
        if need_rho or since_rho >= RHO_EVERY:
            r = spectral_radius(y, f0, mode, pb, work, surf, vecs, np.int64(20))
            nrhs += 20
            o.rho_evals += 1
            if r > 0.0:
                rho = r
                if rho > o.rho_max:
                    o.rho_max = rho
            since_rho = 0
            need_rho = False
        s = rkc2_stages(h, rho, S_MAX)
        if s == S_MAX and h > rkc2_h_max(rho, S_MAX):
            h = rkc2_h_max(rho, S_MAX)
        st = rkc2_step(y, f0, h, s, mode, pb, work, surf, vecs)
        nrhs += s
        err = err_norm(y, errv, rtol, a_scale) if st == 0 else math.inf
        if not (err <= 1.0):
            rejects += 1
            h *= 0.25 if st != 0 or err != err or err > 1e6 else max(0.1, 0.8 * err ** (-1.0 / 3.0))
            rejected_last = True
            need_rho = True
            if h < 1e-300 or h < 1e-15 * max(t, 1e-300):
                status = S_HMIN
                break
            continue
        fac = 0.8 * err ** (-1.0 / 3.0) if err > 0.0 else 5.0
        fac = min(1.0 if rejected_last else 5.0, max(0.1, fac))
        h_next = h * fac
        rejected_last = False
        # surface-mode switch?
        switched = False
        if has_cap:
            c1 = surf[Surf.F_FREE] - fd_star
            target = 0.0 if mode == CAPPED else rtol * fd_star
            sg = -1.0 if mode == CAPPED else 1.0
            ctol = EVENT_TOL * fd_star
            if sg * (c1 - target) > -ctol:
                sw = Switch(sg * (c - target), sg * (c1 - target), sg, target, ctol)
                h, failed, nc = _locate_switch(y, f0, h, t, rho, sw, mode, pb, sc)
                nrhs += nc
                if failed:
                    status = S_DOMAIN
                    break
                switched = True
        # accept ynew
        t_old = t
        a_old = y[n]
        t += h
        for i in range(n1):
            y[i] = ynew[i]
        steps += 1
        since_rho += 1
        if switched:
            events += 1
            if mode == CAPPED:
                mode = FREE
                o.t_crossover = t
            else:
                mode = CAPPED
            need_rho = True
            # RHS of the new mode at the accepted state (F_0 of the next step)
            if rhs(y, mode, pb, work, surf, f0) != 0:
                status = S_DOMAIN
                break
            nrhs += 1
            h_next = max(h_next, h)
        else:
            for i in range(n1):
                f0[i] = fnew[i]
        c = surf[Surf.F_FREE] - fd_star if has_cap else -math.inf
        _observe(y, t, mode, pb, work, surf, tmp, o, solid0)
        # progress times (linear between accepted states)
        a_new = y[n]
        o.t50 = _linear_crossing(o.t50, 0.5, a0, dA, t_old, t, a_old, a_new)
        o.t90 = _linear_crossing(o.t90, 0.9, a0, dA, t_old, t, a_old, a_new)
        o.t99 = _linear_crossing(o.t99, 0.99, a0, dA, t_old, t, a_old, a_new)
        h = h_next
        # settled: a at a_eq and no longer moving (|da/dt| t small: not just passing through a_eq,
        # which a run whose solid volume drifted by more than ~SETTLE would do)
        still = abs(surf[Surf.ADOT]) * t <= 10.0 * SETTLE * a_scale
        if still and abs(a_new - aeq) <= SETTLE * a_scale:
            status = S_OK
            break
        if still and o.t99 == o.t99 and t > 10.0 * o.t99:
            # at rest away from a_eq: the grid's equilibrium moved because solid volume drifted
            status = S_STALLED
            break
    close_run(o, y[n], t, steps, rejects, nrhs)
    o.events = events
    return status
