"""`gest-drake bench perception`'s real-clip rows: their structure and the arithmetic between them (no timed
assertions: the figures themselves depend on the machine)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import real_data_missing, real_data_root


@pytest.mark.skipif(not (real_data_root() / "dynamic-gestures" / "2m_Clear" / "clip_3.avi").is_file(),
                    reason=real_data_missing("dynamic-gestures"))
def test_real_clip_rows_have_the_one_core_cpu_figures_and_their_ratios():
    from gest_drake.bench import bench_perception_real

    rows = {row.what: row for row in bench_perception_real(sizes=((320, 240),), data_dir=real_data_root(), repeats=1)}
    size = "320x240 (real clip 2m_Clear/clip_3.avi upscaled)"
    cpu = rows["320x240 perception, one thread, CPU ms/frame"]
    dis = rows[f"OpenCV DIS flow (medium), one thread, CPU ms/frame {size}"]
    assert cpu.unit == dis.unit == "ms/frame" and 0 < cpu.value < np.inf and 0 < dis.value < np.inf
    assert rows[f"perception / DIS (medium), one thread, CPU {size}"].value == pytest.approx(cpu.value / dis.value)
    assert rows["320x240 perception, one thread: real time at 30 fps"].value == pytest.approx(1000 / 30 / cpu.value)
    wall = rows[f"whole perception diagram (simulation) {size}"].value
    assert rows[f"diagram / DIS (medium) {size}"].value == pytest.approx(
        wall / rows[f"OpenCV DIS flow (medium) {size}"].value)
    assert "load average (1 min) at the end of the real-clip rows" in rows


def test_without_the_clips_each_size_says_skipped(tmp_path):
    from gest_drake.bench import bench_perception_real

    rows = bench_perception_real(sizes=((640, 480), (1280, 720)), data_dir=tmp_path)
    assert len(rows) == 2 and all("skipped" in row.what and np.isnan(row.value) for row in rows)


def test_best_of_takes_the_least_time_of_the_clock_it_is_given():
    from gest_drake.bench import _best_of

    # a scripted clock: the runs take 5, 2 and 7 units; each run calls the function once
    ticks = iter([0.0, 5.0, 10.0, 12.0, 20.0, 27.0])
    calls = []
    assert _best_of(lambda: calls.append(1), 3, clock=lambda: next(ticks)) == 2.0
    assert len(calls) == 3
    # the default clock is the wall clock
    import time

    assert _best_of.__defaults__ == (time.perf_counter,)
