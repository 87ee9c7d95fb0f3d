"""sweep.plot in a notebook: no backend switch (at import or when drawing), pyplot untouched, every
plotting function returns its Figure and draws into given axes or a given figure."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure
from support import REPO

from sweep import plot


def profiles_dataset():
    """A small synthetic fields Dataset (the layout of scene_fields)."""
    t = np.array([0.0, 1e-3, 1e-2])
    R = np.linspace(0.1, 1.0, 6)
    r = np.outer(1.0 + t, R)
    data = {name: (("time", "R"), np.sin(r + k)) for k, (name, _) in enumerate(plot.PROFILE_PANELS)}
    attrs = dict(mu0=-5e3, mu=0.0, fd_star=np.inf, omega_ratio=1.28e-4, alpha=250.0, chi=0.4, beta=1.5)
    return xr.Dataset(data, coords={"time": t, "R": R, "r": (("time", "R"), r)}, attrs=attrs | {"cells_fields": 6})


def curve_dataset():
    fd = np.array([1e2, 1e3, 1e4, 1e5])
    return xr.Dataset(
        {
            "status": ("fd_star", np.zeros(4, int)),
            "max_s_theta": ("fd_star", np.array([0.5, 1.0, 2.9, 10.0])),
            "max_s_theta_err": ("fd_star", np.full(4, 1e-3)),
            "t_crossover": ("fd_star", np.array([1.0, 0.1, 0.01, 0.001])),
        },
        coords={"fd_star": fd, "free_drying": ("fd_star", np.zeros(4, bool))},
        attrs={"title": "synthetic", "plot_kind": "max_stress_curve"},
    )


def test_importing_and_drawing_leave_the_backend_and_pyplot_alone(tmp_path):
    """In a fresh process whose backend is set to svg (as a notebook sets its own): importing
    sweep.plot and drawing a figure keep that backend, and pyplot is never imported."""
    code = f"""
import sys, matplotlib
matplotlib.use("svg")
import sweep.plot, sweep.paper_figures
from sweep.plot import profiles
assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
sys.path[:0] = [{str(REPO / "tests")!r}, {str(REPO / "tests" / "sweep")!r}]
from test_plot_api import profiles_dataset
fig = profiles(profiles_dataset(), {str(tmp_path / "p.png")!r})
print(type(fig).__name__, matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["Figure", "svg", "False"]
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_profiles_returns_the_figure_and_draws_into_given_ones(tmp_path):
    ds = profiles_dataset()
    fig = plot.profiles(ds)
    assert isinstance(fig, Figure) and len(fig.axes) == 6 and fig.axes[0].lines
    own = Figure()
    assert plot.profiles(ds, fig=own) is own and len(own.axes) == 6
    host = Figure()
    axes = host.subplots(3, 2)
    assert plot.profiles(ds, axes=axes) is host and all(a.lines for a in axes.flat)
    with pytest.raises(plot.PlotError, match="6 panels; got 2 axes"):
        plot.profiles(ds, axes=axes.flat[:2])
    out = tmp_path / "p.svg"
    plot.profiles(ds, out)
    assert out.read_text().lstrip().startswith("<?xml")


def test_max_stress_curve_draws_on_a_given_axes():
    ds = curve_dataset()
    fig = plot.max_stress_curve(ds)
    assert isinstance(fig, Figure)
    host = Figure()
    ax = host.add_subplot(1, 2, 2)
    assert plot.max_stress_curve(ds, ax=ax) is host
    assert ax.get_xscale() == "log" and ax.lines  # drawn there; the twin axis for t_c added beside it
    assert len(host.axes) == 2
