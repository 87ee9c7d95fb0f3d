"""Named bundles of the compiled kernels' arguments (a plain-data module: nothing here is compiled).

Scalars travel as numpy structured records, one per idea, read by field name in nopython code
(``mat.w``, ``amb.fd_star``, ``ctl.tol``): ``MATERIAL`` (the gel), ``AMBIENT`` (what the surface
sees), ``CONTROL`` (the scene's change and the time loop's step control).  Arrays travel as
NamedTuples: ``Geometry`` (the reference grid), ``Scratch`` (the solver's work arrays),
``Outputs`` (what a run reports into) and ``Snapshots`` (dense output).

Why records for the scalars: numba types a record by its dtype, so every bundle is one type and
a kernel is compiled once for it; a field read is one load at a fixed offset (the kernels copy
the fields they use in a loop into locals first, so the arithmetic is that of positional
floats, bit for bit).  A bundle passed where another is expected does not compile: the kernel
reads a field the other record does not have (tests/kernels/test_params.py).  The constructors
take keywords only, so a call site names every value.  The measured comparison with
NamedTuples, ``jitclass`` and ``StructRef``: docs/kernels.md.
"""

from typing import NamedTuple

import numpy as np

F8 = np.float64

MATERIAL = np.dtype([("w", F8), ("alpha", F8), ("chi", F8), ("beta", F8)], align=True)
AMBIENT = np.dtype([("mu_star", F8), ("fd_star", F8)], align=True)
CONTROL = np.dtype(
    [
        ("a0", F8),
        ("a_eq", F8),
        ("tol", F8),
        ("h0", F8),
        ("t_max", F8),
        ("max_steps", np.int64),
        ("settle", F8),
        ("peak_drop", F8),
    ],
    align=True,
)


def _record(dtype, values: dict):
    return np.array([tuple(values[name] for name in dtype.names)], dtype=dtype)[0]


def material(*, w: float, alpha: float, chi: float, beta: float):
    """The gel: omega ratio w, alpha, chi and the permeability exponent beta (MODEL.md)."""
    return _record(MATERIAL, dict(w=w, alpha=alpha, chi=chi, beta=beta))


def ambient(*, mu_star: float, fd_star: float):
    """What the surface sees: the ambient chemical potential mu* and the evaporation limit F_d*."""
    return _record(AMBIENT, dict(mu_star=mu_star, fd_star=fd_star))


def control(
    *,
    a0: float,
    a_eq: float,
    tol: float,
    h0: float,
    t_max: float,
    max_steps: int,
    settle: float = 0.0,
    peak_drop: float = 0.0,
):
    """The scene's change (radius a0 -> a_eq) and the time loop's step control: the error
    tolerance, the first step h0, t_max, the step budget, the settling fraction and peak_drop
    (> 0: stop at a final stress peak, kernels.solve)."""
    return _record(
        CONTROL,
        dict(a0=a0, a_eq=a_eq, tol=tol, h0=h0, t_max=t_max, max_steps=max_steps, settle=settle, peak_drop=peak_drop),
    )


class Geometry(NamedTuple):
    """The reference grid (kernels.grid.geometry): solid volume per cell and its reference centres."""

    dvref: np.ndarray
    Rc: np.ndarray


class Scratch(NamedTuple):
    """The solver's work arrays (kernels.state.scratch): work (N_WORK_ROWS, N), vec (NVEC, N),
    surf (N_SURF,), tmp (2,)."""

    work: np.ndarray
    vec: np.ndarray
    surf: np.ndarray
    tmp: np.ndarray


class Outputs(NamedTuple):
    """What a run reports into: the sorted request times and a(t) there, the trace rows and the
    observables' record array (kernels.state.OBS.new())."""

    times: np.ndarray
    a_at: np.ndarray
    trace: np.ndarray
    obs: np.ndarray


class Snapshots(NamedTuple):
    """Dense output: the sorted field times t and the state there, v (len(t), N)."""

    t: np.ndarray
    v: np.ndarray


class Problem(NamedTuple):
    """What a right-hand side reads besides the state: the grid (``Geometry``, or the paper
    grid's ``EulerGeometry``), the MATERIAL and the AMBIENT records."""

    geo: NamedTuple
    mat: np.void
    amb: np.void


class EulerGeometry(NamedTuple):
    """The paper's uniformly stretched unit grid (kernels.eulerian.model.geometry): faces,
    centres, cell volumes / a^3."""

    xf: np.ndarray
    xc: np.ndarray
    vol: np.ndarray


class Tridiag(NamedTuple):
    """A tridiagonal matrix by its diagonals: lo (sub), di, up (super), N each."""

    lo: np.ndarray
    di: np.ndarray
    up: np.ndarray


def problem(geo, mat, amb) -> Problem:
    """Problem(geo, mat, amb), checked: each record of its own dtype (a swapped pair is refused
    here, before numba would refuse it at compile time)."""
    if getattr(mat, "dtype", None) != MATERIAL or getattr(amb, "dtype", None) != AMBIENT:
        raise TypeError("problem(geo, mat, amb): mat must be a params.material(), amb a params.ambient() record")
    return Problem(geo, mat, amb)


class Run(NamedTuple):
    """What every part of kernels.solve's loop reads, built once by solve_scene: the method
    code, the Problem, the CONTROL record, the Scratch, the Jacobian's diagonals (rows of
    sc.vec) and the observables' record."""

    method: int
    pb: Problem
    ctl: np.void
    sc: Scratch
    jac: Tridiag
    o: np.void


def problem_of(dvref, Rc, *, w: float, alpha: float, chi: float, beta: float, mu_star: float, fd_star: float):
    """The Problem of the Lagrangian grid (dvref, Rc) with its material and ambient, every value
    by name."""
    mat = material(w=w, alpha=alpha, chi=chi, beta=beta)
    return Problem(Geometry(dvref, Rc), mat, ambient(mu_star=mu_star, fd_star=fd_star))
