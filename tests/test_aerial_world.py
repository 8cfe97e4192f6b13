"""The aerial world (task.data.generated.world=aerial): deterministic per seed, every class present, no single
colour band separating costly from cheap ground (while the hidden classes do), shadows over several classes,
demonstrations optimal under the hidden costs (against scipy's Dijkstra), and the option through the config
and learch-make-data."""

import json

import cv2
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from learch_torch.tasks.navigation import GeneratedData, generate_split
from learch_torch.tasks.navigation.aerial import cast_shadow, generate_aerial_world
from learch_torch.tasks.navigation.experts import expert_costs
from learch_torch.tasks.navigation.make_data import main as make_data
from learch_torch.tasks.navigation.metrics import path_cost
from learch_torch.tasks.navigation.world import (
    BUILDING,
    CLASS_NAMES,
    GRASS,
    ROAD,
    TREES,
    WATER,
    generate_world,
    make_world,
)

SEEDS = range(6)


def worlds(size=128, seeds=SEEDS, gen=generate_aerial_world):
    return [gen(size, np.random.default_rng(s)) for s in seeds]


def best_threshold_balanced_accuracy(x: np.ndarray, y: np.ndarray) -> float:
    """Best balanced accuracy of ``x > t`` or ``x <= t`` for ``y`` over every threshold t (exhaustive: the
    thresholds between consecutive sorted values)."""
    order = np.argsort(x, kind="stable")
    xs, ys = x[order], y[order]
    last = np.r_[xs[1:] != xs[:-1], True]  # a threshold may only fall between distinct values
    pos, neg = np.cumsum(ys)[last], np.cumsum(~ys)[last]
    bacc = 0.5 * ((pos[-1] - pos) / pos[-1] + neg / neg[-1])
    return float(max(bacc.max(), (1 - bacc).max(), 0.5))


def bands(image: np.ndarray) -> dict[str, np.ndarray]:
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV_FULL)
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    out = {"R": image[..., 0], "G": image[..., 1], "B": image[..., 2], "gray": gray}
    out.update({"H": hsv[..., 0], "S": hsv[..., 1], "V": hsv[..., 2]})
    return out


def test_the_generator_is_deterministic_per_seed():
    a, b, c = (generate_aerial_world(96, np.random.default_rng(s)) for s in (3, 3, 4))
    assert a.image.dtype == np.uint8 and a.image.shape == (96, 96, 3) and a.classes.shape == (96, 96)
    for field in ("image", "classes", "shadow", "height"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert not np.array_equal(a.image, c.image)
    with pytest.raises(ValueError, match="world size must be >= 16"):
        generate_aerial_world(8, np.random.default_rng(0))


def test_every_class_appears_over_a_few_seeds():
    classes = np.concatenate([w.classes.ravel() for w in worlds(128, range(4))])
    share = np.bincount(classes, minlength=len(CLASS_NAMES)) / classes.size
    assert share.min() > 0.01, dict(zip(CLASS_NAMES, share.round(3), strict=True))
    assert share[GRASS] < 0.8


def test_no_single_band_threshold_separates_costly_from_cheap_cells():
    """Pooled over 6 maps, the best threshold on any one of R, G, B, gray, H, S, V reaches a balanced accuracy
    of 0.73 on the aerial world (measured: H), 0.95 on the classic one (G); the hidden classes give 1.0."""

    def best(ws):
        y = np.concatenate([(expert_costs(w.classes, "road") > 5).ravel() for w in ws])
        scores = {
            k: best_threshold_balanced_accuracy(np.concatenate([bands(w.image)[k].ravel() for w in ws]), y)
            for k in bands(ws[0].image)
        }
        by_class = np.concatenate([np.isin(w.classes, (TREES, BUILDING, WATER)).ravel() for w in ws])
        assert best_threshold_balanced_accuracy(by_class.astype(float), y) == 1.0
        return max(scores.values())

    aerial, classic = best(worlds()), best(worlds(gen=generate_world))
    assert aerial < 0.76, aerial
    assert classic > 0.9, classic


def test_best_threshold_is_exhaustive_against_brute_force():
    rng = np.random.default_rng(0)
    x, y = rng.integers(0, 6, 40).astype(float), rng.random(40) < 0.4
    brute = max(0.5 * (np.mean(p[y]) + np.mean(~p[~y])) for t in np.unique(x) for p in (x > t, x <= t))
    assert best_threshold_balanced_accuracy(x, y) == pytest.approx(max(brute, 0.5))


def test_shadows_fall_on_several_ground_classes_and_do_not_change_costs():
    ws = worlds(128, range(4))
    under = np.concatenate([w.classes[w.shadow] for w in ws])
    share = np.bincount(under, minlength=len(CLASS_NAMES)) / under.size
    assert all(share[c] > 0.005 for c in (GRASS, ROAD, TREES, WATER)), share
    for w in ws:
        costs = expert_costs(w.classes, "road")
        for c in np.unique(w.classes[w.shadow]):
            lit, dark = costs[(w.classes == c) & ~w.shadow], costs[(w.classes == c) & w.shadow]
            assert np.unique(np.r_[lit, dark]).size == 1
        # and they darken the image: shadowed grass is darker than lit grass
        v = w.image.astype(float).mean(-1)
        g = w.classes == GRASS
        assert v[g & w.shadow].mean() < 0.85 * v[g & ~w.shadow].mean()


def test_cast_shadow_against_brute_force():
    rng = np.random.default_rng(1)
    height = np.zeros((12, 12), np.float32)
    height[rng.integers(0, 12, 6), rng.integers(0, 12, 6)] = rng.uniform(1, 5, 6).astype(np.float32)
    for sun in ((1.0, 0.0), (0.0, -1.0), (-1.0, 1.0)):
        got = cast_shadow(height, sun, 0.8)
        want = np.zeros_like(got)
        for r in range(12):
            for c in range(12):
                for k in range(1, 12):
                    rr, cc = r + int(sun[1] * k), c + int(sun[0] * k)
                    if 0 <= rr < 12 and 0 <= cc < 12 and height[rr, cc] > height[r, c] + 0.8 * k:
                        want[r, c] = True
        assert np.array_equal(got, want), sun


def grid_dijkstra(costs: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """(H, W) optimal costs from ``start`` on the 8-connected grid under the geometric edge model (an edge of
    length l between cells u, v costs l (c_u + c_v) / 2), by scipy's Dijkstra."""
    h, w = costs.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = idx[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)]
        b = idx[max(0, dr) : h + min(0, dr) or None, max(0, dc) : w + min(0, dc) or None]
        wgt = 0.5 * np.hypot(dr, dc) * (costs.ravel()[a] + costs.ravel()[b])
        rows += [a.ravel(), b.ravel()]
        cols += [b.ravel(), a.ravel()]
        vals += [wgt.ravel(), wgt.ravel()]
    g = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w,) * 2)
    return dijkstra(g, indices=idx[start]).reshape(h, w)


@pytest.mark.parametrize("expert", ["road", "stealthy"])
def test_demonstrations_are_optimal_under_the_hidden_costs(expert):
    cfg = GeneratedData(
        num_train=2, num_val=1, num_test=0, size=64, paths_per_map=2, expert=expert, world="aerial"
    )
    recs = generate_split(cfg, "train")
    first = make_world("aerial", 64, cfg.rng("train"))  # the split's first world, drawn again
    assert np.array_equal(recs[0].image, first.image)
    assert np.array_equal(recs[0].hidden_costs, expert_costs(first.classes, expert))
    for rec in recs:
        for path in rec.paths:
            best = grid_dijkstra(rec.hidden_costs, tuple(path[0]))[tuple(path[-1])]
            assert path_cost(rec.hidden_costs, path) == pytest.approx(best, rel=1e-9)


def test_the_classic_world_is_the_default_and_unchanged():
    cfg = GeneratedData(num_train=1, num_val=1, num_test=0, size=32)
    assert cfg.world == "classic"
    w = make_world("classic", 48, np.random.default_rng(5))
    ref = generate_world(48, np.random.default_rng(5))
    assert np.array_equal(w.image, ref.image) and np.array_equal(w.classes, ref.classes)
    with pytest.raises(
        ValueError, match=r"task.data.generated.world must be one of \('classic', 'aerial'\), got 'sat'"
    ):
        GeneratedData(world="sat")


def test_make_data_writes_the_aerial_world(tmp_path, capsys):
    out = tmp_path / "aerial"
    args = [
        "--out",
        str(out),
        "--world",
        "aerial",
        "--size",
        "48",
        "--train",
        "1",
        "--val",
        "1",
        "--test",
        "0",
    ]
    assert make_data(args) == 0
    doc = json.loads((out / "train" / "train_000.json").read_text())
    cfg = GeneratedData(num_train=1, num_val=1, num_test=0, size=48, paths_per_map=2, world="aerial")
    rec = generate_split(cfg, "train")[0]
    img = cv2.cvtColor(cv2.imread(str(out / "train" / "train_000.png")), cv2.COLOR_BGR2RGB)
    assert np.array_equal(img, rec.image) and doc["paths"] == [p.tolist() for p in rec.paths]
    with pytest.raises(SystemExit):
        make_data(["--out", str(tmp_path / "x"), "--world", "sat"])
    assert "invalid choice: 'sat'" in capsys.readouterr().err
