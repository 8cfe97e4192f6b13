"""Output folders that keep earlier runs (learch_torch.io.output_dirs)."""

from __future__ import annotations

from learch_torch.io.output_dirs import unused_dir


def test_unused_dir_versions_a_folder_that_holds_output(tmp_path):
    out = tmp_path / "run"
    assert unused_dir(out) == out  # missing
    out.mkdir()
    assert unused_dir(out) == out  # empty: nothing to lose
    (out / "notes.txt").write_text("x")
    assert unused_dir(out, ("plan.json",)) == out  # holds none of the named outputs
    assert unused_dir(out) == tmp_path / "run-2"
    (tmp_path / "run-2").mkdir()
    (tmp_path / "run-2" / "plan.json").write_text("{}")
    (tmp_path / "run-3").write_text("a file, not a folder")
    (out / "plan.json").write_text("{}")
    assert unused_dir(out, ("plan.json",)) == tmp_path / "run-4"
