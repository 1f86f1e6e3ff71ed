"""The protrusion check of ``ellipsoid_indices`` decides from one torque-space factor when it can (support ratios
are invariant under invertible affine maps and can only drop under surjective ones). Reference: the fidelity
report against the exact polytopes, posture by posture, for square and redundant arms, with gravity and velocity
biases, symmetric and pull-only limits, and c_comp on both sides of the threshold."""

import warnings

import numpy as np
import pytest

from manipulability import Actuation, PlanarArm, ProtrusionWarning, capability_polytope, ellipsoid_indices, fidelity
from manipulability.ellipsoids import _torque_space_protrusion


def _warned(*args, **kw) -> bool:
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        ellipsoid_indices(*args, **kw)
    return any(issubclass(w.category, ProtrusionWarning) for w in rec)


CASES = []
rng = np.random.default_rng(11)
for n_links in (2, 3):
    for measure, payload in (("MFE", None), ("DME", None), ("IME", 0.7)):
        if n_links == 3 and measure == "MFE":
            continue  # the MFE of a redundant arm is a preimage: checked posture by posture (test_fidelity)
        for trial in range(3):
            CASES.append((n_links, measure, payload, int(rng.integers(1 << 30))))


@pytest.mark.parametrize("n_links, measure, payload, seed", CASES)
def test_warning_matches_the_exact_sets(n_links, measure, payload, seed):
    rng = np.random.default_rng(seed)
    arm = PlanarArm(rng.uniform(0.5, 1.2, n_links), rng.uniform(0.3, 1.0, n_links), gravity=9.81 * (seed % 2))
    m = n_links + 2
    A = np.hstack([np.eye(n_links), rng.choice([0.0, 1.0], size=(n_links, 2))])
    A[:, -1] = 1.0
    L = rng.uniform(0.5, 2.0, m) * 30.0
    act = Actuation(A, L) if seed % 3 else Actuation(A, (-0.2 * L, L))
    q = np.column_stack([rng.uniform(-1, 1, 6)] + [rng.uniform(0.4, 2.6, 6) for _ in range(n_links - 1)])
    qdot = None if measure == "MFE" else rng.normal(size=(6, n_links))
    f = _torque_space_protrusion(act)
    for c in (0.9 / f, 1.1 / f):
        kw = dict(measure=measure, c_comp=c, payload_mass=payload, qdot=qdot)
        ell = ellipsoid_indices(arm, act, q, check_fidelity=False, **kw)
        poly = capability_polytope(arm, act, q, measure=measure, payload_mass=payload, qdot=qdot)
        rep = fidelity(ell, poly, origin=None)
        expected = bool(np.any(rep.protrudes))
        assert _warned(arm, act, q, **kw) == expected, (c * f, rep.protrusion)
        if n_links == 2:  # square arm: the exact factor at every posture, measured from the centre, is c f
            for i in range(q.shape[0]):
                e = ell.at(i)
                np.testing.assert_allclose(fidelity(e, poly[i], origin=e.center).protrusion, c * f, rtol=1e-6)
