"""declash.neighbours against scipy's cKDTree (open space) and a brute force (groups, periodic)."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

import declash


def sorted_pairs(pairs):
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def brute_force(points, radius, groups=None, box=None):
    p = np.asarray(points, dtype=np.float64)
    d = p[:, None, :] - p[None, :, :]
    if box is not None:
        box = np.asarray(box, dtype=np.float64)
        d -= box * np.round(d / box)
    d2 = (d * d).sum(axis=2)
    i, j = np.nonzero(np.triu(d2 < radius * radius, k=1))
    keep = np.ones(len(i), dtype=bool) if groups is None else groups[i] != groups[j]
    return np.stack([i[keep], j[keep]], axis=1), np.sqrt(d2[i[keep], j[keep]])


@pytest.mark.parametrize("n, density, radius", [(20_000, 0.1, 2.0), (5_000, 0.01, 3.5), (3_000, 1.0, 1.0)])
def test_identical_to_ckdtree(n, density, radius):
    edge = (n / density) ** (1 / 3)
    points = np.random.default_rng(n).uniform(-edge / 2, edge / 2, size=(n, 3)) + 1000.0
    ours = declash.neighbours(points, radius)
    ref = sorted_pairs(cKDTree(points).query_pairs(radius, output_type="ndarray"))
    assert ours.dtype == np.int64 and ours.shape[1] == 2
    assert np.array_equal(ours, ref)  # identical set, already sorted lexicographically


def test_sorted_and_thread_independent():
    points = np.random.default_rng(3).uniform(0, 40, size=(8_000, 3)).astype(np.float32)
    one = declash.neighbours(points, 2.0, threads=1)
    two = declash.neighbours(points, 2.0, threads=2)
    assert np.array_equal(one, two)
    assert np.all(one[:, 0] < one[:, 1])
    assert np.array_equal(one, sorted_pairs(one))
    # float32 input is compared in float64, as scipy does
    ref = sorted_pairs(cKDTree(points.astype(np.float64)).query_pairs(2.0, output_type="ndarray"))
    assert np.array_equal(one, ref)


def test_distances():
    points = np.random.default_rng(5).uniform(0, 15, size=(600, 3))
    pairs, dist = declash.neighbours(points, 2.5, distances=True)
    ref_pairs, ref_dist = brute_force(points, 2.5)
    assert np.array_equal(pairs, ref_pairs)
    assert np.allclose(dist, ref_dist, rtol=0, atol=1e-12)


def test_groups_left_out():
    rng = np.random.default_rng(7)
    points = rng.uniform(0, 12, size=(700, 3))
    groups = rng.integers(-3, 40, size=700) * 1_000_000_007  # any int64 ids
    ours = declash.neighbours(points, 2.0, groups=groups)
    ref, _ = brute_force(points, 2.0, groups=groups)
    assert np.array_equal(ours, ref)
    assert np.all(groups[ours[:, 0]] != groups[ours[:, 1]])


@pytest.mark.parametrize("box", [(10.0, 10.0, 10.0), (7.5, 12.0, 9.0)])
def test_periodic_minimum_image(box):
    rng = np.random.default_rng(11)
    points = rng.uniform(-20, 30, size=(800, 3))  # outside the box too: wrapped
    groups = rng.integers(0, 200, size=800)
    for g in (None, groups):
        pairs, dist = declash.neighbours(points, 3.0, groups=g, box=box, distances=True)
        ref_pairs, ref_dist = brute_force(points, 3.0, groups=g, box=box)
        assert np.array_equal(pairs, ref_pairs)
        assert np.allclose(dist, ref_dist, rtol=0, atol=1e-9)


def test_periodic_matches_ckdtree_boxsize():
    rng = np.random.default_rng(13)
    box = np.array([20.0, 25.0, 30.0])
    points = rng.uniform(0, 1, size=(6_000, 3)) * box
    ours = declash.neighbours(points, 2.0, box=box)
    ref = sorted_pairs(cKDTree(points, boxsize=box).query_pairs(2.0, output_type="ndarray"))
    assert np.array_equal(ours, ref)


def test_small_and_empty_inputs():
    assert declash.neighbours(np.zeros((0, 3)), 1.0).shape == (0, 2)
    assert declash.neighbours(np.zeros((1, 3)), 1.0).shape == (0, 2)
    pairs = declash.neighbours([[0, 0, 0], [0, 0, 0.5], [5, 5, 5]], 1.0)
    assert pairs.tolist() == [[0, 1]]


@pytest.mark.parametrize("points, radius, kwargs, message", [
    (np.zeros((4, 2)), 1.0, {}, r"\(n, 3\)"),
    (np.zeros(9), 1.0, {}, r"\(n, 3\)"),
    ([[0, 0, np.nan], [1, 1, 1]], 1.0, {}, "finite"),
    (np.zeros((4, 3)), 0.0, {}, "radius"),
    (np.zeros((4, 3)), np.inf, {}, "radius"),
    (np.zeros((4, 3)), 1.0, {"groups": [1, 2]}, "groups"),
    (np.zeros((4, 3)), 1.0, {"box": [5, 5]}, "box"),
    (np.zeros((4, 3)), 3.0, {"box": [5, 5, 5]}, "twice the radius"),
])
def test_bad_input_raises_value_error(points, radius, kwargs, message):
    with pytest.raises(ValueError, match=message):
        declash.neighbours(points, radius, **kwargs)
