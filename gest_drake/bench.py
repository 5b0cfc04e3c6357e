"""Benchmarks behind ``gest-drake bench``: wall-clock figures measured on this machine, never asserted
in tests. Each suite returns rows of (what, figure, unit) so the CLI can print a table or JSON."""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BenchRow:
    suite: str
    what: str
    value: float
    unit: str

    def to_json(self) -> dict:
        return dict(suite=self.suite, what=self.what, value=self.value, unit=self.unit)


def _best_of(function, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def bench_render(sizes=((160, 120), (320, 240)), frames: int = 60) -> list[BenchRow]:
    """Milliseconds per frame of the demonstrator diagram: the camera image with sensor noise, the label
    image and the hand-only label image, as ``render_take`` evaluates them."""
    import dataclasses

    from gest_drake.demonstrator.scene import build_demonstrator_diagram
    from gest_drake.demonstrator.take import sample_take, take_seed

    rows = []
    for width, height in sizes:
        spec = dataclasses.replace(sample_take("bench", 3, "train", take_seed(0, 3, 0)), width=width, height=height)
        built = build_demonstrator_diagram(spec)
        context = built.diagram.CreateDefaultContext()
        ports = [built.diagram.GetOutputPort(name) for name in ("color_image", "label_image", "hand_only_label_image")]

        def render_all():
            for k in range(frames):
                context.SetTime(k / spec.fps)
                for port in ports:
                    port.Eval(context)

        render_all()  # warm up the renderer
        seconds = _best_of(render_all, 3)
        rows.append(BenchRow("render", f"demonstrator frame {width}x{height} (colour+noise, labels)",
                             1000 * seconds / frames, "ms/frame"))
    return rows


def bench_dataset(per_gesture: int = 35, train_per_gesture: int = 12, jobs: int | None = None) -> list[BenchRow]:
    """Wall time of writing the default dataset (seed 000's 4 x 35 takes) into a temporary folder."""
    from gest_drake.demonstrator.dataset import write_dataset

    jobs = jobs or os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="gest-drake-bench-") as folder:
        start = time.perf_counter()
        summary = write_dataset(os.path.join(folder, "dataset"), per_gesture=per_gesture,
                                train_per_gesture=train_per_gesture, jobs=jobs, progress=True)
        seconds = time.perf_counter() - start
        frames = _count_frames(os.path.join(folder, "dataset"))
    return [
        BenchRow("dataset", f"write {summary.planned} takes ({frames} frames, --jobs {jobs})", seconds, "s"),
        BenchRow("dataset", "throughput", frames / seconds, "frames/s"),
    ]


def _count_frames(dataset_dir: str) -> int:
    from gest_drake.demonstrator.dataset import read_manifest

    return int(sum(take["frames"] for take in read_manifest(dataset_dir)["takes"]))


SUITES = {"render": bench_render, "dataset": bench_dataset}


def format_table(rows: list[BenchRow]) -> str:
    width = max(len(row.what) for row in rows)
    lines = [f"{'suite':<9} {'what':<{width}}  figure"]
    for row in rows:
        lines.append(f"{row.suite:<9} {row.what:<{width}}  {row.value:10.2f} {row.unit}")
    return "\n".join(lines)
