"""How often OpenCV's frontal-face cascade finds the realistic demonstrator's face (README, "The realistic
demonstrator's face and body units"): for each size and camera distance, 3 realistic takes (seed 11) x 4
frames, FaceDetector.detect on the whole frame (as the hand tracker's first search); a box counts when its
centre lies within the face ellipsoid's projected half-width and half-height (scene ground truth).

    python examples/face_found.py [TAKES]      # one JSON line per size and distance
"""

import json
import sys

import numpy as np

import gest_drake.demonstrator.webcam as webcam
from gest_drake.core.face import FaceDetector
from gest_drake.demonstrator.face_truth import rendered_face
from gest_drake.demonstrator.take import sample_take, take_seed

SIZES = [(160, 120), (320, 180), (320, 240), (640, 480)]
DISTANCES = [1.5, 2.0, 2.5, 3.0, 3.5, 4.0]


def main(takes: int = 3, frames: int = 4) -> None:
    detector = FaceDetector()
    for width, height in SIZES:
        for distance in DISTANCES:
            webcam.DISTANCE_M = (distance, distance)  # every take drawn at this distance (same draws otherwise)
            webcam.MIN_FACE_PX = 1e-9  # ... even where sample_realism would bring the camera nearer (a small face)
            on_head, searched, face_widths = 0, 0, []
            for k in range(takes):
                gesture = 1 + k % 4
                spec = sample_take("t", gesture, "train", take_seed(11, gesture, k), width=width, height=height,
                                   realism=True)
                face = rendered_face(spec, frames, detector)  # no frame searched when the head is out of view
                face_widths.append(face.width)
                searched += len(face.boxes)
                on_head += sum(face.on_head(box) for box in face.found)
            print(json.dumps(dict(size=f"{width}x{height}", distance_m=distance,
                                  face_px=round(float(np.median(face_widths)), 1), searched=searched, on_head=on_head)),
                  flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
