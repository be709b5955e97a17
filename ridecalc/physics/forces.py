"""Compiled force evaluations of the half car shared by the quasi-static solver, the time-domain
kernel and the linearisation: a corner's suspension force at the wheel, and the axle aero loads.

They read the parameter records of :mod:`ridecalc.physics.car` (``CarArrays``) and call the element laws of
:mod:`ridecalc.physics.elements` and the surfaces of :mod:`ridecalc.physics.aero`; nothing here is a second
implementation of an element.
"""

from __future__ import annotations

from numba import njit

from ridecalc.physics.aero import decay_factor, eval_surface, eval_surface_value
from ridecalc.physics.elements import (
    MM,
    motion_ratio_map,
    spring_unit_force,
    third_element_force,
)

# what axle_aero writes, by name: loads [N], their slopes [N/m], the map values [m^2, fraction]
AERO_OUT = ("fz_f", "fz_r", "drag", "dfzf_dfrh", "dfzf_drrh", "dfzr_dfrh", "dfzr_drrh", "ddrag_dfrh", "ddrag_drrh",
            "czs", "cds", "balance")
AO = {name: i for i, name in enumerate(AERO_OUT)}
(A_FZF, A_FZR, A_DRAG, A_DFZF_DFRH, A_DFZF_DRRH, A_DFZR_DFRH, A_DFZR_DRRH, A_DDRAG_DFRH, A_DDRAG_DRRH, A_CZS, A_CDS,
 A_BAL) = (AO[n] for n in AERO_OUT)
NAO = len(AERO_OUT)


@njit(cache=True, inline="always", error_model="numpy")
def wheel_force(c, dtab, w):
    """Suspension force at one wheel [N], its rate [N/m] at wheel travel ``w`` (Eq. 13), including
    that wheel's half of the axle's third element, dD/dW = 1/MR there (for the damper) and the
    spring's deflection D [m]: ``c`` is the corner's CORNER record, ``dtab`` its motion-ratio table."""
    sp = c.spring
    d, s, ds = motion_ratio_map(w, dtab)
    f, k = spring_unit_force(d, sp.preload, sp.k, sp.d_bump, sp.e1, sp.e2, sp.e3, sp.e4, sp.k_stop)
    fw = f * s
    kw = k * s * s + f * ds
    t = c.third
    if t.mr > 0.0:  # a third element (its motion ratio; none: 0)
        f3, k3 = third_element_force(w, t.mr, t.preload, t.k, t.d_engage, t.d_bump, t.e1, t.e2, t.e3, t.e4,
                                     sp.k_stop)
        fw += 0.5 * f3
        kw += 0.5 * k3
    return fw, kw, s, d


@njit(cache=True, inline="always", error_model="numpy")
def axle_loads(car, b, frh, rrh, v):
    """Front and rear axle downforce and drag [N] at ride heights ``frh``, ``rrh`` [m] and speed
    ``v`` [m/s]: the values of :func:`axle_aero` without its slopes (the time-domain kernel)."""
    body = car.body[b]
    q = 0.5 * body.rho * v * v
    x = frh / MM
    y = rrh / MM
    cz = (eval_surface_value(car.czs_x, car.czs_y, car.czs_c, x, y) + body.czs_wing) * body.czs_scale
    cd = (eval_surface_value(car.cds_x, car.cds_y, car.cds_c, x, y) + body.cds_wing) * body.cds_scale
    ab = eval_surface_value(car.bal_x, car.bal_y, car.bal_c, x, y) + body.bal_wing + body.bal_shift
    inv_a = body.inv_decay
    dfac, _ = decay_factor(frh, car.corner[b, 0].rh_ref, inv_a)
    dfac_r, _ = decay_factor(rrh, car.corner[b, 1].rh_ref, inv_a)
    return q * cz * ab * dfac, q * cz * (1.0 - ab) * dfac_r, q * cd


@njit(cache=True, error_model="numpy")
def axle_aero(car, b, frh, rrh, v, out):
    """Quasi-static aero at ride heights ``frh``, ``rrh`` [m] and speed ``v`` [m/s] (Eqs. 4-8, 16-19).

    Fills ``out`` (``AERO_OUT`` names its entries) with the front and rear axle downforce and the
    drag [N], their slopes per metre of FRH and RRH [N/m], CzS, CdS [m^2] and the map's front share
    (before decay).
    """
    body = car.body[b]
    q = 0.5 * body.rho * v * v
    x = frh / MM
    y = rrh / MM
    cz, czx, czy = eval_surface(car.czs_x, car.czs_y, car.czs_c, x, y)
    cd, cdx, cdy = eval_surface(car.cds_x, car.cds_y, car.cds_c, x, y)
    ab, abx, aby = eval_surface(car.bal_x, car.bal_y, car.bal_c, x, y)
    # a setup's own wing angles (Eq. 3) beyond the maps', then the correlation to the track
    # (aero.correlation), after every other map transform
    cz += body.czs_wing
    cd += body.cds_wing
    ab += body.bal_wing
    kz, kd = body.czs_scale, body.cds_scale
    cz, czx, czy = cz * kz, czx * kz, czy * kz
    cd, cdx, cdy = cd * kd, cdx * kd, cdy * kd
    ab += body.bal_shift
    inv_a = body.inv_decay
    dfac, ddf = decay_factor(frh, car.corner[b, 0].rh_ref, inv_a)
    dfac_r, ddr = decay_factor(rrh, car.corner[b, 1].rh_ref, inv_a)
    # per-metre slopes of the map quantities
    czx /= MM
    czy /= MM
    cdx /= MM
    cdy /= MM
    abx /= MM
    aby /= MM
    f0 = q * cz * ab
    r0 = q * cz * (1.0 - ab)
    out[A_FZF] = f0 * dfac
    out[A_FZR] = r0 * dfac_r
    out[A_DRAG] = q * cd
    out[A_DFZF_DFRH] = q * (czx * ab + cz * abx) * dfac + f0 * ddf
    out[A_DFZF_DRRH] = q * (czy * ab + cz * aby) * dfac
    out[A_DFZR_DFRH] = q * (czx * (1.0 - ab) - cz * abx) * dfac_r
    out[A_DFZR_DRRH] = q * (czy * (1.0 - ab) - cz * aby) * dfac_r + r0 * ddr
    out[A_DDRAG_DFRH] = q * cdx
    out[A_DDRAG_DRRH] = q * cdy
    out[A_CZS] = cz
    out[A_CDS] = cd
    out[A_BAL] = ab
