"""The shared baseline table's arithmetic against a hand-computed example: the item-pooled and the seed-level
paired statistics, the table row, the learning-curve table, and a learning curve run on a fake study (no
training) writing its files."""

import json
import math

import numpy as np
import pytest

from learch_torch.experiments.common_baselines import (
    CURVE_HEADER,
    HEADER,
    Study,
    compare,
    curve_sizes,
    curve_table,
    paired,
)

# three seeds of two methods, lower is better; differences learned - base per item:
# seed 0: [-1, -2] (mean -1.5), seed 1: [0, 2] (mean 1), seed 2: [-1, -1, -2] (mean -4/3)
SEEDS = [
    {"learned": {"loss": np.array([1.0, 2.0])}, "base": {"loss": np.array([2.0, 4.0])}},
    {"learned": {"loss": np.array([0.0, 3.0])}, "base": {"loss": np.array([0.0, 1.0])}},
    {"learned": {"loss": np.array([5.0, 5.0, 5.0])}, "base": {"loss": np.array([6.0, 6.0, 7.0])}},
]
# by hand: pooled d = (-1, -2, 0, 2, -1, -1, -2), mean -5/7, sum of squared deviations 80/7, so
# SE = sqrt(80/7 / 6) / sqrt(7) = 0.5216405; seed means (-3/2, 1, -4/3), mean -11/18, squared deviations
# (64 + 841 + 169) / 324 = 1074/324, SE = sqrt(1074/324 / 2) / sqrt(3) = 0.8069911
POOLED_SE, SEED_SE = 0.5216405, 0.8069911


def test_paired_item_pooled_and_seed_level_by_hand():
    p = paired(SEEDS, "learned", "base", "loss", -1)
    assert p["mean"] == pytest.approx(-5 / 7)
    assert p["se"] == pytest.approx(POOLED_SE, rel=1e-6)
    assert p["z"] == pytest.approx((5 / 7) / POOLED_SE, rel=1e-6)
    assert p["seed_mean"] == pytest.approx(-11 / 18)
    assert p["seed_se"] == pytest.approx(SEED_SE, rel=1e-6)
    assert p["seed_z"] == pytest.approx((11 / 18) / SEED_SE, rel=1e-6)
    assert p["seed_worst"] == pytest.approx(1.0)  # lower is better: the largest seed mean
    assert (p["seed_wins"], p["seeds"]) == (2, 3)
    up = paired(SEEDS, "learned", "base", "loss", +1)  # higher is better: signs flip, the worst is the least
    assert up["z"] == pytest.approx(-p["z"]) and up["seed_z"] == pytest.approx(-p["seed_z"])
    assert up["seed_worst"] == pytest.approx(-1.5) and up["seed_wins"] == 1


def test_paired_ties_and_one_seed():
    same = [{"a": {"m": np.array([1.0, 2.0])}, "b": {"m": np.array([1.0, 2.0])}}] * 2
    p = paired(same, "a", "b", "m", -1)
    assert p["se"] == 0 and math.isnan(p["z"]) and math.isnan(p["seed_z"]) and p["seed_wins"] == 0
    one = paired(SEEDS[:1], "learned", "base", "loss", -1)
    assert math.isnan(one["seed_se"]) and math.isnan(one["seed_z"]) and one["seed_wins"] == 1


def test_compare_row_has_both_standard_errors():
    res, table = compare(SEEDS, ["learned"], ["base"], {"loss": -1})
    assert res["means"]["learned"]["loss"] == pytest.approx(3.0)  # (1 + 2 + 0 + 3 + 5 + 5 + 5) / 7, pooled
    assert res["means"]["base"]["loss"] == pytest.approx(26 / 7)
    row = table.splitlines()[2].strip("| ").split(" | ")
    got = dict(zip(HEADER, row, strict=True))
    assert float(got["paired SE"]) == pytest.approx(POOLED_SE, rel=1e-3)
    assert float(got["seed SE"]) == pytest.approx(SEED_SE, rel=1e-3)
    assert got["seeds learned wins"] == "2 / 3" and got["learned wins by >= 2 SE"] == "no"


def test_curve_table_rows_per_size_and_baseline():
    bigger = [
        {k: {"loss": v["loss"] * 0.5 if k == "learned" else v["loss"]} for k, v in s.items()} for s in SEEDS
    ]
    res, table = curve_table({4: SEEDS, 8: bigger}, "learned", ["base"], "loss", -1)
    assert set(res) == {"4/base", "8/base"}
    assert res["4/base"]["seed_se"] == pytest.approx(SEED_SE, rel=1e-6)
    # size 8: learned halved, seed differences ((-1.5 - 3) / 2, (0 + 0.5) / 2, (-3.5 - 3.5 - 4.5) / 3)
    assert res["8/base"]["seed_mean"] == pytest.approx((-2.25 + 0.25 - 11.5 / 3) / 3)
    rows = [dict(zip(CURVE_HEADER, r.strip("| ").split(" | "), strict=True)) for r in table.splitlines()[2:]]
    assert [r["training size"] for r in rows] == ["4", "8"]
    assert float(rows[1]["learned mean"]) == pytest.approx(1.5) and rows[1]["seeds learned wins"] == "2 / 3"


def test_study_curve_writes_every_size(tmp_path):
    calls = []

    def run_seed(seed, overrides):
        calls.append((seed, tuple(overrides)))
        n = int(overrides[-1].split("=")[1])
        rng = np.random.default_rng(seed)  # the same test items per seed at every size
        base = rng.uniform(1, 2, size=4)
        return {"learned": {"loss": base - 0.1 * n}, "base": {"loss": base}}

    study = Study("fake", ("learned",), ("base",), {"loss": -1}, run_seed)
    sizes = {1: ["n=1"], 3: ["n=3"]}
    study.curve(tmp_path, [0, 1], sizes, ["x=1"], quick=True)
    assert calls == [(0, ("x=1", "n=1")), (1, ("x=1", "n=1")), (0, ("x=1", "n=3")), (1, ("x=1", "n=3"))]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["sizes"] == [1, 3] and r["seeds"] == [0, 1] and r["quick"] is True
    assert r["curve/learned"]["3/base"]["seed_mean"] == pytest.approx(-0.3)
    assert r["curve/learned"]["3/base"]["seed_wins"] == 2
    assert len(r["size/1"]["per_item"]) == 2 and len(r["size/1"]["per_item"][0]["base"]["loss"]) == 4
    assert (tmp_path / "curve.png").is_file() and "Training size 3" in (tmp_path / "table.md").read_text()


def test_curve_sizes_replace_the_runs_own_count():
    sizes, rest = curve_sizes([24, 6, 12, 6], "task.n", ["a=1", "task.n=3", "task.nn=2"])
    assert sizes == {6: ["task.n=6"], 12: ["task.n=12"], 24: ["task.n=24"]}
    assert rest == ["a=1", "task.nn=2"]
