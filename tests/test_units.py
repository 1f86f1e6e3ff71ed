"""Unit consistency: the same arm in other units gives indices that scale as the units say.

Lengths scaled by ``lam`` (m -> mm: 1000), masses by ``mu`` (kg -> g: 1000). Time is unchanged, so a torque scales by
``mu * lam**2``, a force by ``mu * lam``, an acceleration (and gravity) by ``lam``. Semi-axes of the MFE and IME
(forces) must scale by ``mu * lam``, of the DME (accelerations) by ``lam``; ``w_v`` by that factor to the power k,
``w_m`` by the factor, and ``w_r`` must not change.
"""

import numpy as np
import pytest

from manipulability import Actuation, PlanarArm, ellipsoid_indices
from manipulability.paper import BIARTICULAR_ALIGNMENT

LAM, MU = 1000.0, 1000.0


@pytest.mark.parametrize(
    "measure, payload, factor",
    [("MFE", None, MU * LAM), ("DME", None, LAM), ("IME", 0.5, MU * LAM)],
)
@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_indices_scale_with_units(measure, payload, factor, gravity):
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-1, 1, 20), rng.uniform(0.3, 2.8, 20)])
    qdot = rng.normal(size=(20, 2)) if measure != "MFE" else None
    limits = np.array([30.0, 25.0, 40.0])  # strong enough to hold the arm against gravity
    act_si = Actuation(BIARTICULAR_ALIGNMENT, limits)
    act_mm = Actuation(BIARTICULAR_ALIGNMENT, limits * MU * LAM**2)
    si = PlanarArm([1.0, 0.8], [1.0, 0.5], gravity=gravity)
    mm = PlanarArm([1000.0, 800.0], [1000.0, 500.0], gravity=gravity * LAM)
    kw_si = dict(measure=measure, c_comp=np.sqrt(2), payload_mass=payload)
    kw_mm = dict(measure=measure, c_comp=np.sqrt(2), payload_mass=None if payload is None else payload * MU)
    r_si = ellipsoid_indices(si, act_si, q, qdot=qdot, **kw_si)
    r_mm = ellipsoid_indices(mm, act_mm, q, qdot=qdot, **kw_mm)
    np.testing.assert_allclose(r_mm.semi_axes, r_si.semi_axes * factor, rtol=1e-9)
    np.testing.assert_allclose(r_mm.center, r_si.center * factor, rtol=1e-9, atol=1e-9 * factor)
    np.testing.assert_allclose(r_mm.w_v, r_si.w_v * factor**2, rtol=1e-9)
    np.testing.assert_allclose(r_mm.w_m, r_si.w_m * factor, rtol=1e-9)
    np.testing.assert_allclose(r_mm.w_r, r_si.w_r, rtol=1e-9)
