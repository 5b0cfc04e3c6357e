"""WebcamLookSystem: a webcam's image pipeline (gest_drake.core.webcam) as a Drake system."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from gest_drake.core.noise import frame_rng
from gest_drake.core.webcam import WebcamLook, apply_webcam


class WebcamLookSystem(LeafSystem):
    """Applies a take's webcam look (white balance, exposure, vignetting, lens blur, noise, JPEG) to an
    RGBA8 camera image.

    Input port ``image_in`` (ImageRgba8U): the clean render. Output port ``image_out`` (ImageRgba8U): the
    webcam's frame (alpha 255). The frame shown at time t depends only on ``seed`` and the frame index
    round(t * fps). Motion blur needs renders at other times, so this port shows the instant;
    ``render_take`` averages sub-frames before the same pipeline.
    """

    def __init__(self, seed: int, fps: float, look: WebcamLook):
        super().__init__()
        self._seed, self._fps, self._look = int(seed), float(fps), look
        self._image_in = self.DeclareAbstractInputPort("image_in", AbstractValue.Make(ImageRgba8U()))
        self.DeclareAbstractOutputPort("image_out", lambda: AbstractValue.Make(ImageRgba8U()), self._calc_image)

    def _calc_image(self, context, output) -> None:
        clean = self._image_in.Eval(context)
        index = int(round(context.get_time() * self._fps))
        frame = apply_webcam(clean.data[:, :, :3], self._look, frame_rng(self._seed, index))
        image = ImageRgba8U(clean.width(), clean.height())
        image.mutable_data[:, :, :3] = frame
        image.mutable_data[:, :, 3] = 255
        output.set_value(image)
