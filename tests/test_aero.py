"""Map fits, decay functions and map files."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT, write_grid
from hypothesis import given, settings
from hypothesis import strategies as st

from ridecalc.input.mapfile import read_map
from ridecalc.physics import aero

FRH = np.arange(0, 25.1, 2.5)
RRH = np.arange(5, 60.1, 5.0)


def _eq2(a, f, r):
    return sum(c * f ** p * r ** q for c, (p, q) in zip(a, aero.EQ2_POWERS))


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1e-3, 1e-3), min_size=9, max_size=9), st.floats(50, 150))
def test_polynomial_fit_is_exact_on_an_eq2_map(tmp_path_factory, higher, const):
    scale = np.array([1e-3, 1e-4, 1e-4, 1e-4, 1e-2, 1e-2, 1e-2, 1, 1])
    a = np.r_[np.array(higher) * scale, const]
    ff, rr = np.meshgrid(FRH, RRH, indexing="ij")
    path = write_grid(tmp_path_factory.mktemp("m") / "m.csv", FRH, RRH, _eq2(a, ff, rr))
    surf = aero.fit(read_map(path), "polynomial")
    np.testing.assert_allclose(surf.eq2, a, rtol=1e-6, atol=1e-9)
    pts = np.array([[3.3, 17.0], [24.0, 59.0], [-2.0, 70.0]])  # inside and outside the domain
    np.testing.assert_allclose(surf(pts[:, 0], pts[:, 1]), _eq2(a, pts[:, 0], pts[:, 1]), rtol=1e-9)
    assert np.abs(surf.residuals).max() < 1e-8


def test_polynomial_derivatives_match_finite_differences():
    surf = aero.fit(read_map(ROOT / "aero_maps/gp2_czs.csv"), "polynomial")
    for f, r in [(3.0, 12.0), (14.0, 35.0), (22.0, 55.0)]:
        v, dx, dy = surf(f, r, derivatives=True)
        h = 1e-5
        assert dx == pytest.approx((surf(f + h, r) - surf(f - h, r)) / (2 * h), rel=1e-6)
        assert dy == pytest.approx((surf(f, r + h) - surf(f, r - h)) / (2 * h), rel=1e-6)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_interpolation_passes_through_the_grid(method):
    data = read_map(ROOT / "aero_maps/gp2_cds.csv")
    surf = aero.fit(data, method)
    np.testing.assert_allclose(surf(data.frh_mm, data.rrh_mm), data.values, atol=1e-12)


def test_cubic_matches_scipy_spline_between_nodes():
    from scipy.interpolate import RectBivariateSpline

    data = read_map(ROOT / "aero_maps/gp2_cds.csv")
    fa, ra, v = data.grid
    spl = RectBivariateSpline(fa, ra, v, kx=3, ky=3, s=0)
    surf = aero.fit(data, "cubic")
    f, r = np.meshgrid(np.linspace(0, 25, 37), np.linspace(5, 60, 41), indexing="ij")
    np.testing.assert_allclose(surf(f, r), spl.ev(f, r), atol=1e-10)
    np.testing.assert_allclose(surf(f, r, derivatives=True)[1], spl.ev(f, r, dx=1), atol=1e-9)


def test_linear_is_bilinear_between_nodes():
    data = read_map(ROOT / "aero_maps/gp2_balance.csv")
    surf = aero.fit(data, "linear")
    # midpoint of the first cell = mean of its corners
    fa, ra, v = data.grid
    assert surf(1.25, 7.5) == pytest.approx(v[:2, :2].mean(), abs=1e-12)


def test_bundled_czs_has_the_missing_cell_and_it_is_skipped():
    data = read_map(ROOT / "aero_maps/gp2_czs.csv")
    assert len(data.missing) == 1
    m = data.missing[0]
    assert (m.frh_mm, m.rrh_mm) == (5.0, 30.0)
    assert data.values.size == 11 * 12 - 1
    # the fit fills it between its neighbours (97.7 left, 97.3 right, 98.9 above, 96.5 below)
    surf = aero.fit(data, "polynomial")
    assert 96.5 < float(surf(5.0, 30.0)) < 98.9
    # the interpolating fits fill it from the polynomial fit
    assert float(aero.fit(data, "cubic")(5.0, 30.0)) == pytest.approx(float(surf(5.0, 30.0)))


def test_tidy_scattered_points(tmp_path):
    rng = np.random.default_rng(3)
    f = rng.uniform(0, 25, 60)
    r = rng.uniform(5, 60, 60)
    a = np.r_[0, 0, 0, 0, 1e-3, 2e-3, -1e-3, -0.3, 0.2, 90.0]
    lines = ["frh_mm,rrh_mm,czs_m2,cds_m2"] + [f"{x},{y},{_eq2(a, x, y)},1.0" for x, y in zip(f, r)]
    (tmp_path / "t.csv").write_text("\n".join(lines) + "\n")
    data = read_map(tmp_path / "t.csv", "czs_m2")
    surf = aero.fit(data, "polynomial")
    np.testing.assert_allclose(surf.eq2, a, atol=1e-8)
    with pytest.raises(Exception, match="grid"):
        aero.fit(data, "cubic")


@pytest.mark.parametrize("rh, expected", [(14.0, 1.0), (20.0, 1.0), (7.0, 0.5 ** (1 / 7)), (0.0, 0.0), (-1.0, 0.0)])
def test_decay_function(rh, expected):
    f, d = aero.decay_factor(rh * 1e-3, 14e-3, 1 / 7)
    assert f == pytest.approx(expected)


def test_decay_derivative_and_switch_off():
    f, d = aero.decay_factor(5e-3, 14e-3, 1 / 7)
    h = 1e-9
    num = (aero.decay_factor(5e-3 + h, 14e-3, 1 / 7)[0] - aero.decay_factor(5e-3 - h, 14e-3, 1 / 7)[0]) / (2 * h)
    assert d == pytest.approx(num, rel=1e-6)
    assert aero.decay_factor(-1e-3, 14e-3, 0.0) == (1.0, 0.0)


def test_wing_delta_eq3():
    assert aero.wing_delta([0.01, 0.1, 0.5], 0.2, 3.0) == pytest.approx(0.09 + 0.3 + 0.5 + 0.2)


def test_a_surface_called_from_python_gives_the_kernels_bits():
    """Surface.__call__ (numpy, for fits, reports and plots) and the compiled eval_surface the
    solver and the kernel use: the same values and slopes to the last bit, inside and outside."""
    from ridecalc.input.config import load_setup
    from ridecalc.physics.aero import eval_surface
    from ridecalc.analysis.aeromaps import load as load_maps

    s = load_setup(ROOT / "configs" / "setup1_baseline.yaml")
    rng = np.random.default_rng(7)
    for fit in ("polynomial", "cubic", "rbf"):
        maps = load_maps(s.model_copy(update={"aero": s.aero.model_copy(update={"fit": fit})}))
        for surf in (maps.czs, maps.balance):
            x0, x1, y0, y1 = surf.domain
            x, y = rng.uniform(x0 - 5, x1 + 5, 50), rng.uniform(y0 - 5, y1 + 5, 50)
            got = np.array(surf(x, y, derivatives=True))
            want = np.array([eval_surface(surf.x_edges, surf.y_edges, surf.coeffs, a, b) for a, b in zip(x, y)]).T
            assert np.array_equal(got, want)
