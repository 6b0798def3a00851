"""The 2D tree layout of a network (pipeline.network_layout.tree_layout): children start where
their parent ends and lie level with or below it, no two vessels overlap and no connector
crosses a vessel — on the bifurcation, on imported ADAN56 and on random trees."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.network_layout import tree_layout
from pipeline.openbf import import_openbf

MODELS = Path(__file__).parent / "data" / "openbf-models"


def check_layout(parents: dict, lengths: dict, seg: dict) -> None:
    assert list(seg) == list(parents)
    for n, s in seg.items():
        (x0, y0), (x1, y1) = s.start, s.end
        assert y0 == y1 and x1 - x0 == pytest.approx(lengths[n])  # horizontal, its own length
        p = parents[n]
        if p is None:
            assert s.connector is None and s.start == (0.0, y0)
            continue
        ps = seg[p]
        assert x0 == pytest.approx(ps.end[0])  # to the right: from where the parent ends
        assert y0 >= ps.end[1]  # level with or below the parent
        assert s.connector == ((x0, ps.end[1]), s.start)
    items = list(seg.items())
    eps = 1e-12
    for i, (a, sa) in enumerate(items):
        for b, sb in items[i + 1 :]:
            if sa.start[1] == sb.start[1]:  # one row: the x-intervals meet at most at a point
                lo = max(sa.start[0], sb.start[0])
                hi = min(sa.end[0], sb.end[0])
                assert hi <= lo + eps, (a, b)
    for n, s in seg.items():
        if s.connector is None:
            continue
        (cx, cy0), (_, cy1) = s.connector
        for m, t in seg.items():  # a connector crosses no vessel's interior
            if m == n:
                continue
            y = t.start[1]
            if cy0 < y < cy1:
                assert not (t.start[0] + eps < cx < t.end[0] - eps), (n, m)


def test_bifurcation():
    parents = {"aorta": None, "iliac_1": "aorta", "iliac_2": "aorta"}
    lengths = {"aorta": 0.086, "iliac_1": 0.085, "iliac_2": 0.085}
    seg = tree_layout(parents, lengths)
    check_layout(parents, lengths, seg)
    assert seg["aorta"].end == (0.086, 0.0) and seg["iliac_1"].start == (0.086, 0.0)
    assert seg["iliac_2"].start[1] > 0.0  # the second daughter below


def test_single_vessel():
    seg = tree_layout({"v": None}, {"v": 0.1})
    assert seg["v"].start == (0.0, 0.0) and seg["v"].end == (0.1, 0.0)


def test_imported_adan56():
    m = import_openbf(MODELS / "adan56.yaml")
    parents = {v["name"]: v.get("parent") for v in m.vessels}
    lengths = {v["name"]: v["length_m"] for v in m.vessels}
    seg = tree_layout(parents, lengths)
    check_layout(parents, lengths, seg)
    rows = {s.start[1] for s in seg.values()}
    assert len(rows) == 31  # one row per leaf


@pytest.mark.parametrize("seed", range(6))
def test_random_trees(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 160))
    names = [f"v{i}" for i in range(n)]
    parents = {names[0]: None}
    for i in range(1, n):
        parents[names[i]] = names[int(rng.integers(0, i))]
    lengths = {k: float(rng.uniform(0.001, 0.2)) for k in names}
    check_layout(parents, lengths, tree_layout(parents, lengths))


@pytest.mark.parametrize(
    "parents,message",
    [
        ({"a": None, "b": None}, "one root"),
        ({"a": None, "b": "x"}, "unknown parent"),
        ({"a": None, "b": "c", "c": "b"}, "not reached"),
    ],
)
def test_not_a_tree(parents, message):
    with pytest.raises(ValueError, match=message):
        tree_layout(parents, dict.fromkeys(parents, 0.1))
