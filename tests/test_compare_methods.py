"""scripts/compare_methods.py: its smallest setting writes the table, the results, the learning curve and the
cost-map pictures; every method and benchmark entry composes into the shipped config."""

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from learch_torch.experiments import compare_methods as cm
from tests.helpers import run_script

ROOT = Path(__file__).resolve().parents[1]


def test_quick_run_writes_one_table_with_every_column(tmp_path):
    methods = ["exp_learch", "linear_mmp"]
    args = ["--quick", "--out", str(tmp_path), "--methods", *methods]
    run_script("compare_methods.py", *args, threads=1, env={"MPLBACKEND": "Agg"})
    table = (tmp_path / "table.md").read_text()
    assert "compare_methods.py --quick" in table
    for bench in ("classic", "aerial"):
        for m in methods:
            assert f"| {bench} | {m} |" in table
        assert (tmp_path / f"compare_{bench}.png").stat().st_size > 10_000
    assert (tmp_path / "compare_curve.png").stat().st_size > 1000
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["seeds"] == [cm.REPORT_SEEDS[0]]
    for bench in ("classic", "aerial"):
        for m in methods:
            s = r["summary"][bench][m]
            # the demonstrations are optimal under the hidden costs: no plan is cheaper
            assert s["cost_ratio_mean"] >= 1 - 1e-9 and s["cost_ratio_worst"] >= s["cost_ratio_mean"]
            assert 0 <= s["path_match_mean"] <= 1
            assert 0 <= s["seconds_to_best_mean"] <= s["seconds_total_mean"]
            assert s["inference_seconds_median"] > 0
    assert sorted(map(int, r["curves"]["aerial"])) == [1, 3]


def test_summarise_is_the_mean_and_worst_over_seeds():
    runs = [
        {
            "cost_ratio": c,
            "path_match": 0.5,
            "seconds_to_best": 1.0,
            "seconds_total": 2.0,
            "inference_seconds": t,
        }
        for c, t in ((1.2, 0.3), (1.5, 0.1), (1.1, 0.2))
    ]
    s = cm.summarise(runs)
    assert s["cost_ratio_mean"] == pytest.approx(np.mean([1.2, 1.5, 1.1]))
    assert s["cost_ratio_worst"] == 1.5 and s["inference_seconds_median"] == pytest.approx(0.2)


@pytest.mark.parametrize("bench", [b for b, _ in cm.BENCHMARKS])
def test_every_method_composes_into_the_shipped_config(bench):
    b_over = dict(cm.BENCHMARKS)[bench]
    for name, over in cm.METHODS:
        cfg = cm.compose(cm.run_overrides(b_over, over, 7, cm.SCALES["quick"]))
        learner = dict(o.split("=", 1) for o in over)["learner"]
        shipped = OmegaConf.load(ROOT / "conf" / "learner" / f"{learner}.yaml")
        assert cfg.learner._target_ == shipped._target_, name
        assert cfg.task.data.generated.world == bench and cfg.task.data.generated.seed == 7
        assert cfg.trainer.iterations == cm.SCALES["quick"].iterations


def test_unknown_method_is_one_line():
    with pytest.raises(SystemExit, match=r"unknown methods \['cnn'\]; known: \['exp_learch'"):
        cm.run(cm.parser().parse_args(["--quick", "--methods", "cnn"]))
