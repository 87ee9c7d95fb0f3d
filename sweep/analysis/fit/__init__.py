"""Fit the model to measured beads: material parameters with standard errors from a(t) data.

Data (``read_curve``): one experiment per CSV file, a header naming each column and its unit,
``time [min], radius [mm]`` (any pint unit of the right dimension: s, min, h; m, mm, um), or
``diameter [mm]`` instead of the radius (halved on reading; plots and residuals stay in diameters),
and optionally ``sigma [mm]``, the per-point standard uncertainty of the measured column.  Blank lines
and lines starting with ``#`` are skipped.  Every problem is one line naming the file, the line and
the column (``CurveError``).

Conditions of each experiment: initial and ambient relative humidity (``rh0``, ``rh``; or the
dimensionless ``mu0``, ``mu``; mu* = ln(RH)/omega_ratio, so an RH condition moves with omega_ratio),
the kind (swelling or drying: from the conditions, else from the trend of the data; the two must
agree) and any per-bead fixed parameter.  Defaults by kind: swelling from RH 60 % into water (the
paper's assumption for its beads, Sec. III.A); drying from water (RH 100 %), the room's RH has no
default.  A small TOML file beside the data (``DATA.toml`` for ``DATA.csv``) may hold them for that
bead: ``kind``, ``rh0``, ``rh``, ``mu0``, ``mu`` and fixed parameter values (``a_d = "0.81 mm"``); they
override the values given for all files.

Parameters (``PARAMS``): omega_ratio, k0, chi, alpha, beta, fd_star (dimensionless evaporation limit)
or drying_rate (the same limit in m/s: F_d* = rate tau / a_d), a_d (dry radius), t_offset (the time
on the data's clock at which the ambient changed: model time = (t - t_offset)/tau).  ``free``:
names, shared by all files (one k0 for all beads), or ``NAME@each`` for one value per file
(``"omega_ratio@each,k0"``, the paper's procedure).  ``fixed``: values, SI numbers or strings with
units (``"0.80 mm"``).  Neither free nor fixed: the default (the paper's material; fd_star = inf,
free drying; t_offset = 0; a_d has none).

Method: ``scipy.optimize.least_squares`` (trust-region reflective, bounded, x_scale="jac") in
ln(parameter) (chi and t_offset linear: chi may be <= 0, t_offset of either sign).  Residuals are
model minus data radius at the data times, from ``run_scene``'s ``times`` (the integrator's dense
output; no interpolation of stored steps), divided by sigma when given.  Scenes run on one fixed grid
per file during the fit so that the residuals are smooth in the parameters (a grid ladder could
switch levels inside a finite difference: a jump of the size of the grid error).

Scene tolerance ``a_rtol`` (finer than the data noise): a model error d common to all n points moves
a fitted parameter by about d sqrt(n)/noise of its standard errors, so a_rtol = noise/(10 sqrt(n))
(clipped to [1e-5, 1e-3]) keeps that bias near 0.1 standard error; noise = the median sigma/radius,
or without sigma estimated from the data (each point against the line through its neighbours,
median absolute deviation).  The grid: 24, 48, 96, ... cells until the a(t) of N and N/2 cells at
the data times differ by less than 3 a_rtol (relative; second order: the error of N is about a third
of the difference); time integration rtol = a_rtol/4.  The grid is checked again at the best fit
and the fit continues on a doubled grid when it no longer meets a_rtol.

Jacobian: forward differences with the step diff_step = sqrt(time rtol) in ln p (relative), in
units of the data's time span for t_offset (the step that balances integration noise tol/h against
truncation h; measured on swelling at 192 cells: the forward difference in ln omega_ratio is within
1.3e-3 of a central one at h = 3e-3 and shows no integration noise down to h = 3e-5).  Columns that
change only the time scale or the size (k0, t_offset, a_d in swelling) need no new solve: their
times are asked from the same scene (the step sequence does not depend on the requested times).
Columns are solved one after another: a process pool costs more than it saves here (measured on
two cores: 3.3 s to start two workers that load numba's cache; then 8 solves of a 192-cell
swelling scene took 0.19 s on two workers and 0.10 s in one process).

Result (``FitResult``, ``as_dict`` = the CLI's ``--json``): values and standard errors in SI, from
the Jacobian at the optimum, cov = (J^T J)^-1 s^2 with the residual variance s^2 = sum r^2/(n - p),
or, when every file gives sigma, cov = (J^T J)^-1 with chi^2 and no rescaling (``covariance``, a
pure function of the Jacobian and the residuals); the covariance in SI (``FitResult.covariance``,
ordered as ``names``) and the correlation matrix as {name: {name: r}}; residual RMS (SI in
``rms``; per file also in the data's unit);
number of scene solves; wall time; warnings in words (|r| > 0.99, a rank-deficient Jacobian, a
parameter at a bound or not determined by the data, chi^2 inconsistent with the given sigma, grid
error at the optimum above a_rtol).  Status: "ok", "not_converged" (the solve budget ran out) or
"failed" (a scene failed at the start or no valid step was found: ``message`` says which).  The solve
budget ``max_solves`` counts every solve (starting values, grid choice, the fit); the curves at
the best fit take one more per file.

Modules: ``parameters`` (the parameter table, parsing values and ``free``), ``data`` (CSV and spec
files, ``Experiment``, the noise estimate), ``problem`` (conditions, the residual problem, bounds,
the grid per file), ``start`` (starting values), ``uncertainty`` (``covariance``), ``report``
(``FitResult``), ``driver`` (``fit`` and the least-squares loop).
"""

from sweep.analysis.fit.data import (
    COLUMN_NAMES,
    MIN_POINTS,
    Curve,
    CurveError,
    Experiment,
    load_experiment,
    noise_estimate,
    read_curve,
    read_spec,
    spec_path,
)
from sweep.analysis.fit.driver import MAX_SOLVES, fit
from sweep.analysis.fit.parameters import (
    ALLOWED_WORDS,
    CONDITIONS,
    EXAMPLES,
    KINDS,
    PARAMS,
    FitError,
    FitInputError,
    Param,
    parse_free,
    parse_value,
)
from sweep.analysis.fit.report import FitResult
from sweep.analysis.fit.start import omega_ratio_from_size
from sweep.analysis.fit.uncertainty import Covariance, covariance

__all__ = [
    "ALLOWED_WORDS",
    "COLUMN_NAMES",
    "CONDITIONS",
    "EXAMPLES",
    "KINDS",
    "MAX_SOLVES",
    "MIN_POINTS",
    "PARAMS",
    "Covariance",
    "Curve",
    "CurveError",
    "Experiment",
    "FitError",
    "FitInputError",
    "FitResult",
    "Param",
    "covariance",
    "fit",
    "load_experiment",
    "noise_estimate",
    "omega_ratio_from_size",
    "parse_free",
    "parse_value",
    "read_curve",
    "read_spec",
    "spec_path",
]
