"""The growing circle finds the paper's grasp points, and its fast equivalent finds the same."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from trocar.perception.grasp_points import (
    fast_grasp_points,
    growing_circle,
    merge_manhattan,
    points_distance,
)


def instrument_like_mask(rng: np.random.Generator) -> tuple[np.ndarray, tuple[float, float]]:
    """A rotated box (a handle) with a thick line (a shaft) from its centre, and its centroid."""
    image = np.zeros((220, 320), np.uint8)
    cx, cy = rng.uniform(90, 230), rng.uniform(70, 150)
    angle = rng.uniform(0.0, 180.0)
    size = (rng.uniform(18, 70), rng.uniform(25, 90))
    box = cv2.boxPoints(((cx, cy), size, angle)).astype(np.int32)
    cv2.fillPoly(image, [box], 1)
    a, length = np.deg2rad(angle + rng.uniform(-10, 10)), rng.uniform(30, 160)
    tip = (int(cx + length * np.cos(a)), int(cy + length * np.sin(a)))
    cv2.line(image, (int(cx), int(cy)), tip, 1, int(rng.integers(2, 13)))
    m = cv2.moments(image, binaryImage=True)
    return image.astype(bool), (m["m10"] / m["m00"], m["m01"] / m["m00"])


def test_growing_circle_and_its_fast_equivalent_agree_within_a_pixel_on_300_masks() -> None:
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(300):
        mask, centre = instrument_like_mask(rng)
        slow = growing_circle(mask, centre, step=1.0)
        fast = fast_grasp_points(mask, centre)
        assert slow.success
        assert fast.success
        assert len(slow.points) >= 3
        assert len(fast.points) == len(slow.points)
        assert abs(fast.radius - slow.radius) <= 1.0
        gap = max(
            points_distance(slow.points, fast.points).max(),
            points_distance(fast.points, slow.points).max(),
        )
        worst = max(worst, float(gap))
    assert worst <= 1.0


def test_a_square_is_met_at_its_four_edge_midpoints_at_half_its_side() -> None:
    mask = np.zeros((101, 101), bool)
    mask[30:71, 30:71] = True  # 41 px square, contour pixels at distance 20 from the centre
    result = growing_circle(mask, (50, 50))
    assert result.success
    assert result.radius == pytest.approx(20.0)
    midpoints = np.array([[50, 30], [30, 50], [70, 50], [50, 70]])
    # Each edge midpoint is met; the ring of half a pixel reaches 4.5 px along each edge, where
    # the 3 px Manhattan merge keeps a point every 4 px.
    assert points_distance(midpoints, result.points).max() <= 1.0
    assert points_distance(result.points, midpoints).max() <= np.sqrt(20.5**2 - 20**2)
    assert len(result.points) == 12


def test_points_closer_than_the_manhattan_threshold_merge_into_the_first() -> None:
    points = np.array([[10, 10], [12, 11], [20, 10], [10, 14]], dtype=np.int64)
    kept = merge_manhattan(points, 3)
    assert kept.tolist() == [[10, 10], [20, 10], [10, 14]]


def test_a_circle_that_leaves_the_image_without_three_points_fails() -> None:
    mask = np.zeros((40, 40), bool)
    mask[:, :3] = True  # a strip along the left border: its contour is one line
    result = fast_grasp_points(mask, (20, 20), min_points=50)
    assert not result.success
    assert len(result.points) == 0
