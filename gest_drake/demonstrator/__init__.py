"""The simulated demonstrator: gesture trajectories, a human body model, rendering and datasets.

Public API::

    from gest_drake.demonstrator import TakeSpec, sample_take, render_take, write_dataset, load_take

``render_take`` and ``RenderedTake`` are imported on first use, because rendering needs pydrake and
everything else here (planning, reading datasets) does not.
"""

from __future__ import annotations

from gest_drake.demonstrator.dataset import (DatasetSummary, load_take, plan_dataset, read_manifest,
                                             write_dataset)
from gest_drake.demonstrator.take import TakeSpec, sample_negative_take, sample_take

__all__ = ["TakeSpec", "sample_take", "sample_negative_take", "render_take", "RenderedTake", "plan_dataset", "write_dataset",
           "DatasetSummary", "load_take", "read_manifest"]

_FROM_SCENE = ("render_take", "RenderedTake")


def __getattr__(name: str):
    if name in _FROM_SCENE:
        from gest_drake.demonstrator import scene

        return getattr(scene, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
