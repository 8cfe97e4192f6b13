"""An option that needs an extra the environment lacks ends in one line naming the extra to install, from the
library and from the command-line guard (never a traceback)."""

from __future__ import annotations

import sys

import pytest
from omegaconf import OmegaConf

from learch_torch import cli


@pytest.mark.parametrize(
    "module, load, extra",
    [
        ("maxflow", "learch_torch.structured.amn:_maxflow", "ladar"),
        ("cvxpy", "learch_torch.structured.amn_qp:_cvxpy", "qp"),
        ("rtree", "learch_torch.tasks.ladar.scene:_trimesh", "ladar"),
        ("osmnx", "learch_torch.tasks.taxi.osm:need_osmnx", "osm"),
    ],
)
def test_a_missing_extra_is_named_in_one_line(monkeypatch, capsys, module, load, extra):
    import importlib

    mod, fn = load.split(":")
    loader = getattr(importlib.import_module(mod), fn)
    monkeypatch.setitem(sys.modules, module, None)  # import of a module set to None raises ImportError
    with pytest.raises((ImportError, ValueError), match=rf"pip install -e '\.\[{extra}\]'"):
        loader()
    with pytest.raises(SystemExit) as stop:
        cli.guard(lambda _cfg: loader(), OmegaConf.create({}))
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and f".[{extra}]" in err


def test_the_ocr_word_list_names_its_extra(monkeypatch):
    from learch_torch.tasks.ocr import letters

    monkeypatch.setitem(sys.modules, "wordfreq", None)
    with pytest.raises(ImportError, match=r"pip install -e '\.\[ocr\]'"):
        letters.english_words(10)
