"""Top views of camera trajectories: each agent's true path and its estimate, one panel per episode."""

from __future__ import annotations

import math

import cv2
import numpy as np

from etsim.viz.track_plot import COLOURS

#: Panel side in pixels, and the margin around the drawn paths.
PANEL_PX = 360
MARGIN_PX = 28
_GRID = (235, 235, 235)
_TEXT = (40, 40, 40)


def _grid_step(span_m: float) -> float:
    """A 1-2-5 grid spacing giving about four to ten lines over ``span_m`` metres."""
    raw = span_m / 5
    power = 10 ** math.floor(math.log10(raw))
    return next(m * power for m in (1, 2, 5, 10) if m * power >= raw)


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour: tuple[int, int, int] = _TEXT) -> None:
    """Small anti-aliased text at ``org`` (bottom-left)."""
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)


def trajectory_panel(
    title: str, paths: dict[str, tuple[np.ndarray, np.ndarray]], size: int = PANEL_PX
) -> np.ndarray:
    """BGR panel: world x to the right, y up, equal scale; per agent its true path light, its estimate dark.

    ``paths`` maps an agent to ``(T_wc_gt, T_wc_est)``, each (T, 4, 4); the start is a dot. Grid lines
    every 1-2-5 metres, labelled.
    """
    img = np.full((size, size, 3), 255, np.uint8)
    xy = np.concatenate([p[:, :2, 3] for pair in paths.values() for p in pair]) if paths else np.zeros((1, 2))
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    span = max(float((hi - lo).max()), 1e-3)
    scale = (size - 2 * MARGIN_PX) / span
    centre = (lo + hi) / 2

    def px(p: np.ndarray) -> np.ndarray:
        """World x, y (N, 2) to integer pixel positions (N, 1, 2)."""
        u = size / 2 + (p[:, 0] - centre[0]) * scale
        v = size / 2 - (p[:, 1] - centre[1]) * scale
        return np.round(np.stack([u, v], axis=1)).astype(np.int32).reshape(-1, 1, 2)

    step = _grid_step(span)
    half = size / 2 / scale
    for n in range(math.ceil((centre[0] - half) / step), math.floor((centre[0] + half) / step) + 1):
        u, _ = px(np.array([[n * step, centre[1]]]))[0, 0]
        cv2.line(img, (int(u), 0), (int(u), size - 1), _GRID, 1)
        _text(img, f"{n * step:g}", (int(u) + 2, size - 4), (150, 150, 150))
    for n in range(math.ceil((centre[1] - half) / step), math.floor((centre[1] + half) / step) + 1):
        _, v = px(np.array([[centre[0], n * step]]))[0, 0]
        cv2.line(img, (0, int(v)), (size - 1, int(v)), _GRID, 1)
        if v > 60:  # clear of the title and the key
            _text(img, f"{n * step:g}", (2, int(v) - 2), (150, 150, 150))
    for i, (name, (gt, est)) in enumerate(paths.items()):
        colour = np.array(COLOURS[i % len(COLOURS)])
        light = tuple(int(c) for c in 255 - (255 - colour) * 0.4)
        cv2.polylines(img, [px(gt[:, :2, 3])], False, light, 3, cv2.LINE_AA)
        cv2.polylines(img, [px(est[:, :2, 3])], False, tuple(int(c) for c in colour), 1, cv2.LINE_AA)
        cv2.circle(img, tuple(px(gt[:1, :2, 3])[0, 0]), 3, tuple(int(c) for c in colour), -1, cv2.LINE_AA)
        _text(img, name, (8, 48 + 14 * i), tuple(int(c) for c in colour))
    _text(img, title, (8, 16))
    _text(img, f"x right, y up, grid {step:g} m; light: true, dark: estimate", (8, 30), (110, 110, 110))
    cv2.rectangle(img, (0, 0), (size - 1, size - 1), (200, 200, 200), 1)
    return img


def trajectory_plot(
    panels: list[tuple[str, dict[str, tuple[np.ndarray, np.ndarray]]]], columns: int = 3
) -> np.ndarray:
    """BGR image: :func:`trajectory_panel` of each ``(title, paths)`` on a grid of ``columns``."""
    cells = [trajectory_panel(title, paths) for title, paths in panels] or [
        trajectory_panel("no episodes", {})
    ]
    columns = min(columns, len(cells))
    blank = np.full_like(cells[0], 255)
    cells += [blank] * (-len(cells) % columns)
    rows = [np.concatenate(cells[r : r + columns], axis=1) for r in range(0, len(cells), columns)]
    return np.concatenate(rows, axis=0)
