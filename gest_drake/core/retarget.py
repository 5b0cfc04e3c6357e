"""Retargeting: the observed hand path (image frame) mapped onto the robot's workspace, along the camera's rays.

The robot stands where the person's right shoulder was (gest_drake.robot.kinematics.DEFAULT_ROBOT_BASE)
and is watched by the camera that filmed the person (X_WC, K). Each observed hand position becomes a
target on that camera's ray through the hand's pixel, so the robot's hand, once there, is seen exactly
where the person's hand was; only its distance along the ray is chosen:

    target_t = C + D_t R_WC K^-1 [u_t, v_t, 1]^T,      D_t = D_0 (A_ref / A_t)^(g / 2)

with C and R_WC the camera's position and orientation, (u_t, v_t) the hand's pixel (the inverse of
gest_drake.core.camera.project), D_t a depth along the optical axis, A_ref the median hand area over the
found frames, g the depth gain (``RetargetConfig.depth_gain``: the share of the change of log apparent
size that is a change of distance; the rest is the hand turning, e.g. the palm towards the camera or edge
on), and D_0 the depth at which the median ray passes closest to ``workspace_centre`` (robot base frame):
the hand is taken to be there at its median size. So a gesture is reproduced where it was made in the
picture (the automated observer's SNN grid and path descriptors see the same places), at the distance
the robot reaches comfortably; the robot moves by the person's motion times D_0 / (the person's hand
distance), whatever the camera's distance to the person.

A target farther than ``reach_fraction`` x robot reach from the shoulder (the base origin) is first moved
along its ray to the nearest depth within that sphere, which keeps it where the camera saw the hand; if
the ray misses the sphere, it takes the ray's point nearest the shoulder, pulled radially onto the
sphere. Frames where the hand was not found are filled by linear interpolation between the found
neighbours (edges held at the first / last found value).

Why g < 1: a hand is a flat ellipsoid (models/demonstrator.sdf: 4 x 9 x 17 cm), so turning it changes its
apparent area by up to a factor 4 at a fixed distance. Reading every change of size as distance (g = 1)
sent the robot's hand up to 1 m back for a palm turned edge on (fanning, the retracted phase of
closer/away): past the reach, behind its own forearm, where the camera loses the mitt. The planner
(gest_drake.imitation) reproduces the rest of the size change by turning the robot's mitt instead.

Before these rays, the image path was centred at the shoulder's projection by the nominal camera and
scaled by a fixed metres-per-pixel and the reach ratio; a take filmed from nearer, farther or higher then
put the robot's hand up to 10 px from where the person's had been, and the observer (issue 5) took 65% of
the fanning imitations for fanning against 91% along the rays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gest_drake.core.camera import unproject
from gest_drake.core.kinematics import check_pose
from gest_drake.errors import InvalidArgument


@dataclass
class RetargetConfig:
    """Robot numbers of the retargeting (see the module doc for the mapping).

    Attributes:
        robot_reach_m: the imitator's shoulder-to-end-effector reach, metres.
        workspace_centre: the point, robot base frame (origin at the shoulder; the robot faces -y, z up),
            metres, that the median camera ray passes closest to at the depth D_0 of the median hand size.
        reach_fraction: targets are kept within this fraction of ``robot_reach_m`` from the shoulder.
        depth_gain: the share of the change of log apparent hand size read as a change of distance.
    """

    # models/imitator_arm.sdf: upper arm 0.27 + forearm 0.25 + wrist to end effector 0.12.
    robot_reach_m: float = 0.64
    # In front of (-y) and below the shoulder, where a forward-raised arm with a bent elbow puts the hand
    # (0.32 m from the shoulder, clear of the arm's inner limit, ~0.2 m with the elbow fully bent).
    workspace_centre: tuple = (0.0, -0.25, -0.2)
    # Pull targets inside the reach, with a margin that keeps the arm off its straight-arm singularity.
    reach_fraction: float = 0.95
    # Ours, the papers do not map size to depth. Measured on the 48 training takes of the default dataset
    # (/tmp/ds_default, gestures 1-4) from the demonstrator's ground truth: the least-squares slope of
    # log(depth / median depth) on -log(sqrt(area / median area)) over all frames is 0.245 (per gesture:
    # greeting 0.44, fanning 0.16, rotating -0.04, closer/away 0.45). A single slope for all gestures
    # because the retargeting runs before, and independently of, the classifier's verdict.
    depth_gain: float = 0.25

    def validate(self) -> None:
        """Raises InvalidArgument if a field is out of range."""
        if not (np.isfinite(self.robot_reach_m) and self.robot_reach_m > 0.0):
            raise InvalidArgument("robot_reach_m", f"must be a positive length in metres, not {self.robot_reach_m!r}")
        centre = np.asarray(self.workspace_centre, dtype=float)
        if centre.shape != (3,) or not np.all(np.isfinite(centre)):
            raise InvalidArgument("workspace_centre", "must be 3 finite coordinates (metres, robot base frame)")
        if not (np.isfinite(self.depth_gain) and 0.0 <= self.depth_gain <= 1.0):
            raise InvalidArgument("depth_gain", f"must be in [0, 1], not {self.depth_gain!r}")
        if not (np.isfinite(self.reach_fraction) and 0.0 < self.reach_fraction <= 1.0):
            raise InvalidArgument("reach_fraction", f"must be in (0, 1], not {self.reach_fraction!r}")
        if np.linalg.norm(centre) > self.reach_fraction * self.robot_reach_m:
            raise InvalidArgument("workspace_centre", "must lie within reach_fraction x robot_reach_m of the shoulder")


@dataclass(frozen=True)
class RetargetedPath:
    """End-effector targets for the robot, one per video frame.

    Attributes:
        targets_base: (T, 3) targets in the robot base frame, metres.
        targets_world: (T, 3) the same targets in the world frame (X_WB applied).
        valid: (T,) True where the hand was observed; False where the target was interpolated or, if the
            hand was never found, set to the workspace centre.
        log_size: (T,) the observed hand's apparent size relative to its median, log(sqrt(A_t / A_ref)),
            all of it (the depth takes only ``depth_gain`` of it): what the planner asks the robot's hand
            to look like (gest_drake.imitation). Interpolated as the targets are; 0 if never found.
    """

    targets_base: np.ndarray
    targets_world: np.ndarray
    valid: np.ndarray
    log_size: np.ndarray

    @property
    def targets_with_size(self) -> np.ndarray:
        """(T, 4): ``targets_world`` and ``log_size`` side by side (gest_drake.imitation.plan_trajectory)."""
        return np.column_stack([self.targets_world, self.log_size])


def _check_path(centroid_px, area_px, found, image_size):
    found = np.asarray(found)
    if found.ndim != 1 or found.dtype != bool or found.size < 1:
        raise InvalidArgument("found", f"must be a boolean array of shape (T,), T >= 1, not {found.dtype} {found.shape}")
    num = found.size
    centroid = np.asarray(centroid_px, dtype=float)
    if centroid.shape != (num, 2):
        raise InvalidArgument("centroid_px", f"must have shape ({num}, 2), not {centroid.shape}")
    area = np.asarray(area_px, dtype=float)
    if area.shape != (num,):
        raise InvalidArgument("area_px", f"must have shape ({num},), not {area.shape}")
    if not np.all(np.isfinite(centroid[found])):
        raise InvalidArgument("centroid_px", "must be finite in every frame where the hand was found")
    if not np.all(np.isfinite(area[found]) & (area[found] > 0)):
        raise InvalidArgument("area_px", "must be finite and positive in every frame where the hand was found")
    try:
        width, height = (int(v) for v in image_size)
    except (TypeError, ValueError):
        raise InvalidArgument("image_size", f"must be (width, height) in pixels, not {image_size!r}") from None
    if width < 1 or height < 1:
        raise InvalidArgument("image_size", f"must be positive (width, height), not {image_size!r}")
    return centroid, area, found, width, height


def retarget_hand_path(centroid_px, area_px, found, image_size, K, X_WC, X_WB=None,
                       config: RetargetConfig | None = None) -> RetargetedPath:
    """Maps the observed hand path onto the robot's workspace along the camera's rays (see the module doc).

    Args:
        centroid_px: (T, 2) hand centroid per frame, image frame (x right, y up, origin at the image
            centre), pixels; ignored (may be NaN) where ``found`` is False.
        area_px: (T,) hand area per frame, pixels; positive where found.
        found: (T,) bool, whether the hand was found in the frame.
        image_size: (width, height) of the video, pixels.
        K: (3, 3) the camera's intrinsics (gest_drake.core.camera.intrinsics).
        X_WC: (4, 4) the camera's pose in the world (Drake's camera frame: X right, Y down, Z forward).
        X_WB: (4, 4) the robot base's pose in the world; None: identity (world = base frame).
        config: the robot numbers; None: :class:`RetargetConfig` defaults.

    Returns:
        A :class:`RetargetedPath` of T targets, all finite and within reach.
    """
    config = RetargetConfig() if config is None else config
    config.validate()
    centroid, area, found, width, height = _check_path(centroid_px, area_px, found, image_size)
    K = _check_intrinsics(K)
    X_WC = check_pose(X_WC, "X_WC")
    X = np.eye(4) if X_WB is None else check_pose(X_WB, "X_WB")
    shoulder = X[:3, 3]
    centre = X[:3, :3] @ np.asarray(config.workspace_centre, dtype=float) + shoulder  # world frame
    limit = config.reach_fraction * config.robot_reach_m
    num = found.size
    if not found.any():
        targets = np.broadcast_to(centre, (num, 3)).copy()
        log_size = np.zeros(num)
    else:
        seen = np.flatnonzero(found)
        # The rays in the camera frame, scaled to unit depth along the optical axis, then in the world.
        rays_camera = unproject(centroid[seen], K, width, height)
        rays = rays_camera @ X_WC[:3, :3].T
        camera = X_WC[:3, 3]
        median_ray = X_WC[:3, :3] @ np.median(rays_camera, axis=0)
        depth_0 = max(float(median_ray @ (centre - camera) / (median_ray @ median_ray)), 1e-3)
        depth = depth_0 * (np.median(area[seen]) / area[seen]) ** (0.5 * config.depth_gain)
        depth = _depth_within_reach(rays, depth, camera - shoulder, limit)
        points = camera + rays * depth[:, None]
        frames = np.arange(num)
        # np.interp holds the first / last found value beyond the ends: the "edges held" of the doc.
        targets = np.column_stack([np.interp(frames, seen, points[:, k]) for k in range(3)])
        log_size = np.interp(frames, seen, 0.5 * np.log(area[seen] / np.median(area[seen])))
    # Rays that miss the reach sphere (and interpolated points between clipped ones): radially onto it.
    offset = targets - shoulder
    radius = np.linalg.norm(offset, axis=1)
    too_far = radius > limit
    targets[too_far] = shoulder + offset[too_far] * (limit / radius[too_far])[:, None]
    base = (targets - X[:3, 3]) @ X[:3, :3]
    return RetargetedPath(targets_base=base, targets_world=targets, valid=found.copy(), log_size=log_size)


def _depth_within_reach(rays: np.ndarray, depth: np.ndarray, camera_from_shoulder: np.ndarray,
                        limit: float) -> np.ndarray:
    """Each depth moved to the nearest one whose point on its ray lies within ``limit`` of the shoulder;
    for a ray that misses that sphere, the depth of the ray's point nearest the shoulder."""
    # |c + D r|^2 = limit^2, c the camera seen from the shoulder: a D^2 + b D + e = 0.
    a = np.einsum("ij,ij->i", rays, rays)
    b = 2.0 * rays @ camera_from_shoulder
    e = camera_from_shoulder @ camera_from_shoulder - limit ** 2
    discriminant = b * b - 4.0 * a * e
    root = np.sqrt(np.maximum(discriminant, 0.0))
    near, far = (-b - root) / (2.0 * a), (-b + root) / (2.0 * a)
    return np.where(discriminant >= 0.0, np.clip(depth, near, far), -b / (2.0 * a))


def _check_intrinsics(K) -> np.ndarray:
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or not (K[0, 0] > 0 and K[1, 1] > 0):
        raise InvalidArgument("K", "must be a 3x3 camera intrinsic matrix with positive focal lengths")
    return K


# ----------------------------------------------------------------------------------------------------
# A known gesture's rhythm and shape, measured on a noisy hand path


@dataclass(frozen=True)
class PeriodicFit:
    """A hand path (or any per-frame signals) fitted by one periodic motion: the mean plus ``harmonics``
    harmonics of one fundamental frequency, by least squares on the inlier frames.

    Attributes:
        frequency_hz: the fundamental (cycles per second).
        harmonics: how many harmonics of it the fit has.
        fitted: (T, D) the fitted signals at every frame (gaps and outliers filled by the fit).
        inliers: (T,) the frames the fit was made on (found, and not rejected as outliers).
        explained: the share of the inliers' variance (about their mean) the fit explains, in [0, 1].
        coefficients: (1 + 2 harmonics, D): the mean, then cos of each harmonic, then sin of each.
        cycles: cycles of the fundamental over the T frames.
    """

    frequency_hz: float
    harmonics: int
    fitted: np.ndarray
    inliers: np.ndarray
    explained: float
    coefficients: np.ndarray
    cycles: float

    def at(self, times: np.ndarray, frequency_hz: float | None = None) -> np.ndarray:
        """(len(times), D) the fitted motion at ``times`` (s), performed at ``frequency_hz`` (default: its
        own): the same mean, harmonic amplitudes and phases at t = 0, another tempo."""
        frequency = self.frequency_hz if frequency_hz is None else float(frequency_hz)
        return _periodic_basis(np.asarray(times, float), frequency, self.harmonics) @ self.coefficients


def _periodic_basis(times: np.ndarray, frequency_hz: float, harmonics: int) -> np.ndarray:
    angle = 2.0 * np.pi * frequency_hz * times[:, None] * np.arange(1, harmonics + 1)[None, :]
    return np.column_stack([np.ones_like(times), np.cos(angle), np.sin(angle)])


def fit_periodic(values: np.ndarray, found: np.ndarray, fps: float, harmonics: int = 2,
                 rhythm_columns: tuple[int, ...] | None = None, min_cycles: float = 1.0,
                 max_frequency_hz: float = 3.0, outlier_threshold: float = 3.5,
                 iterations: int = 4) -> PeriodicFit:
    """Fits one periodic motion to per-frame signals measured with gaps and outliers (a real hand path).

    The fundamental is the frequency whose single sinusoid (fitted to each of ``rhythm_columns``) explains
    the most of their variance, searched on a grid of 1/8 cycle per take from ``min_cycles`` cycles per
    take up to ``max_frequency_hz`` (and a quarter of the frame rate). The mean and ``harmonics``
    harmonics of it are then fitted to every column by least squares. Frames whose residual (the norm
    over the columns) exceeds ``outlier_threshold`` robust standard deviations (1.4826 x the median
    absolute residual) are dropped and the search and fit repeated, ``iterations`` times at most: a
    tracker that jumps to the face or the other hand for a few frames does not bend the fit.

    Args:
        values: (T, D) signals, e.g. the hand's image position in body units; ignored where not ``found``.
        found: (T,) bool, the frames where the signals were measured.
        fps: frames per second.
        harmonics: >= 1.
        rhythm_columns: the columns the fundamental is searched on (default: all).

    Raises:
        InvalidArgument: malformed arrays, fewer than 2 (1 + 2 harmonics) found frames, a bad setting.
    """
    values = np.asarray(values, dtype=float)
    found = np.asarray(found)
    if values.ndim != 2 or values.shape[0] < 2 or values.shape[1] < 1:
        raise InvalidArgument("values", f"must be a (T, D) array with T >= 2, not shape {values.shape}")
    if found.shape != (values.shape[0],) or found.dtype != bool:
        raise InvalidArgument("found", f"must be a boolean array of shape ({values.shape[0]},)")
    if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)) or harmonics < 1:
        raise InvalidArgument("harmonics", f"must be an integer >= 1, not {harmonics!r}")
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidArgument("fps", f"must be positive, not {fps!r}")
    if not np.all(np.isfinite(values[found])):
        raise InvalidArgument("values", "must be finite where found")
    columns = list(range(values.shape[1])) if rhythm_columns is None else list(rhythm_columns)
    if not columns or any(not 0 <= c < values.shape[1] for c in columns):
        raise InvalidArgument("rhythm_columns", f"must name columns of values (0..{values.shape[1] - 1})")
    num = values.shape[0]
    needed = 2 * (1 + 2 * harmonics)
    if int(found.sum()) < needed:
        raise InvalidArgument("found", f"has {int(found.sum())} found frame(s); a periodic fit of {harmonics} "
                                       f"harmonic(s) needs {needed}")
    times = np.arange(num) / float(fps)
    duration = num / float(fps)
    highest = min(float(max_frequency_hz), 0.25 * float(fps) / harmonics)
    lowest = min(max(float(min_cycles), 0.5) / duration, highest)
    grid = np.arange(lowest, highest + 1e-9, 1.0 / (8.0 * duration))
    # Gross outliers first (a jump to the face, the other hand): beyond 3 robust standard deviations of
    # the found frames' median in any column (a sinusoid's points lie within about one).
    median = np.median(values[found], axis=0)
    spread = 1.4826 * np.median(np.abs(values[found] - median), axis=0)
    gross = np.any(np.abs(values - median) > 3.0 * np.maximum(spread, 1e-12), axis=1)
    inliers = found & ~gross if int((found & ~gross).sum()) >= needed else found.copy()
    for _ in range(max(1, int(iterations))):
        y = values[inliers][:, columns]
        t = times[inliers]
        centred = y - y.mean(axis=0)
        # the explained sum of squares of one sinusoid per candidate frequency (least squares with the mean)
        best, best_gain = grid[0], -np.inf
        for frequency in grid:
            basis = _periodic_basis(t, frequency, 1)
            solution, *_ = np.linalg.lstsq(basis, y, rcond=None)
            gain = float(np.sum(centred ** 2) - np.sum((y - basis @ solution) ** 2))
            if gain > best_gain:
                best, best_gain = frequency, gain
        basis = _periodic_basis(t, best, harmonics)
        coefficients, *_ = np.linalg.lstsq(basis, values[inliers], rcond=None)
        residual = np.linalg.norm(values - _periodic_basis(times, best, harmonics) @ coefficients, axis=1)
        scale = 1.4826 * float(np.median(residual[inliers]))
        keep = found & (residual <= outlier_threshold * max(scale, 1e-12))
        if int(keep.sum()) < needed or np.array_equal(keep, inliers):
            break
        inliers = keep
    fitted = _periodic_basis(times, best, harmonics) @ coefficients
    spread = float(np.sum((values[inliers] - values[inliers].mean(axis=0)) ** 2))
    unexplained = float(np.sum((values[inliers] - fitted[inliers]) ** 2))
    explained = 1.0 - unexplained / spread if spread > 0 else 0.0
    return PeriodicFit(float(best), int(harmonics), fitted, inliers, float(np.clip(explained, 0.0, 1.0)),
                       coefficients, float(best * duration))
