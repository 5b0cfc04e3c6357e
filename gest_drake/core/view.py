"""The working view of the perception chain: the part of the input frame it looks at (inside any black bars)
and the resolution it looks at it in, chosen from the person's scale (numpy/OpenCV only, no pydrake).

Why: the tracker, the flow and the neurons cost per pixel, and their pixel-sized settings (the SSGA-1
templates, the flow's pyramid, the neurons' preferred speeds) expect a person of roughly the size they have
at 160 x 120 (seed 001, sec. 3). So a 1280 x 720 video is looked at in about the same number of pixels per
face as a 320 x 240 one, and the cost per frame is bounded whatever the input.

:func:`choose_view` (once per video, on its first frame):

1. Black bars: the rows and columns at the frame's borders whose brightest pixel (any channel) is at most
   ``bar_level`` are bars (pillarbox: columns, letterbox: rows, or both); the picture is what lies inside
   (:func:`content_box`). A bar must be at least ``min_bar_frac`` of the frame's width (height) to count.
2. Scale: ``s = face_target / face height`` when the face detector (gest_drake.core.face) finds the person's
   face in the picture, else 1; never above 1 (the chain does not upsample), and clipped so the working
   picture has at most ``max_height`` rows (and at least ``min_height``, as long as that is not above the
   picture's own height). At the synthetic default (160 x 120, no bars, no face big enough) ``s`` is 1 and
   the working view is the input itself: :attr:`WorkingView.identity`.

:class:`WorkingView` maps between the two frames. Every output of the perception chain is in the INPUT
image frame (DESIGN.md: x right, y up, origin at the image centre, px): :meth:`WorkingView.point_to_input`
(hand centroid, face centre), :meth:`WorkingView.area_to_input`, :meth:`WorkingView.theta_to_input` (the
affine flow, px/frame) and :meth:`WorkingView.mask_to_input` (the hand mask, input size, nearest pixel).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from gest_drake.core.camera import image_to_pixel, pixel_to_image
from gest_drake.core.face import FaceBox
from gest_drake.errors import InvalidArgument


@dataclass(frozen=True)
class ViewConfig:
    """How :func:`choose_view` picks the working view (all ours; the papers work at 160 x 120)."""

    # Face height (px, the Haar cascade's box) the chain looks at a person in. The shared real clips' faces
    # are 17-24 px high at 2-3 m in 320 x 180 (the tracker was tuned on them); the demonstrator's at
    # 160 x 120 about 20 px. A bigger face is scaled down to this; a smaller one is left as it is. 20, not
    # 24 (until 2026-12-21): a 640 x 480 person at 2 m is looked at in 206 x 155 pixels instead of 247 x 185,
    # 11% fewer instructions per frame (callgrind, the bench clip: 22.6 -> 20.0 M), and the tracker's real-clip
    # figures stay at the target (gest-drake bench tracker-real: offline 95.0 / 91.2 / 97.5 / 91.2% within one
    # hand width on the gesture clips, as with 24; found on every annotated frame; 18 loses frames at 2 m).
    face_target: float = 20.0
    max_height: int = 240  # most rows of the working picture (bounds the cost per frame)
    min_height: int = 120  # fewest rows it is scaled down to (the papers' 160 x 120)
    crop_bars: bool = True  # look only inside black bars (pillarbox / letterbox)
    bar_level: int = 24  # brightest grey level of a bar's pixel (compression leaves 5-10 in the shared clips)
    min_bar_frac: float = 0.02  # narrowest bar, fraction of the frame's width (height)
    use_face: bool = True  # scale by the face (False: by max_height alone)

    def __post_init__(self):
        if not self.face_target > 0:
            raise InvalidArgument("face_target", f"must be positive, not {self.face_target}")
        if not 16 <= self.min_height <= self.max_height:
            raise InvalidArgument("min_height", f"must satisfy 16 <= min_height <= max_height, not "
                                  f"{self.min_height}, {self.max_height}")
        if not 0 <= self.bar_level < 255:
            raise InvalidArgument("bar_level", f"must be a grey level 0..254, not {self.bar_level}")


@dataclass(frozen=True)
class WorkingView:
    """The working view of one video: input frame size, the picture's box in it, and the working size.

    Attributes:
        input_size: (width, height) of the input frames.
        box: (top, bottom, left, right) of the picture in the input, pixel rows / columns, end exclusive.
        size: (width, height) of the working frames (the box resized).
        face_height: input px of the face the scale was chosen from (0: none found).
        face: that face (gest_drake.core.face.FaceBox, input pixel coordinates), or None.
        face_searched: whether the first frame was searched for a face (then ``face`` is what was found):
            the tracker need not search that frame again (gest_drake.core.hand.HandTracker.initial_state).
    """

    input_size: tuple[int, int]
    box: tuple[int, int, int, int]
    size: tuple[int, int]
    face_height: float = 0.0
    face: FaceBox | None = None
    face_searched: bool = False

    @classmethod
    def of_input(cls, width: int, height: int) -> "WorkingView":
        """The identity view of ``width`` x ``height`` frames."""
        return cls((int(width), int(height)), (0, int(height), 0, int(width)), (int(width), int(height)))

    def __post_init__(self):
        width, height = self.input_size
        top, bottom, left, right = self.box
        if not (0 <= top < bottom <= height and 0 <= left < right <= width):
            raise InvalidArgument("box", f"{self.box} is not inside a {width} x {height} frame")
        if min(self.size) < 1:
            raise InvalidArgument("size", f"must be positive, not {self.size}")

    @property
    def identity(self) -> bool:
        """Whether the working frames are the input frames (no crop, no scale)."""
        return self.size == self.input_size and self.box == (0, self.input_size[1], 0, self.input_size[0])

    @property
    def scale(self) -> tuple[float, float]:
        """(sx, sy): working px per input px along columns and rows."""
        top, bottom, left, right = self.box
        return self.size[0] / (right - left), self.size[1] / (bottom - top)

    def working_rgb(self, frame: np.ndarray) -> np.ndarray:
        """The working frame (h x w x 3 uint8 RGB, contiguous) of an input frame (H x W x 3 RGB or x 4 RGBA
        uint8): the picture inside the box, resized with pixel-area averaging (cv2.INTER_AREA)."""
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] not in (3, 4) or frame.dtype != np.uint8:
            raise InvalidArgument("frame", f"must be H x W x 3 (or 4) uint8, not {frame.shape} {frame.dtype}")
        if frame.shape[:2] != (self.input_size[1], self.input_size[0]):
            raise InvalidArgument("frame", f"is {frame.shape[1]} x {frame.shape[0]}, the view's input "
                                  f"{self.input_size[0]} x {self.input_size[1]}")
        top, bottom, left, right = self.box
        picture = frame[top:bottom, left:right]
        if (right - left, bottom - top) != self.size:
            picture = _downscaled(picture, self.size)
        if picture.shape[2] == 4:
            return cv2.cvtColor(picture, cv2.COLOR_RGBA2RGB)  # contiguous, and cheaper than a numpy copy
        return np.ascontiguousarray(picture)

    # ----- working -> input -----
    def pixel_to_input(self, column, row) -> tuple[np.ndarray, np.ndarray]:
        """Working pixel column/row coordinates to input pixel coordinates (pixel centres map to centres)."""
        sx, sy = self.scale
        top, _, left, _ = self.box
        return (left + (np.asarray(column, float) + 0.5) / sx - 0.5,
                top + (np.asarray(row, float) + 0.5) / sy - 0.5)

    def point_to_input(self, xy) -> np.ndarray:
        """A point (..., 2) of the working image frame to the input image frame (x right, y up, centred)."""
        if self.identity:
            return np.array(xy, float)
        column, row = image_to_pixel(xy, *self.size)
        return pixel_to_image(*self.pixel_to_input(column, row), *self.input_size)

    @cached_property
    def _mapping(self) -> tuple:
        """(identity, sx, sy, top, left, half input width, half input height, half working width, half
        working height) (the halves are (n - 1) / 2): the constants of the working -> input maps, once."""
        sx, sy = self.scale
        top, _, left, _ = self.box
        (width, height), (work_w, work_h) = self.input_size, self.size
        return (self.identity, sx, sy, top, left, (width - 1) / 2.0, (height - 1) / 2.0, (work_w - 1) / 2.0,
                (work_h - 1) / 2.0)

    def point_xy_to_input(self, x: float, y: float) -> tuple[float, float]:
        """:meth:`point_to_input` of one point (x, y) as two floats, bit for bit the same numbers, without
        numpy's per-call overhead (the segmenter maps a point or two per frame)."""
        identity, sx, sy, top, left, half_w, half_h, half_work_w, half_work_h = self._mapping
        if identity:
            return float(x), float(y)
        column, row = x + half_work_w, half_work_h - y  # image_to_pixel
        u, v = left + (column + 0.5) / sx - 0.5, top + (row + 0.5) / sy - 0.5  # pixel_to_input
        return float(u - half_w), float(half_h - v)  # pixel_to_image

    def pixel_xy_to_input(self, column: float, row: float) -> tuple[float, float]:
        """The working pixel (column, row) as a point of the input image frame: ``point_to_input`` of
        ``pixel_to_image(column, row, *size)``, bit for bit, as two floats."""
        _, _, _, _, _, _, _, half_work_w, half_work_h = self._mapping
        return self.point_xy_to_input(column - half_work_w, half_work_h - row)

    @cached_property
    def _origin_in_input(self) -> tuple[float, float]:
        """The working image frame's origin in the input image frame (theta_to_input's ox, oy)."""
        ox, oy = self.point_to_input(np.zeros(2))
        return float(ox), float(oy)

    def length_to_input(self, width: float, height: float) -> tuple[float, float]:
        """A box's width and height in working px to input px."""
        sx, sy = self.scale
        return float(width) / sx, float(height) / sy

    def describe(self) -> str:
        """One line saying what the chain looks at and why (the fallback used when no face was found)."""
        width, height = self.input_size
        top, bottom, left, right = self.box
        picture = (f"the {right - left}x{bottom - top} picture inside black bars of the {width}x{height} frames"
                   if (right - left, bottom - top) != (width, height) else f"the {width}x{height} frames")
        if self.face is not None:
            why = f"the face found on the first frame is {self.face_height:.0f} px high"
        elif self.face_searched:
            why = "no face found on the first frame: scaled by the working-height cap alone"
        else:
            why = "no face searched (no first frame, or a scene without a face): scaled by the working-height cap alone"
        return f"working view: {picture} at {self.size[0]}x{self.size[1]} ({why})"

    def face_to_working(self, face: FaceBox) -> FaceBox:
        """A face box in input pixel coordinates as a box in working pixel coordinates."""
        sx, sy = self.scale
        top, _, left, _ = self.box
        return FaceBox((face.left - left) * sx, (face.top - top) * sy, face.width * sx, face.height * sy, face.weight)

    def area_to_input(self, area: float) -> float:
        sx, sy = self.scale
        return float(area) / (sx * sy)

    def theta_to_input(self, theta) -> np.ndarray:
        """The affine flow theta = [v0, vx, vy, u0, ux, uy] of the working frame (working px/frame, working image
        frame) as the same motion in the input frame (input px/frame, input image frame).

        With x_w = sx (x - ox), y_w = sy (y - oy) ((ox, oy): the working frame's origin in the input image
        frame) and u = u_w / sx, v = v_w / sy: u0 = (u0_w - ux_w sx ox - uy_w sy oy) / sx, ux = ux_w,
        uy = uy_w sy / sx, and likewise for v."""
        v0, vx, vy, u0, ux, uy = np.asarray(theta, float).tolist()  # floats: the same numbers, cheaper
        identity, sx, sy = self._mapping[:3]
        if identity:
            return np.array([v0, vx, vy, u0, ux, uy])
        ox, oy = self._origin_in_input
        return np.array([(v0 - vx * sx * ox - vy * sy * oy) / sy, vx * sx / sy, vy,
                         (u0 - ux * sx * ox - uy * sy * oy) / sx, ux, uy * sy / sx])

    def mask_to_input(self, mask: np.ndarray) -> np.ndarray:
        """A working-size bool mask as an input-size bool mask (nearest pixel; False in the bars)."""
        if self.identity:
            return mask
        width, height = self.input_size
        top, bottom, left, right = self.box
        out = np.zeros((height, width), bool)
        if mask.any():
            out[top:bottom, left:right] = cv2.resize(mask.view(np.uint8), (right - left, bottom - top),
                                                     interpolation=cv2.INTER_NEAREST).view(bool)
        return out


def _downscaled(picture: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``picture`` resized to ``size`` (smaller): pixel-area averaging (cv2.INTER_AREA), exact block means
    for an integer factor; for another factor, halvings by area averaging (OpenCV's fast path) while the
    factor left is at most 1/2, then bilinear for the rest (a factor above 1/2: no aliasing to speak of).
    The general INTER_AREA costs 15x more (1.4 ms from 640 x 480 to 250 x 188). An RGBA picture keeps its
    alpha through the bilinear step: OpenCV resizes 4 channels in fewer instructions than 3 (callgrind: 0.17 M
    per frame more at 320 x 240 -> 247 x 185 with the alpha dropped first)."""
    height, width = picture.shape[:2]
    fx, fy = width / size[0], height / size[1]
    if fx == fy and fx == int(fx):
        return cv2.resize(picture, size, interpolation=cv2.INTER_AREA)
    while width >= 2 * size[0] and height >= 2 * size[1]:
        width, height = width // 2, height // 2
        picture = cv2.resize(picture[:2 * height, :2 * width], (width, height), interpolation=cv2.INTER_AREA)
    return cv2.resize(picture, size, interpolation=cv2.INTER_LINEAR)


def content_box(frame: np.ndarray, bar_level: int = 24, min_bar_frac: float = 0.02) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) of the picture inside black bars of a frame (H x W x C or H x W uint8): the
    border rows / columns whose brightest value is at most ``bar_level`` are bars when they add up to at
    least ``min_bar_frac`` of the height / width on that side. A frame that is dark everywhere has no bars."""
    frame = np.asarray(frame)
    peak = frame.max(axis=2) if frame.ndim == 3 else frame
    height, width = peak.shape
    lit_rows = np.flatnonzero(peak.max(axis=1) > bar_level)
    lit_cols = np.flatnonzero(peak.max(axis=0) > bar_level)
    if not len(lit_rows) or not len(lit_cols):
        return 0, height, 0, width

    def side(first: int, last: int, size: int) -> tuple[int, int]:
        least = max(1, int(np.ceil(min_bar_frac * size)))
        start = first if first >= least else 0
        stop = last + 1 if size - (last + 1) >= least else size
        return start, stop

    top, bottom = side(int(lit_rows[0]), int(lit_rows[-1]), height)
    left, right = side(int(lit_cols[0]), int(lit_cols[-1]), width)
    return top, bottom, left, right


def choose_view(frame: np.ndarray | None, width: int, height: int, config: ViewConfig | None = None,
                detector=None) -> WorkingView:
    """The working view of a video from its first frame (H x W x 3 uint8 RGB), see the module doc.

    Args:
        frame: the first frame, or None (a source that cannot show one before it runs): no bars, no face.
        width, height: the input frames' size.
        config: the policy (ViewConfig()).
        detector: a gest_drake.core.face.FaceDetector (a new one by default), used when config.use_face.
    """
    config = config or ViewConfig()
    width, height = int(width), int(height)
    box = (0, height, 0, width)
    face_height, face, searched = 0.0, None, False
    if frame is not None:
        frame = np.asarray(frame)
        if frame.shape[:2] != (height, width):
            raise InvalidArgument("frame", f"is {frame.shape[1]} x {frame.shape[0]}, the video {width} x {height}")
        if config.crop_bars:
            box = content_box(frame, config.bar_level, config.min_bar_frac)
        if config.use_face:
            if detector is None:
                from gest_drake.core.face import FaceDetector

                detector = FaceDetector()
            top, bottom, left, right = box
            found = detector.detect(np.ascontiguousarray(frame[top:bottom, left:right, :3]))
            searched = True
            if found is not None:
                face = FaceBox(found.left + left, found.top + top, found.width, found.height, found.weight)
                face_height = float(face.height)
    top, bottom, left, right = box
    picture_w, picture_h = right - left, bottom - top
    scale = min(1.0, config.face_target / face_height) if face_height > 0 else 1.0
    scale = min(scale, config.max_height / picture_h)
    scale = max(scale, min(1.0, config.min_height / picture_h))
    if scale >= 1.0:
        size = (picture_w, picture_h)
    else:
        size = (max(int(round(picture_w * scale)), 1), max(int(round(picture_h * scale)), 1))
    return WorkingView((width, height), box, size, face_height, face, searched)


def video_body(body: np.ndarray) -> np.ndarray:
    """The person's face over a video from the per-frame ``body`` rows (T x 5: found, x, y, width, height in
    the input image frame, px): [1, median x, median y, median width, median height] over the frames where
    it is found, zeros when it never is."""
    body = np.asarray(body, float).reshape(-1, 5)
    found = body[:, 0] > 0.5
    if not found.any():
        return np.zeros(5)
    return np.concatenate([[1.0], np.median(body[found, 1:], axis=0)])
