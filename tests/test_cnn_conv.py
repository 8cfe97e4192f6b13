"""Convolutional cost terms: patches equal the full-map network at their cells (borders included, against a plain
conv2d oracle on a NumPy-padded map), tiles equal the untiled map, the regressor fits a neighbourhood function
that no row-wise regressor can, and fitted terms survive a weights-only checkpoint."""

import io

import numpy as np
import pytest
import torch
import torch.nn.functional as F  # noqa: N812

from learch_torch.core.conv import CNNRegressor, ConvEnsemble, grid_patches, kernel_sizes, pad_grid
from learch_torch.core.cost_function import CostFunction, Standardizer
from learch_torch.core.impulses import ImpulseSet
from learch_torch.core.regressors import MLPEnsembleRegressor, function_from_state, function_state


def random_net(seed=0, **kwargs):
    net = ConvEnsemble(**{"in_dim": 3, "members": 3, "width": 5, "depth": 3, "receptive_field": 7, **kwargs})
    net.reset(torch.Generator().manual_seed(seed))
    return net


def oracle_map(net, image):
    """Each member as plain sequential conv2d layers on the edge-padded map (NumPy padding), then the mean."""
    p = net.receptive_field // 2
    padded = torch.from_numpy(np.pad(image.numpy(), ((0, 0), (p, p), (p, p)), mode="edge"))[None].double()
    act = {"tanh": torch.tanh, "relu": torch.relu, "sigmoid": torch.sigmoid}[net.activation]
    outs = []
    for j in range(net.members):
        x = padded
        for n, (w, b) in enumerate(zip(net.weights, net.biases, strict=True)):
            o = w.shape[0] // net.members
            x = F.conv2d(x, w[j * o : (j + 1) * o].double(), b[j * o : (j + 1) * o].double())
            if n < len(net.weights) - 1:
                x = act(x)
        outs.append(x[0, 0])
    return torch.stack(outs).mean(0)  # (H, W)


def test_kernel_sizes_add_up_to_the_receptive_field():
    for r, depth in [(1, 1), (5, 1), (7, 3), (9, 2), (9, 4), (3, 3)]:
        ks = kernel_sizes(r, depth)
        assert len(ks) == depth and sum(k - 1 for k in ks) + 1 == r and ks[-1] == (1 if depth > 1 else r)


@pytest.mark.parametrize(
    ("r", "depth", "match"),
    [(6, 2, "odd integer"), (0, 1, "odd integer"), (3, 0, "depth must be an integer"), (3, 4, "too small")],
)
def test_bad_architectures_are_refused_in_one_line(r, depth, match):
    with pytest.raises(ValueError, match=match):
        CNNRegressor(receptive_field=r, depth=depth)


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_patch_forward_equals_the_full_map_at_random_cells_and_borders(activation):
    net = random_net(activation=activation)
    gen = torch.Generator().manual_seed(1)
    h, w = 13, 11
    image = torch.rand(3, h, w, generator=gen)
    want = oracle_map(net, image)
    full = net.evaluate_map(image).reshape(h, w)
    assert torch.allclose(full.double(), want, atol=1e-5)
    corners = torch.tensor([0, w - 1, (h - 1) * w, h * w - 1, 5 * w, 2 * w + w - 1])
    cells = torch.cat([corners, torch.randint(0, h * w, (20,), generator=gen)])
    patches = grid_patches(pad_grid(image, 7), w, cells, 7)
    assert patches.shape == (len(cells), 3, 7, 7)
    got = net(patches)
    assert torch.allclose(got.double(), want.reshape(-1)[cells], atol=1e-5)
    per_member = net.members_forward(patches.expand(3, *patches.shape))  # (k, n): every member, same patches
    assert torch.allclose(per_member.mean(0), got, atol=1e-6)


def test_tiled_evaluation_equals_untiled():
    image = torch.rand(3, 45, 38, generator=torch.Generator().manual_seed(2))
    whole = random_net(tile=256).evaluate_map(image)
    for tile in (5, 16):
        tiled = random_net(tile=tile).evaluate_map(image)
        assert torch.allclose(tiled, whole, atol=1e-6, rtol=0)


def test_members_see_their_own_bootstrap_patches():
    net = random_net(seed=3)
    x = torch.rand(3, 10, 3, 7, 7, generator=torch.Generator().manual_seed(4))  # (k, n, C, r, r)
    got = net.members_forward(x)
    for j in range(3):
        single = ConvEnsemble(3, 1, 5, 3, 7, "tanh")
        with torch.no_grad():
            for ws, wb, w, b in zip(single.weights, single.biases, net.weights, net.biases, strict=True):
                o = w.shape[0] // 3
                ws.copy_(w[j * o : (j + 1) * o])
                wb.copy_(b[j * o : (j + 1) * o])
        assert torch.allclose(got[j], single(x[j]), atol=1e-6)


def neighbourhood_impulses(n_cells=1500, seed=0):
    """Impulses on a random 3-band map whose target is sign(mean of band 0 over the 3x3 neighbourhood - 1/2): the
    cell's own bands say little about it."""
    gen = torch.Generator().manual_seed(seed)
    h = w = 64
    image = torch.rand(3, h, w, generator=gen)
    padded = pad_grid(image, 7)
    local = F.avg_pool2d(pad_grid(image, 3)[None, :1], 3, stride=1)[0, 0]
    target = torch.sign(local - 0.5).reshape(-1)
    cells = torch.randperm(h * w, generator=gen)[:n_cells]
    weights = 0.5 + torch.rand(n_cells, generator=gen)
    keep = target[cells] != 0
    cells, weights = cells[keep], weights[keep]
    imp = ImpulseSet(
        grid_patches(padded, w, cells, 7), target[cells], weights, np.zeros(len(cells)), cells.numpy()
    )
    rows = ImpulseSet(image.reshape(3, -1).T[cells], target[cells], weights, imp.example, imp.element)
    return imp, rows


def test_the_cnn_fits_a_neighbourhood_function_a_row_regressor_cannot(one_torch_thread):
    imp, rows = neighbourhood_impulses()
    gen = torch.Generator().manual_seed(0)
    zero_loss = float((imp.weights * imp.targets**2).sum() / imp.weights.sum())  # h = 0: 1
    fn, loss = CNNRegressor(members=2, steps=100, lr=0.03, max_samples=1024).fit(imp, gen)
    pred = fn(imp.features)
    assert np.isclose(
        loss, float((imp.weights * (pred - imp.targets) ** 2).sum() / imp.weights.sum()), atol=1e-5
    )
    _, row_loss = MLPEnsembleRegressor(members=2, hidden=15, steps=100).fit(
        rows, torch.Generator().manual_seed(0)
    )
    assert loss < 0.4 * zero_loss and loss < 0.5 * row_loss, (loss, row_loss, zero_loss)


def test_the_fit_refuses_feature_rows():
    _, rows = neighbourhood_impulses(50)
    with pytest.raises(ValueError, match=r"regressor=cnn fits \(N, C, 7, 7\) impulse patches"):
        CNNRegressor().fit(rows, torch.Generator())


def test_a_fitted_term_round_trips_a_weights_only_checkpoint_and_needs_the_grid_shape():
    net = random_net(seed=5)
    buf = io.BytesIO()
    torch.save(function_state(net), buf)
    buf.seek(0)
    back = function_from_state(torch.load(buf, weights_only=True))
    image = torch.rand(3, 9, 8, generator=torch.Generator().manual_seed(6))
    assert torch.equal(back.evaluate_map(image), net.evaluate_map(image))
    std = Standardizer(3)
    model = CostFunction(std)
    model.append(back, 0.5)
    rows = image.reshape(3, -1).T.contiguous()
    assert torch.allclose(model.score(rows, shape=(9, 8)), 0.5 * net.evaluate_map(image).double())
    assert model.needs_grid
    with pytest.raises(ValueError, match=r"needs the feature block's grid shape \(H, W\)"):
        model.score(rows)
