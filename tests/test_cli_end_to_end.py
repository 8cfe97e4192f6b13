"""train -> predict -> evaluate through the real command line, on a tiny data set in the folder format."""

import json

import pytest
from helpers import ROOT, run_script

from learch_torch.tasks.navigation import GeneratedData, generate_split
from learch_torch.tasks.navigation.folder import read_split, write_split


def run(script, *args, check=True):
    return run_script(script, *args, check=check)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("nav")
    cfg = GeneratedData(num_train=2, num_val=1, num_test=1, size=32, paths_per_map=2, seed=4)
    for split in ("train", "val", "test"):
        write_split(root, split, generate_split(cfg, split))
    return root


@pytest.mark.slow
def test_train_predict_evaluate(tiny_data, tmp_path):
    run_dir = tmp_path / "run"
    run(
        "train.py",
        "task=navigation",
        f"task.data.root={tiny_data}",
        "trainer.iterations=2",
        "regressor.steps=20",
        "regressor.members=2",
        "logger.images_every=1",
        f"hydra.run.dir={run_dir}",
    )
    assert (run_dir / "config.yaml").is_file()
    assert (run_dir / "checkpoints" / "last.pt").is_file() and (run_dir / "checkpoints" / "best.pt").is_file()
    events = list((run_dir / "tb").glob("events.out.tfevents.*"))
    assert events, "TensorBoard event file missing"
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(events[0]))
    acc.Reload()
    tags = acc.Tags()
    for tag in (
        "train/objective",
        "val/objective",
        "val/cost_ratio",
        "val/path_match",
        "fit/loss",
        "step_size",
        "time/planning",
        "time/fitting",
        "time/cost_eval",
    ):
        assert tag in tags["scalars"], tag
    assert "val/costmap_0" in tags["images"] and "impulses/weights" in tags["histograms"]

    ck = run_dir / "checkpoints" / "last.pt"
    image = sorted((tiny_data / "test").glob("*.png"))[0]
    out = tmp_path / "pred"
    run("predict.py", f"checkpoint={ck}", f"image={image}", "start=[0,0]", "goal=[31,31]", f"out_dir={out}")
    pred = json.loads((out / "prediction.json").read_text())
    assert pred["path"][0] == [0, 0] and pred["path"][-1] == [31, 31] and pred["cost"] > 0
    assert (out / "costmap.png").is_file() and (out / "overlay.png").is_file()

    queries = tmp_path / "q.json"
    queries.write_text(
        json.dumps(
            [
                {"image": str(image), "start": [1, 2], "goal": [30, 5]},
                {"image": str(image), "start": [5, 5], "goal": [6, 6]},
            ]
        )
    )
    run("predict.py", f"checkpoint={ck}", f"queries={queries}", f"out_dir={out}")
    preds = json.loads((out / "predictions.json").read_text())
    assert [p["path"][0] for p in preds] == [[1, 2], [5, 5]]

    proc = run("evaluate.py", f"checkpoint={ck}", f"task.data.root={tiny_data}", "split=test")
    metrics = json.loads(proc.stdout.strip().splitlines()[-1])
    assert metrics["split"] == "test" and metrics["examples"] == 2
    assert {"objective", "cost_ratio", "path_match", "baseline_uniform"} <= set(metrics)

    # Resume continues the same run directory to more iterations.
    run(
        "train.py",
        f"task.data.root={tiny_data}",
        "trainer.iterations=3",
        "regressor.steps=20",
        "regressor.members=2",
        "trainer.resume=true",
        f"hydra.run.dir={run_dir}",
    )
    from learch_torch.io.checkpoint import load_checkpoint

    assert load_checkpoint(ck)["iteration"] == 3

    # Bad inputs: clear one-line errors, exit status 2.
    bad = run(
        "predict.py",
        f"checkpoint={ck}",
        f"image={image}",
        "start=[0,0]",
        "goal=[99,99]",
        f"out_dir={tmp_path / 'bad'}",
        check=False,
    )
    assert bad.returncode == 2 and "outside the map" in bad.stderr and "Traceback" not in bad.stderr
    (tmp_path / "broken.pt").write_bytes(ck.read_bytes()[:100])
    bad = run("evaluate.py", f"checkpoint={tmp_path / 'broken.pt'}", check=False)
    assert bad.returncode == 2 and "corrupt or truncated" in bad.stderr


def test_mistyped_key_gets_hydras_error(tmp_path):
    proc = run("train.py", "trainer.iteratons=3", f"hydra.run.dir={tmp_path}", check=False)
    assert proc.returncode != 0 and "iteratons" in proc.stderr and "Traceback" not in proc.stderr
    proc = run("train.py", "learner=nonexistent", f"hydra.run.dir={tmp_path}", check=False)
    assert proc.returncode != 0 and "nonexistent" in proc.stderr


def test_shipped_example_data_reads():
    for split in ("train", "val", "test"):
        recs = read_split(ROOT / "data" / "navigation_example", split)
        assert recs and all(r.hidden_costs is not None for r in recs)


def test_folder_format_errors(tmp_path):
    cfg = GeneratedData(num_train=1, num_val=0, num_test=0, size=16, paths_per_map=1)
    write_split(tmp_path, "train", generate_split(cfg, "train"))
    meta = next((tmp_path / "train").glob("*.json"))
    meta.write_text(json.dumps({"paths": [[[0, 0], [5, 5]]]}))
    with pytest.raises(ValueError, match="not neighbours"):
        read_split(tmp_path, "train")
    meta.write_text(json.dumps({"paths": [[[0, 0], [0, 99]]]}))
    with pytest.raises(ValueError, match="outside the image"):
        read_split(tmp_path, "train")
    meta.write_text("{oops")
    with pytest.raises(ValueError, match="invalid JSON"):
        read_split(tmp_path, "train")
    with pytest.raises(FileNotFoundError, match="val"):
        read_split(tmp_path, "val")
