"""An offline hand track of a recorded video: the causal SSGA-1 track, run backwards from the performing
hand and held where the hand rests (issue 14, item 3).

The causal tracker (gest_drake.core.hand) needs motion to find a hand: a hand hanging still beside the body
before the gesture starts is not found, or the other hand (swaying with the body) is taken for it, and
which hand will perform is unknowable causally then. A recorded video can be looked at twice. This module
does, per video (numpy/OpenCV, no pydrake; the live diagram stays causal):

1. Forward. :class:`~gest_drake.core.hand.HandTracker` over the frames as the perception chain runs it
   (same configuration, seed and working view; ``observe(..., offline=...)`` hands over the perception
   diagram's own pass instead of running it again). The track splits into segments: runs of consecutive found
   frames whose centroid moves at most the tracker's gate (``gate_frac`` of the working height) per frame.
   The main segment is the longest one: the performing hand, moving, for most of the gesture. (Its first
   frame is where the causal tracker took hold of it.)
2. Backward. From the tracker's own state at the main segment's first frame (population on the hand, its
   motion energy, the face and the skin colour calibrated on it), the same tracker steps the frames before
   it in reverse order: the gesture played backwards, the hand returning to where it was before it started.
3. Walk out and hold. From the main segment outwards (backwards in time over the backward pass's frames,
   forwards over the forward pass's frames after the segment), each frame takes the pass's observation if
   it is found within the gate of the track's last position. Otherwise the hand has stopped (the tracker
   lets a still hand go, ``keep_motion``) or the pass is on another hand: the track holds the hand where it
   was, followed by normalised cross-correlation (``cv2.matchTemplate``) of the grey patch around the hand
   on the last tracked frame, within ``search_frac`` of the working height of the last position. Where that
   match falls below ``hold_score`` the hand has left the patch, or when the pass's hand away from it is on
   a segment of the pass that spans ``switch_extent`` gates or more (it moves: a gesture goes on there), the
   pass's observation is taken wherever it is, or the frame is not found.
4. The hand at rest. A hand hanging still beside the body is no moving skin, so the tracker's distal-hand
   step (which grows the arm region by moving skin) does not reach it and its template sits on the forearm,
   1-3 hand widths above the palm. On the frames at rest (the track below the chest, the image around it
   still: ``rest_motion``) the hand is moved to the distal end of the skin region under the track
   (:func:`_distal_end`, with the skin model the tracker calibrated on the face and the face for the body
   and the hand's length). Without a face the positions stay as they are.

Which hand (``BacktrackConfig.hand``): by default the tracker's choice (the longest segment). When both
hands move (a shrug) the video alone cannot say which one is meant; the user may name the person's left or
right hand, and only that side of the body below the face is then taken (see ``BacktrackConfig.hand``).

The offline track has, per frame, found, the centroid (input image frame: x right, y up, origin at the
image centre, input px), the area (input px) and where each frame came from (:data:`SOURCES`). Frames of
the main segment are the causal track's, bit for bit, except those at rest (step 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from gest_drake.core.camera import image_to_pixel, pixel_to_image
from gest_drake.core.hand import HandConfig, HandTracker
from gest_drake.core.opencv_threads import one_thread
from gest_drake.errors import InvalidArgument

#: per frame, where the offline track's value comes from
NOT_FOUND, FORWARD, BACKWARD, HELD = 0, 1, 2, 3
SOURCES = {NOT_FOUND: "not found", FORWARD: "forward (causal) pass", BACKWARD: "backward pass",
           HELD: "held (the hand at rest, followed by template matching)"}


@dataclass(frozen=True)
class BacktrackConfig:
    """Parameters of the offline pass (ours)."""

    hold: bool = True  # hold a hand at rest where the passes let it go
    backward: bool = True  # run the tracker backwards from the main segment
    hold_score: float = 0.6  # smallest normalised cross-correlation of the held hand's patch
    search_frac: float = 0.05  # search radius of the held hand per frame, fraction of the working height
    patch_scale: float = 2.0  # the held patch's side, in hand sizes (sqrt of the mask's area)
    min_patch: int = 9  # smallest patch side, working px
    # The held hand is let go (the pass's hand taken) when the pass's hand, away from it, is on a segment of
    # the pass (consecutive found frames, steps within the gate) whose positions span switch_extent gates or
    # more: that hand moves, the held one does not (a gesture goes on there: the tracker lost the hand at a
    # fast turn, and holding kept the spot where it lost it).
    switch_extent: float = 1.0
    # A hand at rest hangs at the distal end of the arm, where the tracker's template (and so the held patch)
    # sits short of it, on the forearm: on the frames at rest, the hand is moved to the distal end of the skin
    # region under it (calibrated skin model of probability rest_skin / 255 or more, within rest_window hand
    # lengths of the track), the centroid of that region's pixels within rest_palm hand lengths of its point
    # farthest from the body (gest_drake.core.hand: the face's centre dropped by body_drop face heights).
    # Needs the face (the tracker's, for the body and the hand's length). Chosen on the shared real clips'
    # annotations (43 rest frames of the 16 gesture clips: within one hand width 47% -> 91%).
    rest_refine: bool = True
    rest_skin: int = 150
    rest_window: float = 1.5
    rest_palm: float = 0.5
    # At rest: the track lies below the chest (the hand hangs beside the body) and the image barely changes
    # around it: at most rest_motion of the pixels within a face width of it change by motion_level grey
    # levels or more from the frame before or the frame after (on the annotated frames of the gesture clips,
    # at the annotated hand: at rest median 0.008, 90th percentile 0.18; moving: 10th percentile 0.08).
    rest_motion: float = 0.05
    motion_level: int = 20
    # Which hand performs: "either" (the tracker's choice: the longest segment), or the person's "left" or
    # "right" (facing the camera, the person's left hand is on the picture's right). With one named, no hand
    # is taken on the other side below the face (beyond the face's centre column, under its box); frames left
    # without a hand so (the tracker followed the other one) are tracked again on frames whose other side is
    # a flat grey. Needs the face of the working view (gest_drake.core.view.choose_view); without one the
    # frames are tracked whole. A prior the user gives (which hand they gesture with): when both hands move
    # (a shrug) the video alone cannot say which.
    hand: str = "either"

    def __post_init__(self):
        if not 0.0 < self.hold_score <= 1.0:
            raise InvalidArgument("hold_score", f"must be in (0, 1], not {self.hold_score!r}")
        if self.hand not in ("either", "left", "right"):
            raise InvalidArgument("hand", f"must be 'either', 'left' or 'right', not {self.hand!r}")
        if not self.search_frac > 0 or not self.patch_scale > 0 or self.min_patch < 3:
            raise InvalidArgument("BacktrackConfig", "search_frac and patch_scale must be positive, min_patch >= 3")
        if not (0 <= self.rest_skin <= 255 and 0 <= self.motion_level <= 255):
            raise InvalidArgument("BacktrackConfig", "rest_skin and motion_level are grey/probability levels 0-255")
        if not (self.rest_window > 0 and self.rest_palm > 0 and 0 <= self.rest_motion <= 1 and self.switch_extent > 0):
            raise InvalidArgument("BacktrackConfig", "rest_window, rest_palm and switch_extent must be positive, "
                                  "rest_motion in [0, 1]")


@dataclass(frozen=True)
class OfflineTrack:
    """The offline hand track of a video (see the module docstring).

    Attributes:
        found: (T,) bool.
        centroid: (T, 2) the hand's centre in the input image frame (px; zeros where not found).
        area: (T,) the hand's area in input px (a held frame keeps the area of the frame it was held from).
        source: (T,) int8, one of :data:`SOURCES` per frame.
        segment: (first, stop) frames of the main segment (the forward pass's longest), (0, 0) if none.
        forward_found, forward_centroid, forward_area: the causal track itself (what the perception chain
            sees; with a hand named, without the hands it left out on the other side).
    """

    found: np.ndarray
    centroid: np.ndarray
    area: np.ndarray
    source: np.ndarray
    segment: tuple[int, int]
    forward_found: np.ndarray
    forward_centroid: np.ndarray
    forward_area: np.ndarray

    def hand_state(self) -> np.ndarray:
        """(T, 4) ``[found, x, y, area]`` rows, as the perception chain's ``hand_state``."""
        return np.column_stack([self.found.astype(float), self.centroid, self.area.astype(float)])

    def counts(self) -> dict[str, int]:
        """Frames per source."""
        return {SOURCES[k]: int(np.sum(self.source == k)) for k in SOURCES}


def _segments(found: np.ndarray, pixels: np.ndarray, gate: float) -> list[tuple[int, int]]:
    """Runs [first, stop) of consecutive found frames whose position steps at most ``gate`` per frame."""
    found = np.asarray(found, bool)
    step = np.full(len(found), np.inf)
    step[1:] = np.hypot(*(pixels[1:] - pixels[:-1]).T)
    continues = found & np.r_[False, found[:-1]] & (step <= gate)  # frame k carries on frame k - 1's run
    first = np.flatnonzero(found & ~continues)
    stop = np.flatnonzero(found & ~np.r_[continues[1:], False]) + 1
    return [(int(a), int(b)) for a, b in zip(first, stop)]


class _Hold:
    """A hand at rest followed by template matching of its grey patch (working px)."""

    def __init__(self, config: BacktrackConfig, height: int, width: int):
        self.config = config
        self.size = (height, width)
        self.search = max(2, int(round(config.search_frac * height)))
        self.template = None
        self.position = None

    def start(self, grey: np.ndarray, position: np.ndarray, area: float) -> None:
        """Takes the patch around ``position`` (column, row) of ``grey`` as the template."""
        half = max(self.config.min_patch, int(round(self.config.patch_scale * np.sqrt(max(area, 1.0))))) // 2
        c, r = int(round(position[0])), int(round(position[1]))
        height, width = self.size
        r0, r1, c0, c1 = r - half, r + half + 1, c - half, c + half + 1
        if r0 < 0 or c0 < 0 or r1 > height or c1 > width:  # at the border: a smaller patch that fits
            half = min(half, r, c, height - 1 - r, width - 1 - c)
            if half < 2:
                self.template = None
                return
            r0, r1, c0, c1 = r - half, r + half + 1, c - half, c + half + 1
        self.template = grey[r0:r1, c0:c1].copy()
        self.offset = np.array([c - c0, r - r0], float)  # the hand's position inside the patch
        self.position = np.array([c, r], float) + (position - np.round(position))

    def follow(self, grey: np.ndarray) -> np.ndarray | None:
        """The held hand's position (column, row) on ``grey``, or None when the patch no longer matches."""
        if self.template is None:
            return None
        th, tw = self.template.shape
        height, width = self.size
        top_left = self.position - self.offset
        c0 = int(max(round(top_left[0]) - self.search, 0))
        r0 = int(max(round(top_left[1]) - self.search, 0))
        c1 = int(min(round(top_left[0]) + self.search + tw, width))
        r1 = int(min(round(top_left[1]) + self.search + th, height))
        window = grey[r0:r1, c0:c1]
        if window.shape[0] < th or window.shape[1] < tw:
            return None
        scores = cv2.matchTemplate(window, self.template, cv2.TM_CCOEFF_NORMED)
        _, best, _, at = cv2.minMaxLoc(scores)
        if not best >= self.config.hold_score:  # also NaN (a flat patch)
            return None
        self.position = np.array([c0 + at[0], r0 + at[1]], float) + self.offset
        return self.position.copy()


def _distal_end(prob8: np.ndarray, position: np.ndarray, face, hand_length: float, body_drop: float,
                backtrack: BacktrackConfig) -> np.ndarray | None:
    """The hand at rest near ``position`` (column, row): see ``BacktrackConfig.rest_refine``; None when no
    skin lies near it."""
    length = hand_length * face.width
    anchor_u, anchor_v = face.centre[0], face.centre[1] + body_drop * face.height
    height, width = prob8.shape
    grow = int(np.ceil(backtrack.rest_window * length))
    c, r = int(round(position[0])), int(round(position[1]))
    r0, r1, c0, c1 = max(r - grow, 0), min(r + grow + 1, height), max(c - grow, 0), min(c + grow + 1, width)
    if r1 <= r0 or c1 <= c0:
        return None
    skin = (prob8[r0:r1, c0:c1] >= backtrack.rest_skin).view(np.uint8)
    n, labels = cv2.connectedComponents(skin, connectivity=8)
    if n <= 1:
        return None
    ys, xs = np.nonzero(labels)
    nearest = np.argmin((xs + c0 - position[0]) ** 2 + (ys + r0 - position[1]) ** 2)
    ys, xs = np.nonzero(labels == labels[ys[nearest], xs[nearest]])
    ys, xs = ys + r0, xs + c0
    far = np.argmax((xs - anchor_u) ** 2 + (ys - anchor_v) ** 2)
    palm = (xs - xs[far]) ** 2 + (ys - ys[far]) ** 2 <= (backtrack.rest_palm * length) ** 2
    return np.array([xs[palm].mean(), ys[palm].mean()])


def offline_track(frames, config: HandConfig | None = None, seed: int = 0, view=None, colour=None,
                  backtrack: BacktrackConfig | None = None, causal=None) -> OfflineTrack:
    """The offline hand track of ``frames`` (T x H x W x 3 uint8 RGB, or a sequence of such frames).

    Args:
        config, seed, colour: the tracker's (gest_drake.core.hand.HandTracker), as the perception chain uses.
        view: the working view (gest_drake.core.view.WorkingView, e.g. ``choose_view(frames[0], W, H)``), or
            None to track the frames as they are.
        backtrack: the offline pass's parameters (:class:`BacktrackConfig`).
        causal: the forward pass, if it has been run already: per frame, the (HandObservation, tracker state)
            that HandTracker(config, colour, seed).step gave on that frame's working view, from the initial
            state this function starts from (e.g. the perception diagram's, recorded by
            gest_drake.observe.observe), so that it is not run again; the state may be None on frames
            without a hand found but the last (it is used where a segment starts, and after the last frame).
            None: the pass runs here.

    Raises:
        InvalidArgument: no frames, frames that are not H x W x 3 uint8 of one size, or a ``causal`` pass
            of another length.
    """
    backtrack = backtrack or BacktrackConfig()
    frames = np.asarray(frames) if not isinstance(frames, np.ndarray) else frames
    if frames.ndim != 4 or frames.shape[0] == 0 or frames.shape[3] != 3:
        raise InvalidArgument("frames", f"must be T x H x W x 3 with T >= 1, not shape {frames.shape}")
    if causal is not None and len(causal) != len(frames):
        raise InvalidArgument("causal", f"has {len(causal)} frames' steps, not one per frame ({len(frames)})")
    if backtrack.hand == "either" or view is None or view.face is None:
        return _offline_track(frames, config, seed, view, colour, backtrack, None, causal)
    # The named hand: the tracker on the whole frames, its hands on the other side below the face not taken;
    # where that leaves frames without a hand (the tracker followed the other one), the tracker on frames
    # whose other side is hidden. (Hiding it always would change the track everywhere: SSGA-1 is a random
    # search, and its population goes another way on other pixels.)
    whole = _offline_track(frames, config, seed, view, colour, backtrack, "reject", causal)
    if whole.found.all():
        return whole
    hidden = _offline_track(frames, config, seed, view, colour, backtrack, "hide")
    fill = ~whole.found & hidden.found
    source = whole.source.copy()
    source[fill] = hidden.source[fill]
    return OfflineTrack(whole.found | hidden.found, np.where(fill[:, None], hidden.centroid, whole.centroid),
                        np.where(fill, hidden.area, whole.area), source, whole.segment, whole.forward_found,
                        whole.forward_centroid, whole.forward_area)


def _offline_track(frames, config, seed, view, colour, backtrack: BacktrackConfig, side: str | None,
                   causal=None) -> OfflineTrack:
    """:func:`offline_track` with the named hand's other side (below the face) hidden from the tracker
    (``side`` "hide") or its hands there not taken ("reject"); None: both hands. ``causal``: the forward
    pass's steps on the frames as they are (not for "hide")."""
    assert causal is None or side != "hide"
    tracker = HandTracker(config, colour, seed)
    gate_frac = tracker.config.gate_frac
    if view is not None and view.face_searched:
        state = tracker.initial_state(None if view.face is None else view.face_to_working(view.face), True)
    else:
        state = tracker.initial_state()
    T = len(frames)
    working = [frames[k] if view is None else view.working_rgb(frames[k]) for k in range(T)]
    height, width = working[0].shape[:2]
    allowed = lambda px: True  # noqa: E731
    if side is not None:
        face = view.face_to_working(view.face)
        centre = int(round(face.centre[0]))
        below = int(min(max(np.ceil(face.top + face.height), 0), height))
        cols = slice(0, max(centre, 0)) if backtrack.hand == "left" else slice(min(centre + 1, width), width)
        if side == "hide":
            for k in range(T):
                working[k] = working[k].copy()
                working[k][below:, cols] = 128
        else:
            allowed = lambda px: not (px[1] >= below and cols.start <= px[0] < cols.stop)  # noqa: E731
    gate = gate_frac * height

    def pixel(obs) -> np.ndarray:
        return np.array(image_to_pixel(obs.centroid, width, height), float)

    def to_input(obs) -> tuple[np.ndarray, float]:
        """The observation's centroid and area in the input frame, as segment_video gives them."""
        if view is None or view.identity:
            return np.asarray(obs.centroid, float), float(obs.area)
        return view.point_to_input(obs.centroid), float(int(round(view.area_to_input(obs.area))))

    found = np.zeros(T, bool)
    pixels = np.zeros((T, 2))  # working px (column, row): gating and holding
    area = np.zeros(T)  # working px
    xy_in = np.zeros((T, 2))  # input image frame
    area_in = np.zeros(T)
    # Forward, keeping the tracker's state at the first frame of the longest segment so far and of the current one
    best_start, best_len, best_state = 0, 0, None
    run_start, run_state = None, None
    with one_thread():
        for k in range(T):
            obs, state = tracker.step(working[k], state) if causal is None else causal[k]
            if obs.found and allowed(pixel(obs)):
                found[k], pixels[k], area[k] = True, pixel(obs), obs.area
                xy_in[k], area_in[k] = to_input(obs)
            continuing = found[k] and k > 0 and found[k - 1] and np.hypot(*(pixels[k] - pixels[k - 1])) <= gate
            if found[k] and not continuing:
                run_start, run_state = k, state
            elif not found[k]:
                run_start, run_state = None, None
            if run_start is not None and k + 1 - run_start > best_len:
                best_start, best_len, best_state = run_start, k + 1 - run_start, run_state
        segment = (best_start, best_start + best_len) if best_len else (0, 0)
        final_state = state  # the face and the skin colour calibrated on it, after the whole video

        # Backward from the main segment's first frame, with the tracker's state there
        back_found = np.zeros(T, bool)
        back_pixels = np.zeros((T, 2))
        back_area = np.zeros(T)
        back_xy_in = np.zeros((T, 2))
        back_area_in = np.zeros(T)
        if backtrack.backward and best_len and segment[0] > 0:
            state = best_state
            for k in range(segment[0] - 1, -1, -1):
                obs, state = tracker.step(working[k], state)
                if obs.found and allowed(pixel(obs)):
                    back_found[k], back_pixels[k], back_area[k] = True, pixel(obs), obs.area
                    back_xy_in[k], back_area_in[k] = to_input(obs)

    out_found = np.zeros(T, bool)
    out_xy = np.zeros((T, 2))
    out_area = np.zeros(T)
    source = np.zeros(T, np.int8)
    if best_len:
        first, stop = segment
        # per frame, the pass that looks at it from the main segment: backward before it, forward from it on
        c_found, c_pixels, c_area, c_xy, c_area_in = found.copy(), pixels.copy(), area.copy(), xy_in.copy(), area_in.copy()
        c_tag = np.full(T, FORWARD, np.int8)
        if backtrack.backward:
            before = slice(0, first)
            c_found[before], c_pixels[before], c_area[before] = back_found[before], back_pixels[before], back_area[before]
            c_xy[before], c_area_in[before], c_tag[before] = back_xy_in[before], back_area_in[before], BACKWARD
        grey = [None] * T

        def grey_of(k: int) -> np.ndarray:
            if grey[k] is None:
                grey[k] = cv2.cvtColor(working[k], cv2.COLOR_RGB2GRAY)
            return grey[k]

        def held_to_input(at: np.ndarray) -> np.ndarray:
            xy = pixel_to_image(at[0], at[1], width, height)
            return xy if view is None or view.identity else view.point_to_input(xy)

        out_found[first:stop], out_xy[first:stop], out_area[first:stop] = True, xy_in[first:stop], area_in[first:stop]
        source[first:stop] = FORWARD
        out_pixels = c_pixels.copy()
        # the extent of the pass's segment through each frame (the passes' own frame order: segments are
        # symmetric in time, so the backward pass's segments are found on its frames in time order as well)
        extent = np.zeros(T)
        for part in (slice(0, first), slice(first, T)):
            offset = part.start
            for a, b in _segments(c_found[part], c_pixels[part], gate):
                points = c_pixels[part][a:b]
                span = np.hypot(*(points.max(axis=0) - points.min(axis=0)))
                extent[offset + a:offset + b] = span
        for frames_out, last in ((range(stop, T), stop - 1), (range(first - 1, -1, -1), first)):
            position, size, size_in, held = c_pixels[last].copy(), c_area[last], c_area_in[last], None
            for k in frames_out:
                moving_away = c_found[k] and extent[k] >= backtrack.switch_extent * gate
                if not (c_found[k] and np.hypot(*(c_pixels[k] - position)) <= gate) and backtrack.hold \
                        and not (held is not None and moving_away):
                    if held is None:  # the pass let the hand go, or jumped away: hold it where it was
                        held = _Hold(backtrack, height, width)
                        held.start(grey_of(last), position, size)
                    at = held.follow(grey_of(k))
                    if at is not None:
                        out_found[k], out_xy[k], out_area[k], source[k] = True, held_to_input(at), size_in, HELD
                        out_pixels[k] = at
                        position = at
                        continue
                if c_found[k]:  # near, or the hand left the held patch: the pass's hand, wherever it is
                    out_found[k], out_xy[k], out_area[k], source[k] = True, c_xy[k], c_area_in[k], c_tag[k]
                    position, size, size_in, held, last = c_pixels[k].copy(), c_area[k], c_area_in[k], None, k
        face = final_state.face
        if backtrack.rest_refine and face is not None:
            colour = final_state.colour or tracker.colour
            hc = tracker.config
            chest = face.centre[1] + hc.body_drop * face.height
            half = int(np.ceil(face.width))
            rest = np.zeros(T, bool)
            for k in np.flatnonzero(out_found & (out_pixels[:, 1] > chest)):
                c, r = int(round(out_pixels[k, 0])), int(round(out_pixels[k, 1]))
                window = (slice(max(r - half, 0), r + half + 1), slice(max(c - half, 0), c + half + 1))
                moving = [float(np.mean(cv2.absdiff(grey_of(k)[window], grey_of(j)[window]) >= backtrack.motion_level))
                          for j in (k - 1, k + 1) if 0 <= j < T]
                rest[k] = bool(moving) and max(moving) <= backtrack.rest_motion
            for k in np.flatnonzero(rest & out_found):
                prob8 = colour.backproject_hsv(cv2.cvtColor(working[k], cv2.COLOR_RGB2HSV))
                at = _distal_end(prob8, out_pixels[k], face, hc.hand_length, hc.body_drop, backtrack)
                if at is not None:
                    out_xy[k] = held_to_input(at)
    return OfflineTrack(out_found, out_xy, out_area, source, segment, found, xy_in, area_in)
