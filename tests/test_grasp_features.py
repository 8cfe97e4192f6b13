"""Contact features and the teleoperator expert against per-cell loops (brute force) and closed forms."""

import itertools
import math
import types

import numpy as np
import pytest
import torch

from learch_torch.tasks.grasp import GraspTask
from learch_torch.tasks.grasp.features import contact_features
from learch_torch.tasks.grasp.quality import teleoperator_choice


def random_grasps(cells=7, seed=0):
    g = torch.Generator().manual_seed(seed)
    n = torch.randn(cells, 4, 3, generator=g)
    return types.SimpleNamespace(
        contact=torch.rand(cells, 4, generator=g) > 0.3,
        contact_points=0.05 * torch.randn(cells, 4, 3, generator=g),
        contact_normals=n / n.norm(dim=-1, keepdim=True),
        actuated=torch.rand(cells, 4, generator=g) * torch.tensor([math.pi, 2.44, 2.44, 2.44]),
        tips=torch.zeros(cells, 3, 3),
    )


def test_contact_features_match_a_loop_over_cells_and_pairs():
    gs = random_grasps()
    f = contact_features(gs).numpy()
    assert f.shape == (7, 20)
    c, n, p, q = (
        t.double().numpy() for t in (gs.contact, gs.contact_normals, gs.contact_points, gs.actuated)
    )
    for i in range(7):
        want = list(c[i]) + [q[i, 0] / math.pi] + list(q[i, 1:] / 2.44)
        pairs = list(itertools.combinations(range(4), 2))
        want += [float(n[i, a] @ n[i, b]) if c[i, a] and c[i, b] else 0.0 for a, b in pairs]
        want += [np.linalg.norm(p[i, a] - p[i, b]) / 0.1 if c[i, a] and c[i, b] else 0.0 for a, b in pairs]
        np.testing.assert_allclose(f[i], want, atol=1e-6)


def test_teleoperator_expert_prefers_a_balanced_centred_wrap():
    # cell 0: palm and three fingers with normals cancelling round the centre; cell 1: the same contacts all
    # pushing one way; cell 2: two fingers only
    ring = np.array([[0, 0, -1.0], [1, 0, 0], [-0.5, 0.866, 0], [-0.5, -0.866, 0]])
    pts = 0.05 * ring
    one_way = np.tile([[1.0, 0, 0]], (4, 1))
    gs = types.SimpleNamespace(
        contact=torch.tensor([[1, 1, 1, 1], [1, 1, 1, 1], [0, 1, 1, 0]], dtype=torch.bool),
        contact_points=torch.tensor(np.stack([pts, pts, pts])),
        contact_normals=torch.tensor(np.stack([ring, one_way, ring])),
        actuated=torch.tensor([[0.5, 1.0, 1.0, 1.0]] * 3),
    )
    choice = teleoperator_choice(gs, np.zeros(3), 0.05)
    assert choice.cell == 0
    # closed form of cell 1: 1 + 3 - 2 * |4 x| / 4 - 0.5 * |centroid| / rho - 0.5 * 1 / 2.44
    centroid = np.linalg.norm(pts.mean(0)) / 0.05
    assert choice.score[1] == pytest.approx(4 - 2.0 - 0.5 * centroid - 0.5 / 2.44)
    assert np.isnan(choice.epsilon).all()


def test_bad_expert_kind_and_contact_flag_are_one_line_errors():
    with pytest.raises(ValueError, match="task.expert.kind must be one of"):
        GraspTask(expert={"kind": "human"})
    with pytest.raises(ValueError, match=r"task.expert has keys \['candidates'\] that the teleoperator"):
        GraspTask(expert={"kind": "teleoperator", "candidates": 400})
    with pytest.raises(ValueError, match="task.contact_features must be true or false"):
        GraspTask(contact_features="yes")


def test_contact_features_follow_the_pca_in_the_examples():
    small = {
        "preshapes": {"rolls": 4, "spreads": 3, "standoffs": 2},
        "voxel": 0.006,
        "rays": {"tip_rings": 1, "tip_ring_size": 4, "palm_grid": 2, "palm_cone": 4},
        "pca_dim": 5,
        "expert": {"kind": "teleoperator"},
    }
    gen = {"num_train": 2, "num_val": 0, "num_test": 0, "approaches_per_object": 1, "seed": 3}
    task = GraspTask(data={"generated": gen}, contact_features=True, **small)
    ex = task.examples("train")
    assert ex.dim == 5 + 20
    sim, _ = task.items("train")[0]
    block = ex[0].features.double()
    torch.testing.assert_close(block[:, 5:], contact_features(sim.grasps).double(), atol=1e-6, rtol=0)
    torch.testing.assert_close(block[:, :5], task.projection()(sim.raw.double()), atol=1e-5, rtol=0)
