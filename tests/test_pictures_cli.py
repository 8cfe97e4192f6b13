"""``learch-evaluate pictures=true`` through the real command line: one PNG per example of the split in
RUN/pictures/SPLIT, said in one note line, the metrics the same as without pictures; pictures=false writes none."""

import json

import cv2
import pytest
from helpers import ROOT, run_script


@pytest.mark.slow
def test_evaluate_writes_one_picture_per_example_of_the_split(tmp_path):
    root = ROOT / "data" / "navigation_example"
    run_dir = tmp_path / "run"
    run_script(
        "train.py",
        f"task.data.root={root}",
        "trainer.iterations=1",
        "regressor.steps=5",
        "regressor.members=1",
        f"hydra.run.dir={run_dir}",
        threads=1,
    )
    ck = run_dir / "checkpoints" / "best.pt"
    args = (f"checkpoint={ck}", f"task.data.root={root}", "split=val")
    plain = run_script("evaluate.py", *args)
    assert not (run_dir / "pictures").exists() and "pictures" not in plain.stderr
    drawn = run_script("evaluate.py", *args, "pictures=true")
    out = run_dir / "pictures" / "val"
    files = sorted(out.glob("*.png"))
    examples = json.loads(plain.stdout.splitlines()[-1])["examples"]
    assert [f.name[:4] for f in files] == [f"{i:03d}_" for i in range(examples)] and examples >= 2
    notes = [line for line in drawn.stderr.splitlines() if "pictures=true" in line]
    assert notes == [f"note: pictures=true: {examples} pictures (demonstrated vs learned plan) in {out}"]
    assert all(cv2.imread(str(f)).shape[1] >= 480 for f in files)
    assert json.loads(drawn.stdout.splitlines()[-1]) == json.loads(plain.stdout.splitlines()[-1])
