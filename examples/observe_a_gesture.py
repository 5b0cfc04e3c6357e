"""Render one take of the simulated demonstrator and run the perception diagram on it.

    python examples/observe_a_gesture.py [GESTURE]   # 1 greeting, 2 fanning, 3 rotating, 4 closer/away

Prints, per gesture, how often the hand was found, how far the tracked centroid is from the truth, and
which MST pattern angle dominated the motion history (expansion 0, clockwise 90, contraction 180,
counterclockwise 270 degrees).
"""

import sys

import numpy as np

from gest_drake.core.gestures import GESTURES
from gest_drake.demonstrator import render_take, sample_take
from gest_drake.demonstrator.take import take_seed
from gest_drake.diagrams import build_perception_diagram, run_perception
from gest_drake.sources import FrameArray


def main(gesture: int) -> None:
    take = render_take(sample_take("example", gesture, "validation", take_seed(0, gesture, 0)))
    perception = build_perception_diagram(FrameArray(take.frames, take.spec.fps))
    observed = run_perception(perception, progress=True)
    found = observed["found"]
    error = np.linalg.norm(observed["centroid"] - take.truth["hand_px"], axis=1)[found]
    angle = 30 * int(observed["histogram"].mean(axis=0).reshape(3, 12).sum(axis=0).argmax())
    print(f"gesture {gesture} ({GESTURES.name(gesture)}): {len(found)} frames, hand found on {found.mean():.0%}, "
          f"median centroid error {np.median(error):.2f} px, dominant MST pattern angle {angle} deg")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
