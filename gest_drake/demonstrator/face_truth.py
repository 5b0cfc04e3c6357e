"""Where the demonstrator's face is on a rendered take, and what OpenCV's frontal-face cascade finds there
(the realistic takes' textured face, models/meshes/face.png): the scene's ground truth beside the boxes that
gest_drake.core.face.FaceDetector.detect returns on the whole frame, as the hand tracker's first search
does. Used by tests/test_face_render.py and examples/face_found.py."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gest_drake.core.camera import image_to_pixel
from gest_drake.core.face import FaceBox, FaceDetector

# The face ellipsoid's half-axes across and up (models/demonstrator.sdf, skin_face), metres at body scale 1;
# a realistic take's head is gest_drake.demonstrator.webcam.HEAD_SCALE times bigger.
FACE_HALF_WIDTH_M, FACE_HALF_HEIGHT_M = 0.075, 0.11


@dataclass(frozen=True)
class RenderedFace:
    """The face of one take: its projection (pixel column ``u``, row ``v`` of the face's centre on the first
    frame; ``width``, ``height``: the ellipsoid's projected size, px) and the cascade's box on each frame
    searched (None where it found none; no frame is searched when the head is out of view)."""

    u: float
    v: float
    width: float
    height: float
    in_view: bool
    boxes: tuple[FaceBox | None, ...]

    def on_head(self, box: FaceBox) -> bool:
        """True when ``box``'s centre lies within the face ellipse's half-axes of the face's centre."""
        column, row = box.centre
        return bool(abs(column - self.u) < 0.5 * self.width and abs(row - self.v) < 0.5 * self.height)

    @property
    def found(self) -> list[FaceBox]:
        """The boxes found (frames where the cascade found none left out)."""
        return [box for box in self.boxes if box is not None]


def rendered_face(spec, frames: int, detector: FaceDetector | None = None) -> RenderedFace:
    """Renders ``frames`` frames of take ``spec`` (a gest_drake.demonstrator.take.TakeSpec), evenly from
    0.1 s to its end, and runs ``detector`` (default: FaceDetector()) on each whole frame."""
    from gest_drake.demonstrator.scene import build_demonstrator_diagram, kinematic_truth

    detector = detector or FaceDetector()
    built = build_demonstrator_diagram(spec)
    width, height = spec.width, spec.height
    u, v = image_to_pixel(kinematic_truth(spec, built)["face_px"][0], width, height)
    plant_context = built.plant.CreateDefaultContext()
    centre = built.X_WC.inverse().multiply(
        built.plant.GetFrameByName("face_center").CalcPoseInWorld(plant_context).translation())
    fx = built.K[0, 0] / centre[2]
    from gest_drake.demonstrator.webcam import HEAD_SCALE

    scale = spec.body_scale * (HEAD_SCALE if spec.realism is not None else 1.0)
    face_w, face_h = 2 * FACE_HALF_WIDTH_M * scale * fx, 2 * FACE_HALF_HEIGHT_M * scale * fx
    in_view = bool(0 <= u < width and 0 <= v < height)
    boxes = []
    if in_view:
        context = built.diagram.CreateDefaultContext()
        for t in np.linspace(0.1, spec.times[-1], frames):
            context.SetTime(float(t))
            frame = np.ascontiguousarray(built.diagram.GetOutputPort("color_image").Eval(context).data[:, :, :3])
            boxes.append(detector.detect(frame))
    return RenderedFace(float(u), float(v), float(face_w), float(face_h), in_view, tuple(boxes))
