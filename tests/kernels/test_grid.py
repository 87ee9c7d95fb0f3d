"""Reference grids (kernels/grid.py): the clustered grid and the skin grid of fast-drying peak runs."""

import numpy as np
import pytest

from kernels import grid


@pytest.mark.parametrize("cells,r_skin", [(24, 0.9), (176, 0.8875), (352, 0.5), (100, 0.05), (1600, 0.995)])
def test_skin_grid_has_equal_widths_in_the_skin_and_a_graded_core(cells, r_skin):
    R = grid.skin_faces(cells, r_skin)
    w = np.diff(R)
    assert R.shape == (cells + 1,) and R[0] == 0.0 and R[-1] == 1.0
    assert np.all(w > 0.0)
    n_skin = int(round(0.9 * cells))
    h = (1.0 - r_skin) / n_skin
    np.testing.assert_allclose(w[-n_skin:], h, rtol=1e-9)  # uniform in [r_skin, 1]
    assert R[cells - n_skin] == pytest.approx(r_skin, abs=1e-12)
    core = w[: cells - n_skin]
    assert core.sum() == pytest.approx(r_skin, rel=1e-12)
    if (cells - n_skin) * h < r_skin:
        # geometric, widest at the centre, continuing the skin's width h at r_skin with the same ratio
        q = core[-1] / h
        assert q > 1.0
        np.testing.assert_allclose(core[:-1] / core[1:], q, rtol=1e-6)
    else:
        np.testing.assert_allclose(core, r_skin / (cells - n_skin))  # a thin core: uniform, finer than h


def test_doubling_the_skin_grid_halves_its_skin_cells():
    a, b = grid.skin_faces(160, 0.88), grid.skin_faces(320, 0.88)
    assert np.diff(b)[-1] == pytest.approx(np.diff(a)[-1] / 2.0, rel=1e-12)
    # the same family: the coarse faces' skin part is every other fine face
    np.testing.assert_allclose(a[-145:], b[-289::2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, 1.5])
def test_skin_grid_rejects_a_skin_radius_outside_the_sphere(bad):
    with pytest.raises(ValueError, match=r"r_skin .* allowed range \(0, 1\)"):
        grid.skin_faces(50, bad)
