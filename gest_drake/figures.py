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


def neuron_figure(responses: np.ndarray, fields, out_path: os.PathLike | str, frame_rgb: np.ndarray | None = None,
                  hand_mask: np.ndarray | None = None, population: str = "mst", title: str = "",
                  speeds: tuple = ()) -> None:
    """Seed 000's Figure 1 for one frame: 3 rings of speeds x 12 angles of neuron response maps.

    The inner ring is the slowest speed, the outer the fastest; around each ring the map of the channel
    tuned to angle 30 p degrees sits at 30 p degrees counterclockwise from the right (as in the paper:
    "the three squares in the right side of the horizontal correspond to a 0 degree angle"). Every map
    uses one colour scale, 0 (black) to the largest response of the frame, so the brightest maps are the
    channels that fire. The frame itself, with the hand outline, sits in the centre.

    Args:
        responses: (n_speeds, 12, N) responses of ``population`` for one frame (e.g. the ``mst`` port).
        fields: the ``gest_drake.core.neurons.ReceptiveFields`` the responses come from.
        out_path: PNG file to write (atomically).
        frame_rgb, hand_mask: optional H x W x 3 uint8 frame and H x W bool mask for the centre.
        population: "mst" or "v1_mt" (only the caption depends on it).
        title: a line above the figure (e.g. the video and frame).
        speeds: the speeds of the rings (px/frame) for the legend.
    """
    from gest_drake.core.neurons import response_maps

    responses = np.asarray(responses, dtype=float)
    if population not in POPULATIONS:
        raise InvalidArgument("population", f"must be one of {', '.join(POPULATIONS)}, not {population!r}")
    if responses.ndim != 3 or responses.shape[2] != fields.count or not np.all(np.isfinite(responses)):
        raise InvalidArgument("responses", f"must be finite with shape (speeds, angles, {fields.count}), "
                                           f"not {responses.shape}")
    n_speeds, n_angles, _ = responses.shape
    height, width = fields.height, fields.width
    plt = _pyplot()
    figure = plt.figure(figsize=(9.0, 9.6), dpi=100)
    figure.patch.set_facecolor("white")
    scale = max(float(responses.max()), 1e-12)
    tile = 0.085                      # tile width as a fraction of the figure
    aspect = height / width
    for k in range(n_speeds):
        ring = 0.17 + 0.105 * k       # ring radius, fraction of the figure
        for p in range(n_angles):
            angle = np.deg2rad(360.0 * p / n_angles)
            cx, cy = 0.5 + ring * np.cos(angle), 0.47 + ring * np.sin(angle) * (9.0 / 9.6)
            axes = figure.add_axes([cx - tile / 2, cy - tile * aspect / 2, tile, tile * aspect])
            axes.imshow(response_maps(responses[k, p], fields, height, width), cmap="gray", vmin=0.0,
                        vmax=scale, interpolation="nearest")
            axes.set_xticks([])
            axes.set_yticks([])
            for spine in axes.spines.values():
                spine.set_color("0.6")
            if k == n_speeds - 1:
                axes.set_title(f"{int(round(360.0 * p / n_angles))}°", fontsize=7, pad=1)
    centre = figure.add_axes([0.5 - 0.11, 0.47 - 0.11 * aspect * 9.0 / 9.6, 0.22, 0.22 * aspect * 9.0 / 9.6])
    if frame_rgb is not None:
        centre.imshow(frame_rgb, interpolation="nearest")
        if hand_mask is not None and hand_mask.any():
            centre.contour(hand_mask.astype(float), levels=[0.5], colors=["yellow"], linewidths=0.8)
    centre.set_xticks([])
    centre.set_yticks([])
    legend = "rings, inside out: " + ", ".join(f"{s:g} px/frame" for s in speeds) if len(speeds) else \
        "rings, inside out: slow to fast"
    figure.text(0.5, 0.975, title or "Neuron responses", ha="center", va="top", fontsize=11)
    figure.text(0.5, 0.945, _POPULATION_TITLES[population], ha="center", va="top", fontsize=8)
    figure.text(0.5, 0.03, f"{legend}; one grey scale for all maps, white = {scale:.3g}", ha="center",
                fontsize=8)
    with atomic_path(out_path) as temporary:
        figure.savefig(temporary, format="png")
    plt.close(figure)
