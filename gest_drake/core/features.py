"""What the learned stages see: per-frame features for the GRNN visuo-motor map and per-take features
for the SOM gesture classifier, for the ``paper`` and ``default`` presets (gest_drake.core.presets: a
preset with ``paper_features`` sees only the papers' features).

Everything is in the image frame (x right, y up, origin at the image centre) with lengths divided by
the image height, so a take seen at 160x120 and at 320x240 gives the same features.

Body and time units of the default preset's per-take features (issue 14): the path descriptors measure
lengths in body units, so the distance to the camera and the framing do not change them. The body unit is
the person's face: when the perception chain knows a face (``body`` rows, gest_drake.systems.perception:
the face box of gest_drake.core.face, kept between detections), lengths are divided by HAND_PER_FACE x
the mean face width over the frames where it is known, i.e. they are counted in nominal hand sizes
measured by the face (HAND_PER_FACE: the demonstrator's tracked hand size per face width, 0.67; the
real person of the shared clips has 0.77, see below). When no face is known (the papers' default
demonstrator, which has no face a cascade finds; a take filmed too far away) the unit is the tracked
hand's own mean size s = sqrt(area): the same unit (a nominal hand size) measured by the hand, and for a
video without a face exactly the features of earlier versions. The size variation std(s) / mean(s) stays
relative to the hand's own size (how much the hand grows, whatever the unit). Absolute positions are
not in the per-take features (the descriptors use the path's centred moments), so the face's centre is
not needed there; the GRNN's per-frame features stay in image units (Table 1). Times are per second
or per cycle of the motion's own rhythm, and the SNN steps on its own 30 Hz clock
(gest_drake.core.snn), so the frame rate does not change them (at the default 30 fps: per frame as
before). A step of the hand faster than MAX_HAND_SPEED is a jump of the tracker and breaks the path.

Per frame (GRNN input, seed 000 section 2.2.3):

- ``paper``: the Eq. 4 MHI histogram (36), as in the paper.
- ``default``: the histogram (36), the V1/MT direction distribution (12: the direction channels
  averaged over the receptive fields and summed over the speeds), the hand position (2) and size
  (sqrt(area), 1) and the hand's translational velocity (u0, v0 of theta, 2): 53 features. The MST
  pattern histogram of a 100-250 px hand is a weak cue of the arm's pose; where the hand is says most.

Per take (SOM input, seed 001 section 2.2):

- ``paper``: the SNN's pulse sums divided by the number of frames (25).
- ``default``: the pulse sums (25), the direction distribution of the whole take (12), the MST
  pattern-angle distribution (12) and five path descriptors: anisotropy (std x - std y) / mean(s),
  rotation (the mean signed angular step of the hand about the path's centre, in turns per cycle of
  the motion's strongest rhythm f below: radians per second / (2 pi f), positive counterclockwise), size
  variation std(s) / mean(s) and path extent sqrt(var x + var y) / mean(s) with s = sqrt(area), and the
  mean speed |dG| / mean(s) per cycle (per second / f); and the rhythm of the motion: the power
  spectrum of the centred hand path and size (x, y, s) at 0.2-3.0 Hz, summed in 6 bands and divided
  by the total, and the share of the power within 0.2 Hz of the strongest frequency (7). The four
  gestures are periodic with one rhythm; random motion spreads its power, so the rhythm features
  keep it away from every gesture's nodes (the "unidentified" column). 61 features.

The per-take features are computed from running sums (:class:`TakeSums`), so a Drake system can keep
them as a fixed-size state vector and classify a take while it plays; a whole take at once gives the
same sums (to rounding).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gest_drake.core.presets import PRESETS, Preset, preset_of
from gest_drake.core.snn import step_count
from gest_drake.errors import InvalidArgument

N_HISTOGRAM = 36
N_DIRECTIONS = 12
N_PULSES = 25
# Features per frame (GRNN) and per take (SOM) of each preset, by name.
FRAME_FEATURES = {p.name: N_HISTOGRAM if p.paper_features else N_HISTOGRAM + N_DIRECTIONS + 5 for p in PRESETS}
# The rhythm: frequencies (Hz) of the running Fourier sums, and the bands the spectrum is summed in.
SPECTRUM_HZ = np.round(np.arange(0.2, 3.0001, 0.1), 10)
N_BANDS = 6
_BAND_STARTS = np.linspace(0, len(SPECTRUM_HZ), N_BANDS + 1).astype(int)[:-1]
_PEAK_HALF_WIDTH = 2  # bins on each side of the strongest frequency (0.1 Hz apart)
N_RHYTHM = N_BANDS + 1
# Fastest hand motion (hand sizes sqrt(area) per second) the path descriptors take for motion (ours): the
# default dataset's tracked steps reach 26 (99.9th percentile), the tracker's jumps on real clips (from the
# other hand at rest to the gesturing one) 80-180.
MAX_HAND_SPEED = 40.0
# The tracked hand's size sqrt(area) per face width (the face box of gest_drake.core.face): the body unit's
# nominal ratio (module doc), the demonstrator's, because the fallback (no face found) is the demonstrator's
# case: the papers' takes and realistic takes filmed too far for the cascade. Measured as the median over
# takes of (median tracked hand size / median face width) on realistic demonstrator takes (--realism) with
# the face found and the hand tracked within one hand size on at least half of the frames: 0.67 on a
# 100-take 320x180 set with the whole-arm gestures (30 such takes, quartiles 0.61-0.77); 0.60 on 36 earlier
# takes (13 such). The shared real clips give 0.77 (20 clips, 0.63-0.86): the person's tracked hand is
# larger for his face than the demonstrator's; in face units the two are compared as bodies, in hand units
# they were not.
HAND_PER_FACE = 0.67
TAKE_FEATURES = {p.name: N_PULSES if p.paper_features else N_PULSES + 2 * N_DIRECTIONS + 5 + N_RHYTHM
                 for p in PRESETS}


def check_preset(preset: Preset | str) -> Preset:
    """The Preset of a name (or the Preset itself); InvalidArgument("preset") otherwise."""
    return preset_of(preset)


def direction_distribution(v1_mt: np.ndarray) -> np.ndarray:
    """(..., 3, 12, N) V1/MT responses -> (..., 12): mean over receptive fields, summed over speeds."""
    return np.asarray(v1_mt, dtype=float).mean(axis=-1).sum(axis=-2)


def angle_distribution(histogram: np.ndarray) -> np.ndarray:
    """(..., 36) speed-major Eq. 4 histograms -> (..., 12): summed over the 3 speeds."""
    histogram = np.asarray(histogram, dtype=float)
    return histogram.reshape(histogram.shape[:-1] + (3, N_DIRECTIONS)).sum(axis=-2)


def frame_features(preset: Preset | str, histogram: np.ndarray, direction: np.ndarray | None = None,
                   hand_state: np.ndarray | None = None, theta: np.ndarray | None = None,
                   image_height: int | None = None) -> np.ndarray:
    """GRNN input rows for T frames (or one frame, 1-D inputs).

    Args:
        preset: a Preset or its name (gest_drake.core.presets).
        histogram: (T, 36) Eq. 4 histograms.
        direction: (T, 12) direction distributions (:func:`direction_distribution`); default only.
        hand_state: (T, 4) [found, x, y, area] (image frame, px); default only.
        theta: (T, 6) affine flow [v0, vx, vy, u0, ux, uy] (px/frame); default only.
        image_height: pixels; default only.

    Returns:
        (T, FRAME_FEATURES[preset]) float64 (1-D for 1-D inputs).
    """
    preset = check_preset(preset)
    histogram = np.asarray(histogram, dtype=float)
    single = histogram.ndim == 1
    histogram = np.atleast_2d(histogram)
    if preset.paper_features:
        out = histogram
    else:
        if direction is None or hand_state is None or theta is None or not image_height:
            raise InvalidArgument("preset", f"{preset.name!r} needs direction, hand_state, theta and image_height")
        hand = np.atleast_2d(np.asarray(hand_state, dtype=float))
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        found = hand[:, :1] > 0.5
        position = np.where(found, hand[:, 1:3], 0.0) / image_height
        size = np.where(found, np.sqrt(np.maximum(hand[:, 3:4], 0.0)), 0.0) / image_height
        velocity = theta[:, [3, 0]] / image_height
        out = np.hstack([histogram, np.atleast_2d(direction), position, size, velocity])
    if not np.all(np.isfinite(out)):
        raise InvalidArgument("histogram", "and the other per-frame inputs must be finite")
    return out[0] if single else out


# Layout of the running sums (one flat vector, so a Drake system can hold it as discrete state).
_FIELDS = (
    ("frames", 1), ("found", 1), ("sum_xy", 2), ("sum_sq", 3), ("sum_s", 1), ("sum_s2", 1),
    ("pairs", 1), ("sum_cross", 1), ("sum_from", 2), ("sum_to", 2), ("sum_step", 1),
    ("direction", N_DIRECTIONS), ("angles", N_DIRECTIONS), ("pulses", N_PULSES), ("last", 4), ("fps", 1),
    # Running Fourier sums over found frames: sum of (x, y, s) e^{-i w t} and of e^{-i w t}, re and im.
    ("fourier_re", 4 * len(SPECTRUM_HZ)), ("fourier_im", 4 * len(SPECTRUM_HZ)),
    # The person's face: frames where it is known, the sum of its width (image heights) over them.
    ("face_frames", 1), ("sum_face", 1),
)
_SLICES = {}
_offset = 0
for _name, _size in _FIELDS:
    _SLICES[_name] = slice(_offset, _offset + _size)
    _offset += _size
TAKE_SUMS_SIZE = _offset


@dataclass(frozen=True)
class TakeSums:
    """Running sums of one take (see the module doc); ``vector`` is their flat layout."""

    vector: np.ndarray

    @classmethod
    def empty(cls) -> "TakeSums":
        return cls(np.zeros(TAKE_SUMS_SIZE))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.vector[_SLICES[name]]

    def add(self, hand_state: np.ndarray, direction: np.ndarray, angles: np.ndarray, pulses: np.ndarray,
            image_height: int, fps: float, body: np.ndarray | None = None) -> "TakeSums":
        """Adds T frames (rows; 1-D inputs are one frame) and returns the new sums.

        Args:
            hand_state: (T, 4) [found, x, y, area] (image frame, px).
            direction: (T, 12) V1/MT direction distributions; angles: (T, 12) MST angle distributions
                (:func:`angle_distribution` of the Eq. 4 histogram); pulses: (T, 25) SNN pulses.
            image_height: pixels (lengths are divided by it).
            fps: frame rate (the rhythm features are in Hz); frame j of the take is at time j / fps.
            body: (T, 5) the person's face per frame [found, x, y, width, height] (input px; the perception
                chain's ``body``), or None: no face known (the body unit is then the hand's size).
        """
        hand = np.atleast_2d(np.asarray(hand_state, dtype=float))
        direction, angles, pulses = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (direction, angles, pulses))
        if not all(np.all(np.isfinite(a)) for a in (hand, direction, angles, pulses)):
            raise InvalidArgument("hand_state", "and the other per-frame inputs must be finite")
        v = self.vector.copy()
        if body is not None:
            body = np.asarray(body, dtype=float).reshape(-1, 5)
            if len(body) != len(hand):
                raise InvalidArgument("body", f"must have one row per frame ({len(hand)}), not {len(body)}")
            known = body[:, 0] > 0.5
            widths = body[known, 3]
            if not np.all(np.isfinite(widths)) or np.any(widths <= 0):
                raise InvalidArgument("body", "face widths must be finite and positive where the face is found")
            v[_SLICES["face_frames"]] += known.sum()
            v[_SLICES["sum_face"]] += widths.sum() / image_height
        found = hand[:, 0] > 0.5
        first_frame = self["frames"][0]
        xy = hand[found, 1:3] / image_height
        s = np.sqrt(np.maximum(hand[found, 3], 0.0)) / image_height
        v[_SLICES["frames"]] += len(hand)
        v[_SLICES["found"]] += found.sum()
        v[_SLICES["sum_xy"]] += xy.sum(axis=0)
        v[_SLICES["sum_sq"]] += [(xy[:, 0] ** 2).sum(), (xy[:, 1] ** 2).sum(), (xy[:, 0] * xy[:, 1]).sum()]
        v[_SLICES["sum_s"]] += s.sum()
        v[_SLICES["sum_s2"]] += (s ** 2).sum()
        # Consecutive found frames (the first pairs with the last found frame of the previous call).
        last = self["last"]
        chain = np.vstack([last[None, :2], xy]) if last[2] > 0.5 else xy
        chain_s = np.concatenate([last[3:4], s]) if last[2] > 0.5 else s
        if len(chain) >= 2:
            a, b = chain[:-1], chain[1:]
            # A step faster than MAX_HAND_SPEED is the tracker jumping (to the other hand, off the face), not
            # the hand moving: it breaks the chain like a missed detection.
            moving = np.hypot(*(b - a).T) * float(fps) <= MAX_HAND_SPEED * chain_s[1:]
            a, b = a[moving], b[moving]
            v[_SLICES["pairs"]] += len(a)
            v[_SLICES["sum_cross"]] += (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()
            v[_SLICES["sum_from"]] += a.sum(axis=0)
            v[_SLICES["sum_to"]] += b.sum(axis=0)
            v[_SLICES["sum_step"]] += np.hypot(*(b - a).T).sum()
        if len(xy):
            v[_SLICES["last"]] = [xy[-1, 0], xy[-1, 1], 1.0, s[-1]]
        if len(xy):
            times = (first_frame + np.flatnonzero(found)) / float(fps)
            phase = -2.0 * np.pi * SPECTRUM_HZ[:, None] * times[None, :]          # (F, n)
            signals = np.vstack([xy.T, s[None, :], np.ones((1, len(s)))])           # (4, n)
            v[_SLICES["fourier_re"]] += (np.cos(phase)[None] * signals[:, None, :]).sum(axis=2).reshape(-1)
            v[_SLICES["fourier_im"]] += (np.sin(phase)[None] * signals[:, None, :]).sum(axis=2).reshape(-1)
        v[_SLICES["direction"]] += direction.sum(axis=0)
        v[_SLICES["angles"]] += angles.sum(axis=0)
        v[_SLICES["pulses"]] += pulses.sum(axis=0)
        v[_SLICES["fps"]] = float(fps)
        return TakeSums(v)

    def features(self, preset: Preset | str) -> np.ndarray:
        """The SOM input of the take so far (module doc), float64, never NaN."""
        preset = check_preset(preset)
        frames = max(self["frames"][0], 1.0)
        if preset.snn_clock_hz is None or self["fps"][0] <= 0:
            pulses = self["pulses"] / frames
        else:  # per step of the network's clock (gest_drake.core.snn): at 30 fps a step is a frame
            pulses = self["pulses"] / max(step_count(int(frames), self["fps"][0], preset.snn_clock_hz), 1)
        if preset.paper_features:
            return pulses
        return np.concatenate([pulses, _distribution(self["direction"]), _distribution(self["angles"]),
                               self._path_descriptors(), self._rhythm()])

    def _power(self) -> np.ndarray | None:
        """Power spectrum (at SPECTRUM_HZ) of the centred hand path and size, or None (too few frames or no
        motion)."""
        n = self["found"][0]
        if n < 2:
            return None
        sums = (self["fourier_re"] + 1j * self["fourier_im"]).reshape(4, len(SPECTRUM_HZ))
        means = np.concatenate([self["sum_xy"], self["sum_s"]]) / n
        # Fourier sums of the centred signals: sum (x - mean) e = sum x e - mean sum e.
        centred = sums[:3] - means[:, None] * sums[3][None, :]
        power = (np.abs(centred) ** 2).sum(axis=0)
        return power if power.sum() > 1e-18 else None

    def _rhythm(self) -> np.ndarray:
        power = self._power()
        if power is None:
            return np.zeros(N_RHYTHM)
        total = power.sum()
        peak = int(np.argmax(power))
        share = power[max(peak - _PEAK_HALF_WIDTH, 0): peak + _PEAK_HALF_WIDTH + 1].sum() / total
        return np.concatenate([np.add.reduceat(power, _BAND_STARTS) / total, [share]])

    def _cycle_hz(self) -> float:
        """The motion's strongest rhythm (Hz; the spectrum's peak), 1 Hz when there is none."""
        power = self._power()
        return 1.0 if power is None else float(SPECTRUM_HZ[int(np.argmax(power))])

    def face_width(self) -> float:
        """The person's mean face width over the frames where it is known (image heights), 0 if never."""
        frames = self["face_frames"][0]
        return float(self["sum_face"][0] / frames) if frames > 0 else 0.0

    def body_unit(self) -> tuple[float, str]:
        """(the body unit in image heights, "face" | "hand" | "none"): the face's mean width when a face is
        known; else the hand's mean size / HAND_PER_FACE (the face width that hand implies); 0 and "none"
        with neither. The path descriptors count lengths in HAND_PER_FACE of this unit (module doc)."""
        face = self.face_width()
        if face > 0:
            return face, "face"
        n = self["found"][0]
        if n > 0 and self["sum_s"][0] > 0:
            return float(self["sum_s"][0] / n / HAND_PER_FACE), "hand"
        return 0.0, "none"

    def _path_descriptors(self) -> np.ndarray:
        n = self["found"][0]
        if n < 2:
            return np.zeros(5)
        mean = self["sum_xy"] / n
        sxx, syy, _ = self["sum_sq"] / n
        var_x, var_y = max(sxx - mean[0] ** 2, 0.0), max(syy - mean[1] ** 2, 0.0)
        tiny = 1e-12
        pairs = self["pairs"][0]
        rotation = 0.0
        if pairs > 0 and var_x + var_y > tiny:
            # sum cross(a - m, b - m) = sum cross(a, b) - cross(m, sum b) - cross(sum a, m)
            sum_a, sum_b = self["sum_from"], self["sum_to"]
            centred = (self["sum_cross"][0] - (mean[0] * sum_b[1] - mean[1] * sum_b[0])
                       - (sum_a[0] * mean[1] - sum_a[1] * mean[0]))
            rotation = centred / (pairs * (var_x + var_y))
        # Per cycle of the motion's rhythm, not per frame: consecutive found frames are 1 / fps apart, and
        # a cycle lasts 1 / f (f: the spectrum's peak). Real people circle at 0.3-0.6 Hz, the demonstrator
        # at 0.6-1.2: per second their rotations differ by 2x, per cycle both make about a turn.
        fps, cycle_hz = self["fps"][0], self._cycle_hz()
        rotation = rotation * fps / (2.0 * np.pi * cycle_hz)
        mean_s = self["sum_s"][0] / n
        var_s = self["sum_s2"][0] / n - mean_s ** 2
        # E[s^2] - E[s]^2 cancels to rounding noise (~1e-16 mean^2) for a constant size: call that zero.
        var_s = var_s if var_s > 1e-12 * mean_s ** 2 else 0.0
        if mean_s <= tiny:
            return np.array([0.0, rotation, 0.0, 0.0, 0.0])
        step = self["sum_step"][0] / pairs * fps / cycle_hz if pairs else 0.0
        # The length unit: a nominal hand size, HAND_PER_FACE face widths when the face is known, else the
        # tracked hand's own mean size (exactly the earlier versions' unit: a take without a face keeps its
        # features bit for bit).
        face = self.face_width()
        unit = HAND_PER_FACE * face if face > 0 else mean_s
        # Anisotropy in body units, not the scale-free log(std x / std y) of earlier versions: that ratio of
        # two tiny spreads is noise for a hand that hardly moves across the image (closer/away: its
        # standard deviation over the default dataset's training takes was 0.85, fanning's 0.26), and it
        # put closer/away takes filmed from above beside fanning.
        anisotropy = (np.sqrt(var_x) - np.sqrt(var_y)) / unit
        return np.array([anisotropy, rotation, np.sqrt(var_s) / mean_s, np.sqrt(var_x + var_y) / unit,
                         step / unit])


def _distribution(sums: np.ndarray) -> np.ndarray:
    total = sums.sum()
    return sums / total if total > 0 else np.zeros_like(sums)


def take_features(preset: Preset | str, hand_state: np.ndarray, direction: np.ndarray, histogram: np.ndarray,
                  pulses: np.ndarray, image_height: int, fps: float, body: np.ndarray | None = None) -> np.ndarray:
    """The SOM input of a whole take at once (same as adding its frames one by one to a TakeSums);
    ``body``: the face per frame (T x 5, TakeSums.add), None for none."""
    return TakeSums.empty().add(hand_state, direction, angle_distribution(histogram), pulses,
                                image_height, fps, body).features(preset)


def running_take_features(preset: Preset | str, hand_state: np.ndarray, direction: np.ndarray, histogram: np.ndarray,
                          pulses: np.ndarray, image_height: int, fps: float,
                          body: np.ndarray | None = None) -> np.ndarray:
    """(T, TAKE_FEATURES[preset]) the SOM input after frames 0..k, for every frame k: what a classifier
    watching the take (gest_drake.systems.recognition.GestureClassifier) knows once it has seen frame k.
    Row T - 1 equals :func:`take_features` of the whole take."""
    hand_state = np.atleast_2d(np.asarray(hand_state, dtype=float))
    angles = angle_distribution(histogram)
    if body is not None:
        body = np.asarray(body, dtype=float).reshape(-1, 5)
    sums, rows = TakeSums.empty(), []
    for k in range(len(hand_state)):  # a running sum: each frame adds to the previous frames' sums
        sums = sums.add(hand_state[k:k + 1], direction[k:k + 1], angles[k:k + 1], pulses[k:k + 1],
                        image_height, fps, None if body is None else body[k:k + 1])
        rows.append(sums.features(preset))
    return np.array(rows).reshape(len(hand_state), TAKE_FEATURES[check_preset(preset).name])


# Total weight of each group of per-take features (pulse sums, direction distribution, MST angle
# distribution, path descriptors, rhythm). The path descriptors count twice: they say what shape the
# motion has. Chosen by leave-one-take-out cross-validation on the default dataset's 48 training takes
# (SOM seeds 0-2), with the anisotropy above: closer/away 83 -> 94% recognised, greeting 97 -> 100%,
# fanning 100 -> 97%, rotating 81 -> 83%.
# Format 5 (issue 14, real people): the pulse sums weigh half (they say where in the image the hand is,
# which the framing decides: alone they recognise 0.5 of the 8 labelled real clips, the path descriptors
# alone 4.0), and the rotation counts twice within the path descriptors (the one descriptor that tells a
# counterclockwise circle from a clockwise one and from a sweep; the others are lengths). Chosen on the
# shared real clips with the realistic training set of README "Recognition of the shared real clips" (a
# committee of 15 SOMs, seeds 0-2, synthetic-only / leave-one-condition-out recognised and unidentified
# on average): as before 6.0 / 9.8 and 7.0 / 11.2; rotation x2 7.3 / 8.7 and 8.0 / 11.3; both 7.0 / 10.3
# and 8.0 / 11.0. The papers' dataset's validation takes: README "Results".
_GROUP_WEIGHTS = ((N_PULSES, 0.5), (N_DIRECTIONS, 1.0), (N_DIRECTIONS, 1.0), (5, 2.0), (N_RHYTHM, 1.0))
_ROTATION = N_PULSES + 2 * N_DIRECTIONS + 1  # index of the rotation among the take features
_ROTATION_WEIGHT = 2.0


def take_feature_weights(preset: Preset | str) -> np.ndarray | None:
    """Weights of the SOM's standardised features: a group of n features with total weight g
    (_GROUP_WEIGHTS) weighs g / sqrt(n) per feature, so the 25 pulse sums do not outvote the 5 path
    descriptors, and the rotation _ROTATION_WEIGHT times that. None (all equal) for the paper preset."""
    if check_preset(preset).paper_features:
        return None
    weights = np.concatenate([np.full(n, weight / np.sqrt(n)) for n, weight in _GROUP_WEIGHTS])
    weights[_ROTATION] *= _ROTATION_WEIGHT
    return weights


# The GRNN's joint angles are smoothed over time before they drive the arm: an exponential moving
# average y_k = a q_k + (1 - a) y_{k-1}, y_0 = q_0, with a = the preset's visuomotor_smoothing
# (gest_drake.core.presets: the paper's drives the arm with the raw per-frame output, a = 1).
VISUOMOTOR_SMOOTHING = {p.name: p.visuomotor_smoothing for p in PRESETS}


def smooth_joint_angles(q: np.ndarray, alpha: float) -> np.ndarray:
    """The exponential moving average above over T x 6 joint angles (scipy.signal.lfilter), causal."""
    from scipy.signal import lfilter

    q = np.asarray(q, dtype=float)
    if not 0.0 < alpha <= 1.0:
        raise InvalidArgument("alpha", f"must be in (0, 1], not {alpha!r}")
    if alpha == 1.0 or len(q) == 0:
        return q.copy()
    return lfilter([alpha], [1.0, alpha - 1.0], q, axis=0, zi=(1.0 - alpha) * q[:1])[0]
