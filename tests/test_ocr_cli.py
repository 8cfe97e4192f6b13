"""task=ocr through the applications: learch-make-data ocr writes letter.data and word pictures, learch-train
fits the chain model in the fit loop (best.pt by val/hamming, last.pt, TensorBoard train/ and val/ Hamming and
word error), trainer.resume=true continues it as one uninterrupted fit, the checkpoint alone evaluates the test
words, and learch-predict (the real command line) labels a word picture; bad settings are one-line errors."""

from __future__ import annotations

import json

import pytest
import torch
from helpers import run_script
from hydra import compose, initialize_config_dir

from learch_torch.apps.common import load_model
from learch_torch.apps.train import train
from learch_torch.cli import CONFIG_DIR
from learch_torch.core.task import FitRun
from learch_torch.tasks.ocr import OcrTask
from learch_torch.tools.make_data import main as make_data

pytestmark = pytest.mark.slow


def _scalars(tb_dir, tag):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tb_dir))
    acc.Reload()
    return [(e.step, e.value) for e in acc.Scalars(tag)]


def _train(root, run_dir, *overrides):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[
                "task=ocr",
                f"task.data.root={root}",
                f"trainer.checkpoint_dir={run_dir / 'checkpoints'}",
                "logger=tensorboard",
                f"logger.log_dir={run_dir / 'tb'}",
                "trainer.progress=false",
                *overrides,
            ],
        )
    return train(cfg, run_dir=run_dir)


def test_ocr_make_data_train_resume_evaluate_predict(tmp_path):
    data = tmp_path / "ocr"
    assert make_data(["ocr", "--out", str(data), "--words", "120", "--pictures", "2"]) == 0
    root, pictures = data / "letter.data", sorted((data / "words").glob("*.png"))
    assert root.is_file() and len(pictures) == 2
    run_dir = tmp_path / "run"
    _train(root, run_dir, "trainer.iterations=2")
    _train(root, run_dir, "trainer.iterations=4", "trainer.resume=true")
    ck = {n: torch.load(run_dir / "checkpoints" / f"{n}.pt", weights_only=True) for n in ("best", "last")}
    hist = ck["last"]["history"]
    assert ck["last"]["iteration"] == 4 and ck["last"]["fitted_by"] == "task"
    assert [h["iteration"] for h in hist] == [0, 1, 2, 3, 4]
    assert ck["best"]["iteration"] == min(hist, key=lambda h: h["val/hamming"])["iteration"]
    for tag in ("train/hamming", "train/word_error", "val/hamming", "val/word_error"):
        assert [v for _, v in _scalars(run_dir / "tb", tag)] == pytest.approx(
            [h[tag] for h in hist], rel=1e-6
        )
    # the resumed run equals one uninterrupted fit of 4 iterations
    rows = [r.row for r in OcrTask(data={"root": str(root)}).fit_steps(FitRun(4, 0, 1))]
    assert [h["val/objective"] for h in hist] == pytest.approx([r["val/objective"] for r in rows], rel=1e-6)
    trained = load_model(str(run_dir / "checkpoints" / "last.pt"))
    metrics = trained.task.evaluate_fitted(trained.model, "test")
    assert metrics["words"] == 96 and 0 <= metrics["hamming"] <= 1 and 0 <= metrics["word_error"] <= 1
    out = tmp_path / "pred"
    best = run_dir / "checkpoints" / "best.pt"
    run_script("predict.py", f"checkpoint={best}", f"image={pictures[0]}", f"out_dir={out}", threads=1)
    answer = json.loads((out / "prediction.json").read_text())
    assert answer["letters"] == len(pictures[0].stem) and len(answer["word"]) == answer["letters"]
    assert set(answer["word"]) <= set("abcdefghijklmnopqrstuvwxyz") and (out / "letters.png").is_file()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"fit": {"risk": "hinge"}}, r"task.fit.risk must be one of"),
        ({"fit": {"method": "newton"}}, r"task.fit.method must be one of"),
        ({"fit": {"alpha0": 0}}, r"task.fit.alpha0 must be > 0"),
        ({"fit": {"step": 1}}, r"task.fit has unknown keys \['step'\]"),
        ({"val_fold": 0}, r"task.val_fold=0 is task.fold"),
        ({"fold": 10}, r"task.fold must be an integer 0-9"),
        ({"train_on": "all"}, r"task.train_on must be one of"),
    ],
)
def test_bad_ocr_settings_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        OcrTask(**kwargs)


def test_learch_train_says_a_missing_letter_data_in_one_line(tmp_path):
    proc = run_script(
        "train.py",
        "task=ocr",
        "task.data.root=/nonexistent/letter.data",
        f"hydra.run.dir={tmp_path}",
        check=False,
        threads=1,
    )
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert (
        proc.stderr.strip().splitlines()[-1].startswith("error: /nonexistent/letter.data does not exist")
    ), proc.stderr


def test_the_fig_7_1_script_runs_small_and_writes_its_table(tmp_path):
    out = tmp_path / "ocr.md"
    args = ["--words", "100", "--seed", "4", "--iterations", "1", "--rest-iterations", "1", "--out", str(out)]
    run_script("repro_ocr.py", *args, threads=1)
    text = out.read_text()
    for risk in ("structured", "perceptron", "unstructured", "independent"):
        assert f"| {risk} | " in text
    assert "--seed 4" in text and "| 0.20 |" in text and out.with_suffix(".png").is_file()
