"""Plots (matplotlib, Agg backend: no screen needed). Every figure is written atomically as PNG."""

from __future__ import annotations

import os

import numpy as np

from gest_drake.errors import InvalidArgument
from gest_drake.store import atomic_path

POPULATIONS = ("mst", "v1_mt")
_POPULATION_TITLES = {
    "mst": "MST pattern neurons (angle: 0 expansion, 90 clockwise, 180 contraction, 270 counterclockwise)",
    "v1_mt": "V1/MT direction neurons (angle: direction of motion, counterclockwise from +x)",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def hand_region(hand_mask: np.ndarray | None, maps: np.ndarray, grow: float = 2.0,
                min_size: tuple[int, int] = (24, 32)) -> tuple[slice, slice]:
    """The part of the frame a neuron figure shows: the hand's bounding box (``hand_mask``, H x W bool)
    grown ``grow`` times about its centre (at least ``min_size`` rows x columns), else the box of every
    pixel where some map (``maps``, ... x H x W) exceeds 1% of the largest, else the whole frame."""
    height, width = maps.shape[-2:]
    support = None
    if hand_mask is not None and np.asarray(hand_mask).any():
        support = np.asarray(hand_mask, bool)
    else:
        peak = float(maps.max()) if maps.size else 0.0
        if peak > 0:
            support = (maps.reshape(-1, height, width) > 0.01 * peak).any(axis=0)
    if support is None or not support.any():
        return slice(0, height), slice(0, width)
    rows, cols = np.flatnonzero(support.any(axis=1)), np.flatnonzero(support.any(axis=0))
    bounds = []
    for (low, high), size, least in (((rows[0], rows[-1] + 1), height, min_size[0]),
                                     ((cols[0], cols[-1] + 1), width, min_size[1])):
        half = max(grow * (high - low), least) / 2
        centre = (low + high) / 2
        start = int(np.clip(np.floor(centre - half), 0, size))
        stop = int(np.clip(np.ceil(centre + half), start + 1, size))
        bounds.append(slice(start, stop))
    return bounds[0], bounds[1]


def neuron_figure(responses: np.ndarray, fields, out_path: os.PathLike | str, frame_rgb: np.ndarray | None = None,
                  hand_mask: np.ndarray | None = None, population: str = "mst", title: str = "",
                  speeds: tuple = ()) -> None:
    """Seed 000's Figure 1 for one frame: 3 rings of speeds x 12 angles of neuron response maps.

    The inner ring is the slowest speed, the outer the fastest; around each ring the map of the channel
    tuned to angle 30 p degrees sits at 30 p degrees counterclockwise from the right (as in the paper:
    "the three squares in the right side of the horizontal correspond to a 0 degree angle"). Each map
    shows the hand's region only (:func:`hand_region`, outlined on the frame in the centre), in one
    perceptual colour scale shared by all maps (white: silent; darkest: the 99th percentile of the
    responses shown, a robust maximum), so the darkest maps are the channels that fire.

    Args:
        responses: (n_speeds, 12, N) responses of ``population`` for one frame (e.g. the ``mst`` port).
        fields: the ``gest_drake.core.neurons.ReceptiveFields`` the responses come from.
        out_path: PNG file to write (atomically).
        frame_rgb, hand_mask: optional H x W x 3 uint8 frame and H x W bool mask for the centre.
        population: "mst" or "v1_mt" (only the caption depends on it).
        title: a line above the figure (e.g. the video and frame).
        speeds: the speeds of the rings (px/frame) for the labels.
    """
    from matplotlib.patches import Rectangle

    from gest_drake.core.neurons import response_maps

    responses = np.asarray(responses, dtype=float)
    if population not in POPULATIONS:
        raise InvalidArgument("population", f"must be one of {', '.join(POPULATIONS)}, not {population!r}")
    if responses.ndim != 3 or responses.shape[2] != fields.count or not np.all(np.isfinite(responses)):
        raise InvalidArgument("responses", f"must be finite with shape (speeds, angles, {fields.count}), "
                                           f"not {responses.shape}")
    n_speeds, n_angles, _ = responses.shape
    height, width = fields.height, fields.width
    maps = np.stack([[response_maps(responses[k, p], fields, height, width) for p in range(n_angles)]
                     for k in range(n_speeds)])
    rows, cols = hand_region(hand_mask, maps)
    shown = maps[:, :, rows, cols]
    positive = shown[shown > 0]
    scale = float(np.percentile(positive, 99)) if positive.size else 1.0
    plt = _pyplot()
    figure = plt.figure(figsize=(9.0, 9.9), dpi=100)
    figure.patch.set_facecolor("white")
    aspect = (rows.stop - rows.start) / (cols.stop - cols.start)
    tile = 0.085 * min(1.0, 0.75 / aspect)  # tile width, fraction of the figure: the rings keep clear
    tile_height = tile * aspect * 9.0 / 9.9
    colormap = "magma_r"              # perceptual, white for silence so the layout reads on the page
    image = None
    for k in range(n_speeds):
        ring = 0.17 + 0.105 * k       # ring radius, fraction of the figure width
        for p in range(n_angles):
            angle = np.deg2rad(360.0 * p / n_angles)
            cx, cy = 0.5 + ring * np.cos(angle), 0.47 + ring * np.sin(angle) * (9.0 / 9.9)
            axes = figure.add_axes([cx - tile / 2, cy - tile_height / 2, tile, tile_height])
            image = axes.imshow(shown[k, p], cmap=colormap, vmin=0.0, vmax=scale, interpolation="nearest",
                                aspect="auto")
            axes.set_xticks([])
            axes.set_yticks([])
            for spine in axes.spines.values():
                spine.set_color("0.55")
            if k == n_speeds - 1:
                axes.set_title(f"{int(round(360.0 * p / n_angles))}°", fontsize=8, pad=1)
            if p == 0 and len(speeds) == n_speeds:
                axes.set_xlabel(f"{speeds[k]:g} px/frame", fontsize=7, labelpad=1)
    size = 0.22
    centre = figure.add_axes([0.5 - size / 2, 0.47 - size * (height / width) * (9.0 / 9.9) / 2, size,
                              size * (height / width) * (9.0 / 9.9)])
    if frame_rgb is not None:
        centre.imshow(frame_rgb, interpolation="nearest")
        if hand_mask is not None and np.asarray(hand_mask).any():
            centre.contour(np.asarray(hand_mask, float), levels=[0.5], colors=["yellow"], linewidths=0.8)
    else:
        centre.imshow(np.ones((height, width, 3)), interpolation="nearest")
    centre.add_patch(Rectangle((cols.start - 0.5, rows.start - 0.5), cols.stop - cols.start, rows.stop - rows.start,
                               fill=False, edgecolor="deepskyblue", linewidth=1.2))
    centre.set_xticks([])
    centre.set_yticks([])
    figure.text(0.5, 0.095, f"centre: the frame (yellow: the hand found); blue box: the region each map shows "
                f"({cols.stop - cols.start} x {rows.stop - rows.start} px)", ha="center", fontsize=7)
    bar_axes = figure.add_axes([0.3, 0.06, 0.4, 0.012])
    bar = figure.colorbar(image, cax=bar_axes, orientation="horizontal")
    bar.ax.tick_params(labelsize=7)
    bar.set_label("response, one scale for all maps (darkest: the 99th percentile of the responses shown, "
                  f"{scale:.3g}; stronger ones saturate)", fontsize=7)
    legend = ("rings, inside out: " + ", ".join(f"{s:g} px/frame" for s in speeds)) if len(speeds) else \
        "rings, inside out: slow to fast"
    figure.text(0.5, 0.978, title or "Neuron responses", ha="center", va="top", fontsize=11)
    figure.text(0.5, 0.95, _POPULATION_TITLES[population], ha="center", va="top", fontsize=8)
    figure.text(0.5, 0.925, f"{legend}; angle: the channel's preferred angle", ha="center", va="top", fontsize=8)
    with atomic_path(out_path) as temporary:
        figure.savefig(temporary, format="png")
    plt.close(figure)
