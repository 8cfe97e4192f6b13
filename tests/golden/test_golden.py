"""Every golden case recomputed and compared with its stored result exactly (``==`` on floats).

The goldens are today's outputs (``tests/golden/data``), written by ``python -m tests.golden.generate``; a
refactoring that changes no number keeps them all green. Keys starting with ``time/`` are not compared.
"""

from __future__ import annotations

import json

import pytest
import torch

from .cases import CHECKPOINT_LIMIT, all_cases, canonical, checkpoint_file, mismatches

pytestmark = pytest.mark.xdist_group("golden")

CASES = all_cases()
SHOWN = 20  # mismatches listed per failing case


@pytest.fixture(autouse=True)
def one_torch_thread():
    """One torch thread, as the goldens were computed with (float32 reductions split by thread count)."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_golden(case, tmp_path):
    assert case.path.is_file(), (
        f"golden {case.name}: {case.path} is missing; write it with python -m tests.golden.generate --only {case.name}"
    )
    if case.checkpoint is not None:
        stored = checkpoint_file(case.checkpoint)
        assert stored.is_file(), f"golden {case.name}: the stored checkpoint {stored} is missing"
        assert stored.stat().st_size <= CHECKPOINT_LIMIT, f"golden {case.name}: {stored} is not tiny"
    expected = json.loads(case.path.read_text())
    got = json.loads(json.dumps(canonical(case.compute(tmp_path))))
    diff = list(mismatches(expected, got))
    lines = [f"  {where}: golden={want!r} now={have!r}" for where, want, have in diff[:SHOWN]]
    more = f"\n  ... and {len(diff) - SHOWN} more" if len(diff) > SHOWN else ""
    assert not diff, f"golden {case.name} differs at {len(diff)} places:\n" + "\n".join(lines) + more


def test_every_golden_file_has_a_case():
    """No stale golden files: each one under data/ belongs to a case (or is a case's stored checkpoint)."""
    from .cases import DATA

    known = {c.path for c in CASES} | {checkpoint_file(c.checkpoint) for c in CASES if c.checkpoint}
    stale = sorted(str(p.relative_to(DATA)) for p in DATA.rglob("*") if p.is_file() and p not in known)
    assert not stale, f"golden files without a case: {stale}"
