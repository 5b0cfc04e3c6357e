"""The realistic demonstrator's face (models/meshes/face.png on the face ellipsoid, ``dataset --realism``):
OpenCV's frontal-face cascade, as the hand tracker calls it (gest_drake.core.face.FaceDetector.detect on
the whole frame), finds it where a real person's face of that size is found, and its box lies on the
head's projected position (the scene's ground truth). On this test's takes (seed 41, 4 takes x 3 frames)
the textured face is found on 12 of 12 frames at 320x240 and 1.8 m and on 9 of 12 at 640x480 and 3.5 m;
the face before it (eyes, brows and mouth as small dark solids) on 5 of 12 and 2 of 12: the floors (75%, 60%)
fail that render."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gest_drake.core.face import FaceDetector
from gest_drake.demonstrator.take import sample_take, take_seed


def _framed(k: int, width: int, height: int, distance: float):
    """Realistic take k (seed 41) filmed from ``distance`` with the camera aimed at the person's chest, so the
    head is in the frame; the rest of the take (light, room, webcam look, person) as sampled."""
    gesture = 1 + k % 4
    spec = sample_take("face", gesture, "train", take_seed(41, gesture, k), width=width, height=height, realism=True)
    b = spec.body_scale
    # the yaw as the person's facing (+-12 degrees): the sampled one turns the camera to the take's own framing
    return replace(spec, camera_distance=distance, look_at=(-0.15 * b, 0.0, 1.35 * b),
                   camera_pitch=float(np.clip(spec.camera_pitch, -0.2, 0.2)),
                   camera_yaw=float(np.clip(spec.camera_yaw, -0.21, 0.21)))


def _face_found(width: int, height: int, distance: float, takes: int, frames: int):
    """(frames searched, frames with the face found on the head, the projected face widths, box / face width
    ratios) over ``takes`` takes, ``frames`` frames each."""
    from gest_drake.demonstrator.face_truth import rendered_face

    detector = FaceDetector()
    searched, on_head, face_widths, ratios = 0, 0, [], []
    for k in range(takes):
        face = rendered_face(_framed(k, width, height, distance), frames, detector)
        face_widths.append(face.width)
        assert face.in_view, "the framing keeps the head in view"
        searched += len(face.boxes)
        for box in face.found:
            # Every box the cascade returns is the head: its centre within the face ellipse's half-axes.
            assert face.on_head(box), (box, face)
            on_head += 1
            ratios.append(box.width / face.width)
    return searched, on_head, np.array(face_widths), np.array(ratios)


@pytest.mark.parametrize("width, height, distance, floor", [(320, 240, 1.8, 0.75), (640, 480, 3.5, 0.6)])
def test_the_cascade_finds_the_rendered_face(width, height, distance, floor):
    searched, on_head, face_widths, ratios = _face_found(width, height, distance, takes=4, frames=3)
    assert face_widths.min() >= 20.0  # the sizes the test is about: >= 20 px across
    assert on_head >= floor * searched, f"face found on {on_head} of {searched} frames"
    # The box is the face's: a little wider than the ellipsoid (the cascade's box reaches from cheek to cheek
    # and from the brows to the chin; on the real clips it is 17-24 px for a face ~ 15-20 px wide).
    assert 1.0 < np.median(ratios) < 1.6


def test_default_takes_have_no_textured_face():
    from gest_drake.demonstrator.scene import take_body_sdf

    default = sample_take("d", 1, "train", take_seed(41, 1, 0))
    assert "face.png" not in take_body_sdf(default) and "face.obj" not in take_body_sdf(default)
    realistic = sample_take("d", 1, "train", take_seed(41, 1, 0), realism=True)
    assert "face.png" in take_body_sdf(realistic)
