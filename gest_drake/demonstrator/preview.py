"""A contact sheet of a dataset: one row per gesture, a few frames of its first take with the true hand
path drawn, so that a user sees at a glance what was rendered. It draws the takes it is handed
(gest_drake.demonstrator.dataset chooses and loads them)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from gest_drake.core.camera import image_to_pixel
from gest_drake.store import atomic_path

PREVIEW = "preview.png"
_SCALE = 2
_PATH_RGB = (255, 220, 0)
_NOW_RGB = (255, 40, 40)


def _row(frames: np.ndarray, truth: dict, label: str, columns: int) -> np.ndarray:
    T, H, W = frames.shape[:3]
    path_u, path_v = image_to_pixel(truth["hand_px"], W, H)
    points = np.stack([path_u, path_v], axis=1)
    points = points[np.all(np.isfinite(points), axis=1)]
    tiles = []
    for k in np.linspace(0, T - 1, columns).round().astype(int):
        tile = cv2.resize(frames[k], (W * _SCALE, H * _SCALE), interpolation=cv2.INTER_NEAREST)
        scaled = ((points + 0.5) * _SCALE).round().astype(np.int32)
        cv2.polylines(tile, [scaled.reshape(-1, 1, 2)], False, _PATH_RGB, 1, cv2.LINE_AA)
        u, v = image_to_pixel(truth["hand_px"][k], W, H)
        if np.isfinite(u) and np.isfinite(v):
            cv2.circle(tile, (int(round((u + 0.5) * _SCALE)), int(round((v + 0.5) * _SCALE))), 3, _NOW_RGB, -1)
        tiles.append(tile)
    row = np.concatenate(tiles, axis=1)
    cv2.putText(row, label, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(row, label, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return row


def write_preview(dataset_dir: os.PathLike | str, takes: Iterable[tuple[str, np.ndarray, dict]],
                  columns: int = 4) -> Path:
    """Writes ``preview.png`` into the dataset folder and returns its path: one row per take of ``takes``
    (label, frames T x H x W x 3 RGB, truth arrays), ``columns`` of its frames with the true hand path
    (yellow) and position (red)."""
    dataset_dir = Path(dataset_dir)
    rows = [_row(frames, truth, label, columns) for label, frames, truth in takes]
    if not rows:
        raise ValueError(f"{dataset_dir} has no complete take to preview")
    width = max(row.shape[1] for row in rows)
    sheet = np.concatenate([np.pad(row, ((0, 2), (0, width - row.shape[1]), (0, 0))) for row in rows], axis=0)
    target = dataset_dir / PREVIEW
    with atomic_path(target) as temporary:
        if not cv2.imwrite(str(temporary), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR)):
            raise OSError(f"could not write {target}")
    return target
