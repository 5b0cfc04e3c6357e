"""Live imitation from a camera (``gest-drake imitate --camera N``).

The imitation diagram (gest_drake.diagrams.build_imitation_diagram, visuo-motor mode: the arm follows
the GRNN frame by frame) runs on a gest_drake.sources.LiveCamera: once per frame period it takes the
camera's newest frame, so when perception is slower than the camera frames are dropped rather than
queued, and the arm stays as close to the person as the machine allows. After every frame the
classifier's verdict on the stream so far is read; each change is reported (``on_change``). The stream
ends when the camera stops delivering, after ``max_frames`` frames, or on Ctrl-C (SIGINT), which asks
the camera to stop: the frame in progress finishes and a summary is returned. A second Ctrl-C
interrupts at once (KeyboardInterrupt).

Lag is measured per frame: from the moment the camera delivered the frame to the moment every output
of the diagram reflects it.
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass
class LiveSummary:
    """What a live imitation did.

    Attributes:
        frames: frames imitated; delivered: frames the camera delivered; dropped: delivered - frames
            (superseded before the diagram could take them).
        seconds: wall time; lag_s: per imitated frame, delivery to the outputs (seconds).
        camera_frames: per imitated frame, its number among the frames the camera delivered (gaps:
            dropped frames).
        verdicts: every change of the verdict: dicts of frame (imitated frame index), time_s (since the
            start), gesture (0 = unidentified), name, som_node.
        gesture, gesture_name: the last verdict; stopped_by: "end of stream", "frame limit" or "interrupt".
    """

    frames: int
    delivered: int
    dropped: int
    seconds: float
    lag_s: np.ndarray
    camera_frames: np.ndarray
    verdicts: list = field(default_factory=list)
    gesture: int = 0
    gesture_name: str = "unidentified"
    stopped_by: str = "end of stream"

    def to_json(self) -> dict:
        lag = self.lag_s
        return dict(frames=self.frames, delivered=self.delivered, dropped=self.dropped, seconds=self.seconds,
                    lag_median_s=float(np.median(lag)) if lag.size else None,
                    lag_max_s=float(lag.max()) if lag.size else None, verdicts=self.verdicts,
                    gesture=self.gesture or None, gesture_name=self.gesture_name, stopped_by=self.stopped_by)

    def text(self) -> str:
        lag = (f", lag median {1000 * np.median(self.lag_s):.0f} ms (max {1000 * self.lag_s.max():.0f} ms)"
               if self.lag_s.size else "")
        return (f"{self.frames} frames imitated of {self.delivered} delivered ({self.dropped} dropped) in "
                f"{self.seconds:.1f} s{lag}; last verdict: {self.gesture_name}; stopped by {self.stopped_by}")


def imitate_live(camera, model, meshcat=None, perception=None, on_change: Callable[[dict], None] | None = None,
                 max_frames: int | None = None, handle_interrupt: bool = True) -> LiveSummary:
    """Imitates a live camera (gest_drake.sources.LiveCamera) with a trained model until the stream ends.

    Args:
        camera: a LiveCamera (any source whose system takes the newest frame; see the module doc).
        model: a gest_drake.model.GestureModel.
        meshcat: a pydrake Meshcat to draw the arm in live, or None.
        perception: gest_drake.core.perception.PerceptionConfig (default: the model's).
        on_change: called with each change of the verdict (a dict, see :class:`LiveSummary`).
        max_frames: stop after this many imitated frames (None: no limit).
        handle_interrupt: on the main thread, make the first Ctrl-C end the stream cleanly.

    Returns:
        A :class:`LiveSummary`.
    """
    from pydrake.systems.analysis import Simulator

    from gest_drake.core.opencv_threads import one_thread
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.diagrams import build_imitation_diagram
    from gest_drake.core.gestures import GESTURES
    from gest_drake.core.presets import VISUOMOTOR
    from gest_drake.systems.timing import frame_read_time

    perception = perception or PerceptionConfig.of_model(model)
    built = build_imitation_diagram(camera, model, meshcat, VISUOMOTOR, perception=perception)
    diagram = built.diagram
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(0)  # the camera paces the loop: the source waits for new frames
    context = simulator.get_mutable_context()
    gesture_port = diagram.GetOutputPort("gesture")
    source = built.source_port.get_system()
    delivered_port = source.GetOutputPort("capture_time")
    number_port = source.GetOutputPort("frame_index")
    source_context = source.GetMyContextFromRoot(context)
    interrupted = threading.Event()
    previous_handler = None
    if handle_interrupt and threading.current_thread() is threading.main_thread():
        def stop(signum, frame):
            interrupted.set()
            camera.stop()
            signal.signal(signal.SIGINT, previous_handler)  # a second Ctrl-C interrupts at once

        previous_handler = signal.signal(signal.SIGINT, stop)
    started = time.monotonic()
    lags, numbers, verdicts, last = [], [], [], None
    stopped_by = "end of stream"
    frames = 0
    try:
        # the perception cores run OpenCV on one thread: set it once for the loop, not per call (switching
        # the pool costs 0.03-3 ms each time on a loaded machine, several times per frame)
        with one_thread():
            while max_frames is None or frames < max_frames:
                status = simulator.AdvanceTo(frame_read_time(frames, built.fps))
                if status.reason() == status.ReturnReason.kReachedTerminationCondition or interrupted.is_set():
                    break
                lags.append(time.monotonic() - delivered_port.Eval(source_context)[0])
                numbers.append(int(number_port.Eval(source_context)[0]))
                gesture, node, _ = (float(v) for v in gesture_port.Eval(context))
                if last is None or int(gesture) != last:
                    last = int(gesture)
                    change = dict(frame=frames, time_s=round(time.monotonic() - started, 3), gesture=last,
                                  name=GESTURES.name(last), som_node=int(node))
                    verdicts.append(change)
                    if on_change is not None:
                        on_change(change)
                frames += 1
            else:
                stopped_by = "frame limit"
        if interrupted.is_set():
            stopped_by = "interrupt"
    finally:
        if previous_handler is not None and signal.getsignal(signal.SIGINT) is not previous_handler:
            signal.signal(signal.SIGINT, previous_handler)
        camera.stop()
    delivered = camera.frames.delivered
    return LiveSummary(frames=frames, delivered=delivered, dropped=delivered - frames,
                       seconds=time.monotonic() - started, lag_s=np.array(lags), camera_frames=np.array(numbers, int),
                       verdicts=verdicts,
                       gesture=last or 0, gesture_name=GESTURES.name(last or 0),
                       stopped_by=stopped_by)
