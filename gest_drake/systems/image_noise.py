"""ImageNoise: a camera's sensor noise as a Drake system."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from gest_drake.core.noise import add_sensor_noise, frame_rng


class ImageNoise(LeafSystem):
    """Adds seeded exposure flicker and Gaussian noise to an RGBA8 camera image.

    Input port ``image_in`` (ImageRgba8U): the clean frame. Output port ``image_out`` (ImageRgba8U): the
    same frame with noise. The noise of the frame shown at time t depends only on ``seed`` and the frame
    index round(t * fps), so a frame renders identically whenever it is evaluated (direct feedthrough).
    """

    def __init__(self, seed: int, fps: float, sigma: float, gain_jitter: float):
        super().__init__()
        self._seed, self._fps, self._sigma, self._gain_jitter = int(seed), float(fps), float(sigma), float(gain_jitter)
        self._image_in = self.DeclareAbstractInputPort("image_in", AbstractValue.Make(ImageRgba8U()))
        self._image_out = self.DeclareAbstractOutputPort(
            "image_out", lambda: AbstractValue.Make(ImageRgba8U()), self._calc_image)

    def _calc_image(self, context, output) -> None:
        clean = self._image_in.Eval(context)
        index = int(round(context.get_time() * self._fps))
        noisy = add_sensor_noise(clean.data, self._sigma, self._gain_jitter, frame_rng(self._seed, index))
        image = ImageRgba8U(clean.width(), clean.height())
        image.mutable_data[:] = noisy
        output.set_value(image)
