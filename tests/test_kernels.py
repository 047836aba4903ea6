"""hit_sim._kernels: the trial's compiled helpers against their numpy twins."""

from __future__ import annotations

import numpy as np

from hit_sim._kernels import min_sphere_gap, min_sphere_gap_reference


def test_min_sphere_gap_agrees_with_its_numpy_twin() -> None:
    rng = np.random.default_rng(0)
    for _ in range(300):
        n_geom = int(rng.integers(2, 40))
        xpos = rng.uniform(-1.0, 1.0, (n_geom, 3))
        ids = rng.permutation(n_geom)
        n_a = int(rng.integers(1, n_geom))
        a, b = ids[:n_a], ids[n_a:]
        ra, rb = rng.uniform(0.0, 0.5, len(a)), rng.uniform(0.0, 0.5, len(b))
        fast = min_sphere_gap(xpos, a, b, ra, rb)
        ref = min_sphere_gap_reference(xpos, a, b, ra, rb)
        assert abs(fast - ref) <= 1e-15 * max(1.0, abs(ref))


def test_min_sphere_gap_of_no_pair_is_infinite() -> None:
    xpos = np.zeros((2, 3))
    empty = np.zeros(0, dtype=np.int64)
    assert min_sphere_gap(xpos, np.array([0]), empty, np.zeros(1), np.zeros(0)) == np.inf
    assert min_sphere_gap_reference(xpos, np.array([0]), empty, np.zeros(1), np.zeros(0)) == np.inf
