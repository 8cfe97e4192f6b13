"""Bad inputs and faults through the real command line (docs/cli.md): one line ``error: ...`` naming the file, key
or value (exit status 2, no traceback), nothing the user made overwritten without being asked, and what was
converted or left out said as ``note: ...`` lines.

To keep this fast, one Python process runs every invocation in turn through the console-script entry points
(``learch_torch.cli.*_main`` and ``scripts/make_navigation_data.py``) with ``sys.argv`` set, exactly as the
installed commands do; a few cases run as separate processes (a kill, the scripts as files).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from helpers import ROOT, run_script

from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.navigation import GeneratedData, generate_split
from learch_torch.tasks.navigation.folder import write_split

RUNNER = r"""
import contextlib, hashlib, io, json, os, runpy, sys, time, traceback
from learch_torch import cli
ENTRIES = {"train": cli.train_main, "predict": cli.predict_main, "evaluate": cli.evaluate_main,
           "distill": cli.distill_main}
jobs = json.loads(open(sys.argv[1]).read())
results = {}
home = os.getcwd()
for job in jobs:
    err, out = io.StringIO(), io.StringIO()
    rc = 0
    os.chdir(job.get("cwd", home))
    sys.argv = [job["tool"], *job["args"]]
    t0 = time.perf_counter()
    if job["tool"] == "sha":  # a file's digest between two invocations
        results[job["name"]] = {"sha": hashlib.sha256(open(job["args"][0], "rb").read()).hexdigest()}
        continue
    if job["tool"] == "write":  # plant a file, e.g. the partial checkpoint a kill -9 leaves
        open(job["args"][0], "w").write(job["args"][1])
        continue
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            if job["tool"].endswith(".py"):
                runpy.run_path(job["tool"], run_name="__main__")
            else:
                ENTRIES[job["tool"]]()
        except SystemExit as e:
            rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        except BaseException:
            rc = -1
            traceback.print_exc()
    os.chdir(home)
    results[job["name"]] = {"rc": rc, "stderr": err.getvalue(), "stdout": out.getvalue(),
                            "seconds": time.perf_counter() - t0}
print(json.dumps(results))
"""

MAKE_DATA = str(ROOT / "scripts" / "make_navigation_data.py")
SMALL = ["regressor.members=1", "regressor.hidden=2", "regressor.steps=5", "trainer.threads=1"]


def _record_set(root: Path, seed: int = 3, n_train: int = 1) -> None:
    cfg = GeneratedData(num_train=n_train, num_val=1, num_test=0, size=16, paths_per_map=1, seed=seed)
    for split in ("train", "val"):
        write_split(root, split, generate_split(cfg, split))


def _first(root: Path, split: str = "train") -> str:
    return sorted((root / split).glob("*.json"))[0].stem


def _make_inputs(tmp: Path) -> tuple[list[dict], dict]:
    """Every data folder, query file and checkpoint stand-in the jobs need, and the jobs."""
    work = tmp / "work"
    work.mkdir()
    # A data set as a user might bring it: PNG, JPEG, upper-case .PNG, grayscale, RGBA and 16-bit images, and a
    # stray file.
    data = work / "data"
    _record_set(data, n_train=6)
    train = data / "train"
    stems = sorted(p.stem for p in train.glob("*.png"))
    img = [cv2.imread(str(train / f"{s}.png")) for s in stems]
    (train / f"{stems[1]}.png").unlink()
    cv2.imwrite(str(train / f"{stems[1]}.jpg"), img[1], [cv2.IMWRITE_JPEG_QUALITY, 95])
    (train / f"{stems[2]}.png").rename(train / f"{stems[2]}.PNG")
    cv2.imwrite(str(train / f"{stems[3]}.png"), cv2.cvtColor(img[3], cv2.COLOR_BGR2GRAY))
    cv2.imwrite(str(train / f"{stems[4]}.png"), cv2.cvtColor(img[4], cv2.COLOR_BGR2BGRA))
    cv2.imwrite(str(train / f"{stems[5]}.png"), img[5].astype(np.uint16) * 257)
    (train / "notes.txt").write_text("not data")

    bad = {}
    for name in ("json_without_image", "repeated_cell", "ragged", "garbage_cost", "nan_cost", "bool_path"):
        root = tmp / name
        _record_set(root)
        bad[name] = root / "train" / _first(root)
    bad["json_without_image"].with_suffix(".png").unlink()
    bad["repeated_cell"].with_suffix(".json").write_text(
        json.dumps({"paths": [[[0, 0], [0, 1], [0, 1], [1, 2]]]})
    )
    bad["ragged"].with_suffix(".json").write_text(json.dumps({"paths": [[[0, 0], [0, 1, 2]]]}))
    bad["bool_path"].with_suffix(".json").write_text(json.dumps({"paths": [[[True, False], [1, 1]]]}))
    Path(f"{bad['garbage_cost']}.cost.npy").write_bytes(os.urandom(200))
    np.save(f"{bad['nan_cost']}.cost.npy", np.full((16, 16), np.nan, np.float32))

    run = tmp / "run"
    ck = run / "checkpoints" / "last.pt"
    image = str(sorted((data / "val").glob("*.png"))[0])
    q_null = tmp / "q_null.json"
    q_null.write_text(json.dumps([{"image": None, "start": [0, 0], "goal": [3, 3]}]))
    (tmp / "random.pt").write_bytes(os.urandom(1000))
    (tmp / "a_file").write_text("x")
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    pred = ["checkpoint=" + str(ck), "image=" + image, "goal=[3,3]"]
    jobs = [
        # Training as a user does it: a relative data root, from the folder that holds it.
        dict(
            name="train",
            tool="train",
            cwd=str(work),
            args=[
                "task.data.root=data",
                "trainer.iterations=1",
                "logger.images_every=1",
                *SMALL,
                f"hydra.run.dir={run}",
            ],
        ),
        dict(name="sha_before_again", tool="sha", args=[str(ck)]),
        dict(
            name="train_again",
            tool="train",
            args=[f"task.data.root={data}", "trainer.iterations=1", *SMALL, f"hydra.run.dir={run}"],
        ),
        dict(name="sha_after_again", tool="sha", args=[str(ck)]),
        dict(name="plant", tool="write", args=[str(ck.parent / ".last.pt.killed.tmp"), "partial"]),
        dict(
            name="resume_respelled",
            tool="train",
            cwd=str(tmp),
            args=[
                "task.data.root=work/./data/../data",
                "trainer.iterations=2",
                "trainer.resume=true",
                "logger=none",
                *SMALL,
                f"hydra.run.dir={run}",
            ],
        ),
        dict(
            name="evaluate_elsewhere",
            tool="evaluate",
            cwd=str(elsewhere),
            args=[f"checkpoint={ck}", "split=val"],
        ),
        dict(
            name="monitor_bogus",
            tool="train",
            args=[
                f"task.data.root={data}",
                "trainer.monitor=val/bogus",
                *SMALL,
                f"hydra.run.dir={tmp / 'r1'}",
            ],
        ),
        *[
            dict(
                name=name,
                tool="train",
                args=[f"task.data.root={data}", bad, f"hydra.run.dir={tmp / f'r{i}'}"],
            )
            for i, (name, bad) in enumerate(
                [
                    ("sigmas", "task.sigmas=[-1]"),
                    ("seed", "seed=abc"),
                    ("device_bogus", "device=bogus"),
                    ("device_cuda", "device=cuda"),
                ],
                start=2,
            )
        ],
        dict(name="mistyped_key", tool="train", args=["trainer.iteratons=3", f"hydra.run.dir={tmp / 'r6'}"]),
        dict(
            name="run_dir_file",
            tool="train",
            args=[f"task.data.root={data}", f"hydra.run.dir={tmp / 'a_file'}"],
        ),
        *[
            dict(
                name=name,
                tool="train",
                args=[f"task.data.root={path.parent.parent}", *SMALL, f"hydra.run.dir={tmp / ('r_' + name)}"],
            )
            for name, path in bad.items()
        ],
        dict(name="predict", tool="predict", args=[*pred, "start=[0,0]", f"out_dir={tmp / 'pred'}"]),
        dict(name="predict_again", tool="predict", args=[*pred, "start=[0,0]", f"out_dir={tmp / 'pred'}"]),
        dict(
            name="predict_overwrite",
            tool="predict",
            args=[*pred, "start=[0,1]", "overwrite=true", f"out_dir={tmp / 'pred'}"],
        ),
        dict(name="start_abc", tool="predict", args=[*pred, "start=abc", f"out_dir={tmp / 'p1'}"]),
        dict(name="start_bools", tool="predict", args=[*pred, "start=[true,false]", f"out_dir={tmp / 'p2'}"]),
        dict(name="out_dir_file", tool="predict", args=[*pred, "start=[0,0]", f"out_dir={tmp / 'a_file'}"]),
        dict(
            name="image_null",
            tool="predict",
            args=[f"checkpoint={ck}", f"queries={q_null}", f"out_dir={tmp / 'p3'}"],
        ),
        dict(
            name="random_checkpoint",
            tool="predict",
            args=[
                f"checkpoint={tmp / 'random.pt'}",
                "image=" + image,
                "start=[0,0]",
                "goal=[3,3]",
                f"out_dir={tmp / 'p4'}",
            ],
        ),
        dict(
            name="predict_cuda",
            tool="predict",
            args=[*pred, "start=[0,0]", "device=cuda", f"out_dir={tmp / 'p5'}"],
        ),
        dict(name="evaluate_bogus_device", tool="evaluate", args=[f"checkpoint={ck}", "device=bogus"]),
        dict(name="distill_existing_out", tool="distill", args=[f"checkpoint={ck}", f"out={tmp / 'a_file'}"]),
        dict(name="help_train", tool="train", args=["--help"]),
        dict(name="help_predict", tool="predict", args=["--help"]),
        *[
            dict(name=f"make_data{args}", tool=MAKE_DATA, args=args.split())
            for args in (
                "--paths 0",
                "--size 0",
                "--size 2",
                "--train -1",
                f"--out {tmp / 'a_file'}",
                f"--out {data}",
                "--size abc",
            )
        ],
    ]
    return jobs, {"tmp": tmp, "data": data, "run": run, "ck": ck, "bad": bad}


def _run_jobs(jobs: list[dict], ctx: dict) -> dict:
    spec = ctx["tmp"] / "jobs.json"
    spec.write_text(json.dumps(jobs))
    proc = subprocess.run(
        [sys.executable, "-c", RUNNER, str(spec)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli_errors")
    jobs, ctx = _make_inputs(tmp)
    results = _run_jobs(jobs, ctx)
    return results, ctx


def _error(result: dict, pattern: str) -> str:
    """The result is a one-line ``error:`` matching ``pattern``, exit status 2, no traceback."""
    err = result["stderr"]
    assert result["rc"] == 2, result
    assert "Traceback" not in err and "Error executing job" not in err, err
    errors = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1, err
    import re

    assert re.search(pattern, errors[0]), errors[0]
    return errors[0]


# ------------------------------------------------------------------ training: data, work and noise
def test_training_says_what_it_loaded_converted_and_ignored(runs):
    results, ctx = runs
    r = results["train"]
    assert r["rc"] == 0, r["stderr"]
    err = r["stderr"]
    assert "train: 6 images (16x16), 6 paths" in err and "val: 1 image (16x16), 1 path" in err
    assert "grayscale converted to RGB" in err and "alpha channel dropped" in err
    assert "16-bit values scaled to 8 bits" in err and "notes.txt" in err
    assert "Traceback" not in err
    assert "TensorBoard: tensorboard --logdir" in r["stdout"]
    assert not list(ctx["run"].glob("*.log")), "no empty log files in the run directory"


def test_relative_data_root_is_stored_resolved_and_evaluate_works_elsewhere(runs):
    results, ctx = runs
    saved = load_checkpoint(ctx["ck"])["config"]["task"]["data"]["root"]
    assert saved == str(ctx["data"].resolve())
    r = results["evaluate_elsewhere"]
    assert r["rc"] == 0, r["stderr"]
    assert json.loads(r["stdout"].strip().splitlines()[-1])["split"] == "val"


def test_rerun_into_a_run_directory_is_refused_and_overwrites_nothing(runs):
    results, ctx = runs
    _error(results["train_again"], r"checkpoints already holds last\.pt and best\.pt.*trainer\.resume=true")
    assert results["sha_before_again"] == results["sha_after_again"]


def test_resume_with_the_folder_spelled_differently_continues_and_removes_partial_files(runs):
    results, ctx = runs
    r = results["resume_respelled"]
    assert r["rc"] == 0, r["stderr"]
    assert "removed" in r["stderr"] and ".last.pt.killed.tmp" in r["stderr"]
    assert not list((ctx["run"] / "checkpoints").glob("*.tmp"))
    assert load_checkpoint(ctx["ck"])["iteration"] == 2
    assert "TensorBoard" not in r["stdout"], "logger=none: no TensorBoard line"


def test_tensorboard_gets_the_resolved_config_and_hparams(runs):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _, ctx = runs
    events = sorted((ctx["run"] / "tb").glob("events.out.tfevents.*"))
    acc = EventAccumulator(str(events[0]))
    acc.Reload()
    assert "config/text_summary" in acc.Tags()["tensors"]
    hparams = acc.SummaryMetadata("_hparams_/experiment").plugin_data
    assert hparams.plugin_name == "hparams"
    assert b"trainer.iterations" in hparams.content and b"val/objective" in hparams.content
    text = acc.Tensors("config/text_summary")[0].tensor_proto.string_val[0].decode()
    assert f"root: {ctx['data'].resolve()}" in text


@pytest.mark.parametrize(
    "name, pattern",
    [
        ("monitor_bogus", r"trainer\.monitor=val/bogus is not a validation metric.*val/objective"),
        ("sigmas", r"task\.sigmas must hold positive numbers.*-1"),
        ("seed", r"seed=abc must be an integer"),
        ("device_bogus", r"device=bogus is not a device name; use device=cpu"),
        ("mistyped_key", r"iteratons"),
        ("run_dir_file", r"hydra\.run\.dir=.*a_file is an existing file"),
        ("json_without_image", r"train_000\.json has no image beside it"),
        (
            "repeated_cell",
            r"train_000\.json path 0: cells 1 and 2 are both \[0, 1\].*remove the repeated cell",
        ),
        ("ragged", r"train_000\.json path 0: cell 1 is \[0, 1, 2\]"),
        ("bool_path", r"train_000\.json path 0: cell 0 is \[True, False\]"),
        ("garbage_cost", r"train_000\.cost\.npy is not a NumPy \.npy array.*delete it"),
        ("nan_cost", r"train_000\.cost\.npy: 256 of 256 values are NaN"),
    ],
)
def test_bad_training_input_gets_one_line(runs, name, pattern):
    _error(runs[0][name], pattern)


def test_cuda_without_cuda_says_so(runs):
    import torch

    if torch.cuda.is_available():
        pytest.skip("CUDA is available here")
    _error(runs[0]["device_cuda"], r"device=cuda: CUDA is not available .*use device=cpu")
    _error(runs[0]["predict_cuda"], r"device=cuda: CUDA is not available")


# ------------------------------------------------------------------ predict, evaluate, distill
def test_predict_writes_pictures_and_never_overwrites_unasked(runs):
    results, ctx = runs
    assert results["predict"]["rc"] == 0, results["predict"]["stderr"]
    out = ctx["tmp"] / "pred"
    assert (out / "overlay.png").is_file() and (out / "costmap.png").is_file()
    _error(results["predict_again"], r"prediction\.json already exists.*overwrite=true")
    assert results["predict_overwrite"]["rc"] == 0
    assert json.loads((out / "prediction.json").read_text())["path"][0] == [0, 1]


@pytest.mark.parametrize(
    "name, pattern",
    [
        ("start_abc", r"start must be \[row,col\] with two integers, got 'abc'"),
        ("start_bools", r"start must be \[row,col\] with two integers, got \[True, False\]"),
        ("out_dir_file", r"out_dir=.*a_file is an existing file; give a folder"),
        ("image_null", r"q_null\.json: query 0: the query lacks \['image'\]"),
        ("random_checkpoint", r"random\.pt is corrupt or truncated .*use another checkpoint"),
        ("evaluate_bogus_device", r"device=bogus is not a device name"),
        ("distill_existing_out", r"out=.*a_file already exists.*overwrite=true"),
    ],
)
def test_bad_inference_input_gets_one_line(runs, name, pattern):
    line = _error(runs[0][name], pattern)
    assert "weights_only" not in line


def test_help_explains_the_keys_of_the_chosen_config(runs):
    results, _ = runs
    train = results["help_train"]["stdout"]
    assert "trainer.iterations: 30" in train and "# total iterations" in train
    assert "learner: additive, bc, blackbox, bundle, direct_mmp, [exp_learch], linear_mmp" in train
    predict = results["help_predict"]["stdout"]
    for key in ("start: null", "heights: null", "approach: null", "overwrite: false"):
        assert key in predict
    assert "# [row, col] start cell" in predict


@pytest.mark.parametrize(
    "args, pattern",
    [
        ("--paths 0", r"--paths 0: must be at least 1"),
        ("--size 0", r"--size 0: must be at least 16"),
        ("--size 2", r"--size 2: must be at least 16"),
        ("--train -1", r"--train -1: must be at least 1"),
        ("--out {tmp}/a_file", r"--out .*a_file is an existing file"),
        ("--out {data}", r"--out .*data already holds files.*--overwrite"),
        ("--size abc", r"argument --size: invalid int value: 'abc'"),
    ],
)
def test_make_navigation_data_refuses_bad_arguments(runs, args, pattern):
    results, ctx = runs
    name = "make_data" + args.format(tmp=ctx["tmp"], data=ctx["data"])
    _error(results[name], pattern)


# ------------------------------------------------------------------ separate processes
def test_a_killed_training_leaves_no_partial_files_and_resumes(tmp_path):
    """SIGTERM mid-run: exit status 130, a one-line message, no *.tmp, a loadable last.pt to resume from."""
    data = tmp_path / "data"
    _record_set(data, n_train=1)
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            str(ROOT / "scripts" / "train.py"),
            f"task.data.root={data}",
            "trainer.iterations=100000",
            "logger=none",
            *SMALL,
            f"hydra.run.dir={run}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    last = run / "checkpoints" / "last.pt"
    deadline = time.time() + 600  # generous: a loaded machine can take minutes to reach iteration 2

    def reached() -> bool:
        return last.is_file() and load_checkpoint(last)["iteration"] >= 2

    while time.time() < deadline and proc.poll() is None and not reached():
        time.sleep(0.2)
    assert proc.poll() is None and reached(), "training ended or never reached iteration 2 before the kill"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("error: interrupted;") and "trainer.resume=true" in err
    assert "Traceback" not in err
    assert not list((run / "checkpoints").glob("*.tmp"))
    assert load_checkpoint(last)["iteration"] >= 2


def test_scripts_as_files_give_one_line_errors(tmp_path):
    bad = run_script("make_navigation_data.py", "--paths", "0", "--out", str(tmp_path / "d"), check=False)
    assert bad.returncode == 2 and bad.stderr.startswith("error: --paths 0") and "Traceback" not in bad.stderr
    assert not (tmp_path / "d").exists()
