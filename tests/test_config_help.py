"""Every key of every config the tools compose has a help line in ``--help`` (a comment in ``conf/``, or the
docstring of its ``_target_``): ``learch-train`` with each option of each config group, ``learch-predict``,
``learch-evaluate``, ``learch-distill`` and ``conf/plan_arm.yaml``."""

from __future__ import annotations

from pathlib import Path

import pytest

from learch_torch import cli

CONF = Path(cli.CONFIG_DIR)
GROUPS = ("task", "learner", "regressor", "trainer", "logger", "experiment")
CONFIGS = [
    ("train", []),
    *[("train", [f"{g}={p.stem}"]) for g in GROUPS for p in sorted((CONF / g).glob("*.yaml"))],
    ("predict", []),
    ("evaluate", []),
    ("distill", []),
    ("plan_arm", []),
]


def test_every_config_group_option_is_walked():
    named = {o[0].split("=")[0] for _, o in CONFIGS if o}
    groups = {p.name for p in CONF.iterdir() if p.is_dir() and p.name != "arm"}  # arm: plan_arm's
    assert groups == named
    assert {n for n, _ in CONFIGS} >= {p.stem for p in CONF.glob("*.yaml")}


@pytest.mark.parametrize("name, overrides", CONFIGS, ids=[" ".join([n, *o]) for n, o in CONFIGS])
def test_every_key_has_a_help_line(name, overrides):
    _, _, rows = cli.help_rows(name, overrides)
    assert len(rows) >= 5
    missing = [key for key, _, text in rows if not text.strip()]
    assert not missing, f"{name} {overrides}: keys without a help line (add a comment in conf/): {missing}"


def test_help_prints_each_key_with_its_line(capsys):
    cli._help("train", ["task=footstep"])
    keys = [
        ln
        for ln in capsys.readouterr().out.splitlines()
        if ln.startswith("  task.") or ln.startswith("  trainer.")
    ]
    assert keys and all(" # " in ln for ln in keys)
    assert any(ln.startswith("  task.data.generated.length: 3.0") and "board length (m)" in ln for ln in keys)
