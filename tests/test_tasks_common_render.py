"""The cost-map colouring the tasks share (``tasks/common/render.py``): log-scaled inferno between percentiles."""

import cv2
import numpy as np

from learch_torch.tasks.common.render import cost_colours, costmap_image, log_range


def inferno(level: int) -> np.ndarray:
    """RGB of one level (0..255) of OpenCV's inferno colour map: the oracle."""
    bgr = cv2.applyColorMap(np.array([[level]], np.uint8), cv2.COLORMAP_INFERNO)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)[0, 0]


def test_log_range_is_the_1st_and_99th_percentile_of_the_finite_entries():
    logc = np.array([np.nan, -np.inf, *np.linspace(0.0, 99.0, 100), np.inf])
    lo, hi = log_range(logc)
    np.testing.assert_allclose([lo, hi], [0.99, 98.01], rtol=1e-12)
    assert log_range(np.full(3, np.nan)) == (0.0, 1.0)


def test_cheap_cells_are_dark_dear_cells_bright_and_unknown_cells_cheap():
    costs = np.array([[1.0, 10.0], [100.0, np.nan]])
    img = costmap_image(costs)
    assert img.shape == (2, 2, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(img[0, 0], inferno(0))  # the cheapest cell, below the 1st percentile
    np.testing.assert_array_equal(img[1, 0], inferno(255))  # the dearest, above the 99th
    np.testing.assert_array_equal(img[1, 1], inferno(0))  # NaN (a blocked cell) takes the cheap end
    assert img[0, 1].sum() > img[0, 0].sum()


def test_cost_colours_clip_to_the_scale_and_keep_the_shape():
    out = cost_colours(np.array([[-5.0, 0.5, 7.0]]), 0.0, 1.0)
    assert out.shape == (1, 3, 3)
    np.testing.assert_array_equal(out[0, 0], inferno(0))
    np.testing.assert_array_equal(out[0, 2], inferno(255))
    np.testing.assert_array_equal(out[0, 1], inferno(127))
