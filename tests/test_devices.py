"""The paper's next step, begun: a heave damper on the third element's travel (#27)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS

import ridecalc


def with_heave_damper(tmp_path, name, front):
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\nname: {name}\nsuspension:\n  front:\n{front}")
    return ridecalc.load_setup(p)


def test_a_heave_damper_is_the_corner_damper_it_replaces(tmp_path):
    """On a half car's axle the corners and the third element share one travel: a corner damper c
    at motion ratio MR (each wheel c/MR^2) is a heave damper 2 c mr^2 / MR^2 at the third
    element's ratio mr. Same modes at every speed, same time-domain run."""
    mr_corner, mr3 = 1.6, 1.2
    k = 2 * mr3 ** 2 / mr_corner ** 2
    corner = with_heave_damper(tmp_path, "corner", "    damper: {bump_n_s_per_mm: 8, rebound_n_s_per_mm: 12}\n")
    heave = with_heave_damper(tmp_path, "heave", "    damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}\n"
                              f"    third_element: {{spring_n_per_mm: 0, motion_ratio: {mr3}, damper: "
                              f"{{bump_n_s_per_mm: {8 * k}, rebound_n_s_per_mm: {12 * k}}}}}\n")
    a, b = ridecalc.stability(corner), ridecalc.stability(heave)
    for col in ("heave_hz", "heave_zeta", "pitch_hz", "pitch_zeta", "front_hop_hz", "rear_hop_zeta"):
        np.testing.assert_allclose(b[col], a[col], rtol=1e-6, atol=1e-9, equal_nan=True, err_msg=col)
    assert b.summary["onset_kph"] == pytest.approx(a.summary["onset_kph"], abs=1e-6)
    ra, rb = ridecalc.simulate(corner, seeds=1, duration_s=6), ridecalc.simulate(heave, seeds=1, duration_s=6)
    np.testing.assert_allclose(rb.frh_mm, ra.frh_mm, rtol=0, atol=1e-6)
    # and without the corner damper nor the heave damper the front is less damped: it acts
    none = with_heave_damper(tmp_path, "none", "    damper: {bump_n_s_per_mm: 0, rebound_n_s_per_mm: 0}\n")
    assert np.nanmin(ridecalc.stability(none).front_hop_zeta) < np.nanmin(b.front_hop_zeta)


def test_check_shows_the_heave_damper(tmp_path):
    s = with_heave_damper(tmp_path, "h", "    third_element: {spring_n_per_mm: 50, damper: {bump_n_s_per_mm: 5, "
                                         "rebound_n_s_per_mm: 7}}\n")
    from ridecalc.analysis import mapinfo

    rows = dict((r[0], r[1]) for r in mapinfo.check_report(s)[0].rows)
    assert rows["suspension.front.third_element.damper.bump_n_s_per_mm"] == 5
    assert ridecalc.set_values(s, {"suspension.front.third_element.damper.rebound_n_s_per_mm": 9}) \
        .suspension.front.third_element.damper.rebound_n_s_per_mm == 9
