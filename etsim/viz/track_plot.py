"""Tracks over the reference frame: ground truth and each method's predictions, one colour each."""

from __future__ import annotations

import cv2
import numpy as np

from etsim.render.frame import display_gray

#: BGR colours: ground truth first, then the methods in turn.
GT_COLOUR = (60, 200, 60)
COLOURS = [(40, 40, 230), (230, 120, 30), (200, 60, 200), (30, 200, 230), (160, 160, 160), (90, 60, 160)]


def track_plot(
    ref_gray: np.ndarray, gt_xy: np.ndarray, predictions: dict[str, np.ndarray], scale: int = 3
) -> np.ndarray:
    """BGR image: the reference frame (display-encoded), GT tracks (green) and each method's, with a key."""
    H, W = ref_gray.shape
    img = display_gray(ref_gray)
    img = cv2.cvtColor(
        cv2.resize(img, (W * scale, H * scale), interpolation=cv2.INTER_NEAREST), cv2.COLOR_GRAY2BGR
    )
    tracks = [("ground truth", gt_xy, GT_COLOUR)] + [
        (name, xy, COLOURS[i % len(COLOURS)]) for i, (name, xy) in enumerate(predictions.items())
    ]
    for _, xy, colour in tracks:
        for n in range(xy.shape[1]):
            pts = np.round((xy[:, n] + 0.5) * scale - 0.5).astype(np.int32)
            cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, colour, 1, cv2.LINE_AA)
            cv2.circle(img, tuple(int(v) for v in pts[-1]), 2, colour, -1, cv2.LINE_AA)
    for i, (name, _, colour) in enumerate(tracks):
        y = 16 + 16 * i
        cv2.line(img, (6, y - 4), (22, y - 4), colour, 2)
        cv2.putText(img, name, (28, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(img, name, (28, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    return img
