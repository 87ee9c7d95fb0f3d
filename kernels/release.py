"""The surface-mode events of kernels.solve: the release of the evaporation limit (CAPPED ->
FREE, where c = F_free - F_d* falls through 0) defines t_crossover, so the step that crosses it is
shortened by Illinois regula falsi on the step length (kernels.roots) until a step ends on it;
``switched`` records a switch in the observables.
"""

from numba import njit

from .fv import FREE
from .roots import falsi_point, illinois_update, step_bracket
from .state import Surf, Vec
from .stepcontrol import trial

# The release search: Illinois on the step length until |c| <= RELEASE_C_TOL F_d* or the bracket
# is below RELEASE_H_TOL h, at most RELEASE_ITERS trial steps.
RELEASE_ITERS = 40
RELEASE_C_TOL = 1e-10
RELEASE_H_TOL = 1e-10


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def locate_release(rn, mode, h, c_old, c_new, v, surf_guess):
    """The release inside the accepted CAPPED step of length h from v, where c = F_free - F_d*
    falls from c_old > 0 to c_new < 0: Illinois regula falsi on the step length (kernels.roots),
    each point a trial step from v; every accepted trial replaces the rows (VNEW, FNEW).  Ends
    when |c| <= RELEASE_C_TOL F_d*, the bracket is below RELEASE_H_TOL h, or a trial fails (the
    best bracketing step found so far stands).  Returns (its step length, c there, rhs calls)."""
    n = v.shape[0]
    vec = rn.sc.vec
    surf = rn.sc.surf
    f0 = vec[Vec.F0]
    vnew = vec[Vec.VNEW]
    fnew = vec[Vec.FNEW]
    best = vec[Vec.VBEST : Vec.FBEST + 1]
    vbest = vec[Vec.VBEST]
    fbest = vec[Vec.FBEST]
    fd_star = rn.pb.amb.fd_star
    h_used = h
    nrhs = 0
    h_lo, h_hi, c_lo, c_hi, side = step_bracket(h, c_old, c_new)
    for _ in range(RELEASE_ITERS):
        if abs(c_new) <= RELEASE_C_TOL * fd_star or (h_hi - h_lo) <= RELEASE_H_TOL * h or c_lo <= 0.0:
            break
        he = falsi_point(h_lo, h_hi, c_lo, c_hi)
        st, err, nc = trial(rn, mode, he, v, f0, surf_guess, best)
        nrhs += nc
        if st != 0 or not (err <= 1.0):
            break
        h_used = he
        for i in range(n):
            vnew[i] = vbest[i]
            fnew[i] = fbest[i]
        c_new = surf[Surf.F_FREE] - fd_star
        h_lo, h_hi, c_lo, c_hi, side = illinois_update(he, c_new, h_lo, h_hi, c_lo, c_hi, side)
    return h_used, c_new, nrhs


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def switched(o, mode, t_event, surf):
    """The observers of a switch of the surface mode to ``mode`` at t_event (surf from the rhs
    call in the new mode at the state there)."""
    o.events += 1.0
    if mode == FREE:
        # t_crossover is the FIRST release: the change from transport-away-limited to
        # transport-within-limited drying.  Converged runs never re-engage (recaps = 0 in
        # every test and benchmark scene at default settings); loose-tolerance runs can,
        # on integration noise, and a 'last release' would then land arbitrarily late.
        if o.t_crossover != o.t_crossover:
            o.t_crossover = t_event
            o.phi_s_crossover = 1.0 - 1.0 / surf[Surf.JS]  # the surface sees mu_star from here
        o.t_crossover_last = t_event
    else:
        o.ever_capped = 1.0
        if o.t_crossover == o.t_crossover:
            o.recaps += 1.0
