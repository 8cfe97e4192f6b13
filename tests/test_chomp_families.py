"""The hard scene family's end configurations (learch_torch.chomp.families), built with the plan_arm default planner
(``arm.planner.threads: auto``, which end_configurations once passed to torch as a thread count and failed on)."""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from learch_torch.chomp.families import LAYOUTS, end_configurations, layout

pytestmark = pytest.mark.usefixtures("one_torch_thread")
ROOT = Path(__file__).resolve().parents[1]


def _planner(scene):
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("plan_arm", overrides=["arm.planner.config.iterations=1"])
    assert cfg.arm.planner.threads == "auto"  # the default this test guards
    return instantiate(cfg.arm.planner, _partial_=True)(scene=scene, grid=None, voxel=0.05)


def test_end_configurations_are_free_in_their_regions_and_reach_the_hub():
    lay = layout(LAYOUTS[2], seed=2)  # window
    planner = _planner(lay.scene)
    names, ends, hub_ok = end_configurations(planner, lay, count=2, samples=8, seed=2)
    assert names[0] == "home" and torch.equal(ends[0], torch.zeros(7, dtype=ends.dtype))
    assert len(names) == ends.shape[0] == hub_ok.shape[0] >= 2 and bool(hub_ok.all())
    robot = planner.robot
    # float32 ends: compare at their precision
    lo, hi = robot.lower.to(ends.dtype), robot.upper.to(ends.dtype)
    assert bool(((ends >= lo) & (ends <= hi)).all())
    # the exact dense check (independent of the distance field the sampler used) keeps 2 cm clearance
    assert bool((planner.checker.clearance(ends[1:].double()) > 0.02).all())
    hand = robot.frame_names.index("wam/hand")
    with torch.no_grad():
        frames = robot.link_frames(ends[1:].double())[:, hand, :3, :]
    palm = frames[:, :, 3] + 0.09 * frames[:, :, 2]
    for name, p in zip(names[1:], palm, strict=True):
        lo, hi = (torch.tensor(v, dtype=torch.float64) for v in lay.regions[name.rsplit(" ", 1)[0]])
        assert bool(((p >= lo) & (p <= hi)).all()), name
