"""Named runs (``conf/experiment/NAME.yaml``, ``learch-train experiment=NAME``) equal the documented commands
they reproduce: each file names its doc page, the command as the page prints it and its ``experiment=NAME``
form; both appear on the page, and both compose through ``conf/train.yaml`` to the same resolved config
(``hydra`` keys aside), so a doc command and its experiment cannot drift apart. One experiment trains one
iteration through ``learch_torch.apps.train.train``."""

import re
import shlex
from pathlib import Path

import pytest
from helpers import ROOT
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf, open_dict

CONF = ROOT / "conf"
EXPERIMENTS = sorted((CONF / "experiment").glob("*.yaml"))
TOOLS = ("learch-train", "scripts/train.py")


def _header(path: Path) -> dict[str, str]:
    """The ``# doc:``, ``# command:`` and ``# usage:`` lines of an experiment file."""
    out = {}
    for line in path.read_text().splitlines():
        m = re.match(r"^# (doc|command|usage): (.+)$", line)
        if m:
            out[m.group(1)] = m.group(2).strip()
    return out


def _overrides(command: str) -> list[str]:
    """The overrides of a ``learch-train`` / ``python scripts/train.py`` command line, ``hydra.*`` left out."""
    words = shlex.split(command)
    at = next(i for i, w in enumerate(words) if w in TOOLS)
    return [w for w in words[at + 1 :] if not w.startswith("hydra.")]


def _resolved(overrides: list[str]) -> dict:
    """The composed train config, resolved as in a run whose folder is ``RUN`` (``hydra`` keys left out)."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3", job_name="train"):
        cfg = compose(config_name="train", overrides=overrides, return_hydra_config=True)
    cfg.hydra.runtime.output_dir = "RUN"  # what ${hydra:runtime.output_dir} reads in a run
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        del cfg["hydra"]
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def _flat(text: str) -> str:
    return " ".join(text.replace("\\\n", " ").split())


def test_every_experiment_starts_as_a_global_package():
    assert len(EXPERIMENTS) >= 10
    for path in EXPERIMENTS:
        assert path.read_text().splitlines()[0] == "# @package _global_", path.name


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.stem)
def test_an_experiment_composes_as_its_documented_command(path):
    head = _header(path)
    assert set(head) == {"doc", "command", "usage"}, f"{path.name}: needs # doc:, # command: and # usage:"
    page = _flat((ROOT / head["doc"]).read_text())
    assert _flat(head["command"]) in page, f"{head['doc']} no longer prints {head['command']!r}"
    assert _flat(head["usage"]) in page, f"{head['doc']} does not give the experiment form {head['usage']!r}"
    usage = _overrides(head["usage"])
    assert f"experiment={path.stem}" in usage
    assert _resolved(usage) == _resolved(_overrides(head["command"]))
    assert _resolved(usage) != _resolved([]) or path.stem == "navigation_demo"  # it sets something


def test_the_default_run_has_no_experiment():
    assert _resolved([]) == _resolved(["experiment=navigation_demo"])
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3", job_name="train"):
        cfg = compose(config_name="train", return_hydra_config=True)
    assert cfg.hydra.runtime.choices.experiment is None


def test_the_command_line_wins_over_an_experiment():
    cfg = _resolved(["experiment=grasp", "trainer.iterations=2"])
    assert cfg["trainer"]["iterations"] == 2 and cfg["regressor"]["hidden"] == 3


def test_an_experiment_trains_one_iteration(tmp_path, one_torch_thread):
    from learch_torch.apps.train import train

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3", job_name="train"):
        cfg = compose(
            config_name="train",
            overrides=[
                "experiment=taxi_maxent",
                "trainer.iterations=1",
                "task.data.generated.rows=5",
                "task.data.generated.cols=5",
                "task.data.generated.num_train=12",
                "task.data.generated.num_val=6",
                "task.data.generated.num_test=6",
                "regressor.members=2",
                "regressor.steps=5",
                "trainer.progress=false",
                f"trainer.checkpoint_dir={tmp_path / 'checkpoints'}",
                "logger=none",
            ],
        )
    assert cfg.learner.objective_kind == "nll" and cfg.task._target_.endswith("TaxiTask")
    summary = train(cfg, run_dir=str(tmp_path))
    assert summary["final"]["iteration"] == 1
    assert (tmp_path / "checkpoints" / "last.pt").is_file()
