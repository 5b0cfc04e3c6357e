"""The person's face, found with OpenCV's bundled Haar cascades (numpy/OpenCV only, no pydrake).

Used by the hand tracker (``gest_drake.core.hand``) on a few frames of a video: the face gives the video its
skin colour (the model is calibrated on the face's central pixels), the region to leave alone in the hand
search, and the person's scale and body position (the hand is the end of the arm away from the body).

Detection (:meth:`FaceDetector.detect`): the grey frame is resized to a working height of 1.5 times its
own, clipped to ``working_height`` ... ``max_working_height`` rows (up for small frames: OpenCV's
frontal-face cascades look for faces of at least 24 x 24 pixels, and a face 3 m from a 320 x 180 camera
is ~15 pixels wide; down for large frames, so the cost is bounded whatever the input), histogram-equalised, and searched by the frontal-face cascade
(``haarcascade_frontalface_default.xml``, then ``haarcascade_frontalface_alt2.xml`` if it finds nothing).
Among the candidates, those reaching into the frame's black bars (pillarbox or letterbox) or whose
centre is not skin-coloured are dropped (a cascade also fires on wooden furniture at the bar's edge), and
the one merging the most overlapping detections is the face. Boxes are returned
in the input frame's pixel coordinates.

opencv-python-headless 5.x ships no cascades; the project pins 4.x (``cv2.data.haarcascades``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from gest_drake.core.colour import ColourModel
from gest_drake.errors import GestDrakeError, InvalidArgument

CASCADES = ("haarcascade_frontalface_default.xml", "haarcascade_frontalface_alt2.xml")


@dataclass(frozen=True)
class FaceBox:
    """A face in pixel coordinates of its frame: column/row of the top-left corner, width, height, and the
    number of the cascade's overlapping detections it merges (its confidence; higher is surer)."""

    left: float
    top: float
    width: float
    height: float
    weight: float = 0.0

    @property
    def centre(self) -> tuple[float, float]:
        """(column, row) of the box's centre."""
        return self.left + 0.5 * self.width, self.top + 0.5 * self.height

    def slices(self, frame_height: int, frame_width: int, margin: float = 0.0) -> tuple[slice, slice]:
        """(rows, cols) slices of the box grown by ``margin`` times its size on every side, clipped to the
        frame."""
        dx, dy = margin * self.width, margin * self.height
        r0 = int(np.clip(np.floor(self.top - dy), 0, frame_height))
        r1 = int(np.clip(np.ceil(self.top + self.height + dy), r0, frame_height))
        c0 = int(np.clip(np.floor(self.left - dx), 0, frame_width))
        c1 = int(np.clip(np.ceil(self.left + self.width + dx), c0, frame_width))
        return slice(r0, r1), slice(c0, c1)

    def central(self, frame_height: int, frame_width: int) -> tuple[slice, slice]:
        """The cheeks and nose: the middle half of the box's columns, rows 35-80% from its top (no hair,
        few eye and background pixels)."""
        r0 = int(np.clip(round(self.top + 0.35 * self.height), 0, frame_height - 1))
        r1 = int(np.clip(round(self.top + 0.80 * self.height), r0 + 1, frame_height))
        c0 = int(np.clip(round(self.left + 0.25 * self.width), 0, frame_width - 1))
        c1 = int(np.clip(round(self.left + 0.75 * self.width), c0 + 1, frame_width))
        return slice(r0, r1), slice(c0, c1)


class FaceDetector:
    """Frontal faces by OpenCV's Haar cascades; see the module docstring.

    Args:
        working_height: fewest rows of the image the cascade searches (the frame is resized to 1.5 times its
            height, clipped to ``working_height`` ... ``max_working_height``).
        max_working_height: most rows of that image.
        min_face_frac: smallest face searched, fraction of the frame's height (at the working height it
            is at least the cascades' 24 pixels).
        max_face_frac: largest face searched, fraction of the frame's height.
        min_neighbours: the cascades' ``minNeighbors`` (more: fewer false faces, fewer faces).
        min_skin: smallest mean skin probability (default skin model) of a candidate's centre.
        near_margin: a search near an earlier face (``detect(near=...)``) looks at its box grown by this
            share of its size on every side ...
        near_size: ... for faces of (low, high) times its width. The cascade's cost grows with the window
            and the number of scales searched (0.4 and (0.85, 1.2) cost about a third of the defaults), but
            the box found moves a little, and the tracker's figures on the 20 real clips with it: the offline
            track of 3m_Cluttered fell from 91.2 to 87.5% within one hand width (gest-drake bench tracker-real).

    Raises:
        GestDrakeError: if OpenCV ships no cascades (opencv-python-headless 5.x).
    """

    def __init__(self, working_height: int = 270, min_face_frac: float = 0.04, max_face_frac: float = 0.6,
                 min_neighbours: int = 4, min_skin: float = 0.3, max_working_height: int = 540,
                 near_margin: float = 1.0, near_size: tuple[float, float] = (0.7, 1.4)):
        if working_height < 48:
            raise InvalidArgument("working_height", f"must be at least 48 rows, not {working_height}")
        if max_working_height < working_height:
            raise InvalidArgument("max_working_height", f"must be at least working_height ({working_height}), "
                                  f"not {max_working_height}")
        self.max_working_height = int(max_working_height)
        if not 0 < min_face_frac < max_face_frac <= 1:
            raise InvalidArgument("min_face_frac", "must satisfy 0 < min_face_frac < max_face_frac <= 1")
        self.working_height = int(working_height)
        self.min_face_frac = float(min_face_frac)
        self.max_face_frac = float(max_face_frac)
        self.min_neighbours = int(min_neighbours)
        self.min_skin = float(min_skin)
        if near_margin < 0 or not 0 < near_size[0] < 1 < near_size[1]:
            raise InvalidArgument("near_margin", "must be >= 0, with near_size (low, high) around 1: 0 < low < 1 < high")
        self.near_margin = float(near_margin)
        self.near_size = (float(near_size[0]), float(near_size[1]))
        self._cascades = None  # loaded on first use; not pickled (worker processes load their own)
        self._skin = None  # the default skin model, built on first use

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_cascades"] = None
        state["_skin"] = None
        return state

    def _load(self) -> list:
        if self._cascades is None:
            folder = getattr(getattr(cv2, "data", None), "haarcascades", None)
            if folder is None:
                raise GestDrakeError("this OpenCV has no Haar cascades (cv2.data.haarcascades): install "
                                     "opencv-python-headless>=4.10,<5")
            cascades = [cv2.CascadeClassifier(folder + name) for name in CASCADES]
            if any(c.empty() for c in cascades):
                raise GestDrakeError(f"OpenCV's Haar cascades could not be loaded from {folder}")
            self._cascades = cascades
        return self._cascades

    def detect(self, frame_rgb: np.ndarray, near: FaceBox | None = None, thorough: bool = True) -> FaceBox | None:
        """The most confident skin-coloured frontal face of an RGB frame (H x W x 3 uint8), or None.

        With ``near`` (a face found on an earlier frame) only a window around it is searched (the box grown
        by ``near_margin`` of its size on every side, faces of ``near_size`` times its width): a cheap
        re-detection that follows the person. With ``thorough`` False
        only the first cascade is tried (half the cost when there is no face: the periodic retries of a
        scene where none was found).
        """
        frame = np.asarray(frame_rgb)
        if frame.ndim != 3 or frame.shape[2] < 3 or frame.dtype != np.uint8:
            raise InvalidArgument("frame_rgb", f"must be H x W x 3 uint8 RGB, not {frame.shape} {frame.dtype}")
        height, width = frame.shape[:2]
        rows_searched = int(np.clip(round(1.5 * height), self.working_height, self.max_working_height))
        scale = rows_searched / height
        if near is not None:
            rows, cols = near.slices(height, width, margin=self.near_margin)
        else:
            rows, cols = slice(0, height), slice(0, width)
        picture = np.ascontiguousarray(frame[..., :3])
        window = cv2.cvtColor(picture[rows, cols], cv2.COLOR_RGB2GRAY)
        if window.shape[0] < 8 or window.shape[1] < 8:
            return None
        small = cv2.resize(window, (max(int(round(window.shape[1] * scale)), 1), max(int(round(window.shape[0] * scale)), 1)),
                           interpolation=cv2.INTER_LINEAR if scale > 1 else cv2.INTER_AREA)
        min_size = max(24, int(round(self.min_face_frac * rows_searched)))
        max_size = max(min_size + 1, int(round(self.max_face_frac * rows_searched)))
        if near is not None:  # the same person a few frames later: a face of about the same size
            low, high = self.near_size
            min_size = max(min_size, int(low * near.width * scale))
            max_size = max(min_size + 1, min(max_size, int(np.ceil(high * near.width * scale))))
        if min(small.shape) < min_size:
            return None
        if self._skin is None:
            self._skin = ColourModel.skin()
        bars = None
        for cascade in self._load()[:None if thorough else 1]:
            boxes, neighbours = cascade.detectMultiScale2(small, scaleFactor=1.1, minNeighbors=self.min_neighbours,
                                                          minSize=(min_size, min_size), maxSize=(max_size, max_size))
            best = None
            for (x, y, w, h), count in zip(np.asarray(boxes).reshape(-1, 4), np.asarray(neighbours).reshape(-1)):
                box = FaceBox(cols.start + x / scale, rows.start + y / scale, w / scale, h / scale, float(count))
                if bars is None:
                    # black bars (pillarbox or letterbox): columns / rows dark all along; no face lies in them
                    grey = cv2.cvtColor(picture, cv2.COLOR_RGB2GRAY)
                    bars = grey.max(axis=0) < 24, grey.max(axis=1) < 24
                box_rows, box_cols = box.slices(height, width)
                if bars[0][box_cols].any() or bars[1][box_rows].any():
                    continue
                # the skin probability is per pixel: the box's centre alone is converted
                centre = cv2.cvtColor(picture[box.central(height, width)], cv2.COLOR_RGB2HSV)
                if float(self._skin.probability_hsv(centre).mean()) < self.min_skin:
                    continue
                if best is None or box.weight > best.weight:
                    best = box
            if best is not None:
                return best
        return None
