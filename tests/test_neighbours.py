"""The cell-list searches against brute force: every pair within the radius, each once,
in order, across periodic axes of any length (including ones shorter than three cells)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pysph_lite.neighbours import Box, CellList, CrossSearch


def _image(dx: np.ndarray, length: np.ndarray) -> np.ndarray:
    per = length > 0
    dx = dx.copy()
    dx[..., per] -= length[per] * np.round(dx[..., per] / length[per])
    return dx


def _brute_cross(q: np.ndarray, s: np.ndarray, radius: float, length: np.ndarray
                 ) -> set[tuple[int, int]]:
    dx = _image(q[:, None, :] - s[None, :, :], length)
    a, b = np.nonzero(np.einsum("abk,abk->ab", dx, dx) < radius * radius)
    return set(zip(a.tolist(), b.tolist(), strict=True))


@st.composite
def clouds(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, Box, float]:
    """Two point sets, a box periodic on some axes (some of them short), a radius."""
    dim = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    radius = draw(st.floats(0.05, 0.6))
    length = np.array([draw(st.sampled_from([0.0, 2.5 * radius, 1.0, 1.7])) for _ in range(dim)])
    lo = rng.uniform(-1.0, 1.0, dim)
    span = np.where(length > 0, length, 1.3)
    q = lo + rng.uniform(0.0, 1.0, (draw(st.integers(0, 40)), dim)) * span
    s = lo + rng.uniform(0.0, 1.0, (draw(st.integers(0, 60)), dim)) * span
    return q, s, Box(lo, length), radius


@settings(max_examples=60, deadline=None)
@given(clouds())
def test_cross_search_finds_every_pair_in_order(cloud: tuple[np.ndarray, np.ndarray, Box, float]
                                                ) -> None:
    q, s, box, radius = cloud
    a, b = CrossSearch(radius, 0.0, box).candidates(q, s)
    found = list(zip(a.tolist(), b.tolist(), strict=True))
    assert found == sorted(found), "pairs must be sorted by query, then source"
    assert len(found) == len(set(found)), "a pair listed twice"
    assert set(found) == _brute_cross(q, s, radius, box.length)


@settings(max_examples=60, deadline=None)
@given(clouds())
def test_half_list_finds_every_pair_once(cloud: tuple[np.ndarray, np.ndarray, Box, float]
                                         ) -> None:
    _, x, box, radius = cloud
    if box.periodic.any():
        box.wrap(x)
    cells = CellList(radius, 0.0, box)
    cells.build(x)
    assert cells.start is not None and cells.nbr is not None
    pairs = [(i, int(j)) for i in range(x.shape[0])
             for j in cells.nbr[cells.start[i]:cells.start[i + 1]]]
    assert all(j > i for i, j in pairs)
    for i in range(x.shape[0]):
        row = cells.nbr[cells.start[i]:cells.start[i + 1]]
        assert np.all(np.diff(row) > 0)
    want = {(i, j) for i, j in _brute_cross(x, x, radius, box.length) if j > i}
    assert set(pairs) == want


def test_cross_search_keeps_every_pair_while_sources_move_within_the_skin() -> None:
    """The list is reused while nothing moved a quarter skin; it must still hold every pair
    within the radius, and be rebuilt once a source moves further."""
    rng = np.random.default_rng(7)
    box = Box(np.zeros(2), np.array([1.0, 0.0]))
    q = rng.uniform(0.0, 1.0, (30, 2))
    s = rng.uniform(0.0, 1.0, (200, 2))
    search = CrossSearch(0.1, 0.04, box)
    search.candidates(q, s)
    for _ in range(20):
        s = s + rng.uniform(-1.0, 1.0, s.shape) * 0.0005  # far below a quarter skin in all
        a, b = search.candidates(q, s)
        listed = set(zip(a.tolist(), b.tolist(), strict=True))
        assert _brute_cross(q, s, 0.1, box.length) <= listed
    assert search.builds == 1
    s[0] += 0.02
    search.candidates(q, s)
    assert search.builds == 2


def test_cross_search_with_an_index_of_sources() -> None:
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 1.0, (50, 2))
    index = np.flatnonzero(x[:, 0] > 0.4)
    q = rng.uniform(0.0, 1.0, (10, 2))
    a, b = CrossSearch(0.2, 0.0, Box.open(2)).candidates(q, x, index)
    assert set(zip(a.tolist(), index[b].tolist(), strict=True)) == {
        (i, int(index[j])) for i, j in _brute_cross(q, x[index], 0.2, np.zeros(2))}


@pytest.mark.parametrize("n_q, n_s", [(0, 5), (5, 0), (0, 0)])
def test_cross_search_of_an_empty_set(n_q: int, n_s: int) -> None:
    a, b = CrossSearch(0.1, 0.0, Box.open(2)).candidates(np.zeros((n_q, 2)), np.zeros((n_s, 2)))
    assert a.size == 0 and b.size == 0
