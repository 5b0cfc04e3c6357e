"""Retargeting: the observed hand path (image frame) mapped onto the robot's workspace, at the robot's scale.

The camera looks along world +y at the person, who faces -y; the robot stands at the person's right
shoulder facing -y too (gest_drake.robot.kinematics.DEFAULT_ROBOT_BASE). So, with s the scale factor below:

    image x (right)        -> robot +x:  dx = s * (x_t - median x) * m_per_px
    image y (up)           -> robot +z:  dz = s * (y_t - median y) * m_per_px
    hand closer (bigger)   -> robot -y:  dy = s * (d_t - d_0),   d_t = d_0 (A_ref / A_t)^(g / 2)

with d_0 the nominal person distance, A_ref the median hand area over the found frames (the hand is taken
to be at d_0 at its median size: apparent area falls with the square of distance), g the depth gain
(``RetargetConfig.depth_gain``: the share of the change of log apparent size that is a change of
distance; the rest is the hand turning, e.g. the palm towards the camera or edge on), m_per_px = d_0 /
focal_px the size of a pixel at d_0, and s = robot_reach / human_reach, so that the human's arm span maps
onto the robot's. The path is centred on its median image position and placed at ``workspace_centre``
(robot base frame). Frames where the hand was not found are filled by linear interpolation between the
found neighbours (edges held at the first / last found value); targets farther than ``reach_fraction`` x
robot reach from the shoulder (the base origin) are pulled radially onto that sphere.

Why g < 1: a hand is a flat ellipsoid (models/demonstrator.sdf: 4 x 9 x 17 cm), so turning it changes its
apparent area by up to a factor 4 at a fixed distance. Reading every change of size as distance (g = 1)
sent the robot's hand up to 1 m back for a palm turned edge on (fanning, the retracted phase of
closer/away): past the reach, behind its own forearm, where the camera loses the mitt. The planner
(gest_drake.imitation) reproduces the rest of the size change by turning the robot's mitt instead.

Lateral motion uses the nominal distance, not d_t: the area is the noisiest measurement of the
segmentation, and letting it scale x and z as well would turn area noise into lateral jitter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gest_drake.core.kinematics import check_pose
from gest_drake.errors import InvalidArgument


@dataclass
class RetargetConfig:
    """Camera, person and robot numbers of the retargeting (see the module doc for the mapping).

    Attributes:
        fov_y_deg: vertical field of view of the (nominal) camera, degrees.
        nominal_distance_m: distance from the camera to the person's hand at its median size, metres.
        human_reach_m: the demonstrator's shoulder-to-hand reach, metres.
        robot_reach_m: the imitator's shoulder-to-end-effector reach, metres.
        workspace_centre: where the path's median lands, robot base frame (origin at the shoulder; the
            robot faces -y, z up), metres.
        reach_fraction: targets are kept within this fraction of ``robot_reach_m`` from the shoulder.
    """

    # = gest_drake.demonstrator.take.FOV_Y_DEG (the simulated camera), copied so the core does not
    # depend on the demonstrator; a real camera's FOV goes here.
    fov_y_deg: float = 45.0
    # The simulated camera's default distance (gest_drake.demonstrator.take.TakeSpec.camera_distance).
    nominal_distance_m: float = 1.6
    # models/demonstrator.sdf: upper arm 0.30 + forearm 0.26 + half the 0.17 m hand (0.085, the
    # centroid the segmentation sees) = 0.645, plus the shoulder girdle's play, rounded up: 0.73.
    human_reach_m: float = 0.73
    # models/imitator_arm.sdf: upper arm 0.27 + forearm 0.25 + wrist to end effector 0.12.
    robot_reach_m: float = 0.64
    # In front of (-y) and below the shoulder, where a forward-raised arm with a bent elbow puts the hand.
    # At the nominal camera (160 x 120, 45 deg: focal 144.9 px, 1.104 cm per px at 1.6 m, scale 0.877)
    # a 30 px radius hand circle becomes a 0.29 m circle in the x-z plane; about this centre (0.32 m
    # from the shoulder) it stays between 0.27 and 0.55 m from the shoulder: inside 0.95 x 0.64 = 0.61,
    # and clear of the arm's inner limit (~0.2 m with the elbow fully bent). tests/test_ik.py checks
    # that Drake IK reaches such a circle everywhere.
    workspace_centre: tuple = (0.0, -0.25, -0.2)
    # Pull targets inside the reach, with a margin that keeps the arm off its straight-arm singularity.
    reach_fraction: float = 0.95
    # Share of the change of log apparent hand size read as a change of distance (module doc; ours, the
    # papers do not map size to depth). Measured on the 48 training takes of the default dataset
    # (/tmp/ds_default, gestures 1-4) from the demonstrator's ground truth: the least-squares slope of
    # log(depth / median depth) on -log(sqrt(area / median area)) over all frames is 0.245 (per gesture:
    # greeting 0.44, fanning 0.16, rotating -0.04, closer/away 0.45). A single slope for all gestures
    # because the retargeting runs before, and independently of, the classifier's verdict.
    depth_gain: float = 0.25
    # Where the person's shoulder appears, image frame divided by the image height (x, y), or None.
    # None: the path is centred on its median and placed at workspace_centre (shape only). Given: image
    # x and y are measured from the shoulder, so the robot's hand lands where the person's did relative
    # to the shoulder (scaled by the reach ratio): where a gesture is made is part of the gesture, and a
    # classifier trained on people (the automated observer) sees it.
    shoulder_image: tuple | None = None

    def validate(self) -> None:
        """Raises InvalidArgument if a field is out of range."""
        if not (np.isfinite(self.fov_y_deg) and 0.0 < self.fov_y_deg < 180.0):
            raise InvalidArgument("fov_y_deg", f"must be between 0 and 180 degrees, not {self.fov_y_deg!r}")
        for name in ("nominal_distance_m", "human_reach_m", "robot_reach_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise InvalidArgument(name, f"must be a positive length in metres, not {value!r}")
        centre = np.asarray(self.workspace_centre, dtype=float)
        if centre.shape != (3,) or not np.all(np.isfinite(centre)):
            raise InvalidArgument("workspace_centre", "must be 3 finite coordinates (metres, robot base frame)")
        if not (np.isfinite(self.depth_gain) and 0.0 <= self.depth_gain <= 1.0):
            raise InvalidArgument("depth_gain", f"must be in [0, 1], not {self.depth_gain!r}")
        if not (np.isfinite(self.reach_fraction) and 0.0 < self.reach_fraction <= 1.0):
            raise InvalidArgument("reach_fraction", f"must be in (0, 1], not {self.reach_fraction!r}")
        if self.shoulder_image is not None:
            shoulder = np.asarray(self.shoulder_image, dtype=float)
            if shoulder.shape != (2,) or not np.all(np.isfinite(shoulder)):
                raise InvalidArgument("shoulder_image", "must be None or 2 finite numbers (x, y divided by the "
                                                        "image height)")
        if np.linalg.norm(centre) > self.reach_fraction * self.robot_reach_m:
            raise InvalidArgument("workspace_centre", "must lie within reach_fraction x robot_reach_m of the shoulder")

    @property
    def scale(self) -> float:
        """Robot metres per human metre."""
        return self.robot_reach_m / self.human_reach_m

    def metres_per_pixel(self, image_height: int) -> float:
        """Human-side metres per pixel at the nominal distance: d_0 / focal, focal = (h / 2) / tan(fov / 2)."""
        focal = image_height / 2.0 / np.tan(np.deg2rad(self.fov_y_deg) / 2.0)
        return self.nominal_distance_m / focal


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
    return centroid, area, found, height


def retarget_hand_path(centroid_px, area_px, found, image_size, X_WB=None,
                       config: RetargetConfig | None = None) -> RetargetedPath:
    """Maps the observed hand path onto the robot's workspace, scaled to its reach (see the module doc).

    Args:
        centroid_px: (T, 2) hand centroid per frame, image frame (x right, y up, origin at the image
            centre), pixels; ignored (may be NaN) where ``found`` is False.
        area_px: (T,) hand area per frame, pixels; positive where found.
        found: (T,) bool, whether the hand was found in the frame.
        image_size: (width, height) of the video, pixels.
        X_WB: (4, 4) the robot base's pose in the world; None: identity (world = base frame).
        config: the camera / person / robot numbers; None: :class:`RetargetConfig` defaults.

    Returns:
        A :class:`RetargetedPath` of T targets, all finite and within reach.
    """
    config = RetargetConfig() if config is None else config
    config.validate()
    centroid, area, found, height = _check_path(centroid_px, area_px, found, image_size)
    X = np.eye(4) if X_WB is None else check_pose(X_WB, "X_WB")
    centre = np.asarray(config.workspace_centre, dtype=float)
    num = found.size
    if not found.any():
        targets = np.broadcast_to(centre, (num, 3)).copy()
        log_size = np.zeros(num)
    else:
        seen = np.flatnonzero(found)
        xy = centroid[seen]
        metres = config.scale * config.metres_per_pixel(height)
        distance = config.nominal_distance_m * (np.median(area[seen]) / area[seen]) ** (0.5 * config.depth_gain)
        if config.shoulder_image is None:
            origin, base = np.median(xy, axis=0), centre
        else:  # measured from the shoulder, which is the robot's base origin
            origin, base = np.asarray(config.shoulder_image, dtype=float) * height, np.array([0.0, centre[1], 0.0])
        offsets = np.column_stack([
            (xy[:, 0] - origin[0]) * metres,  # image x -> +x
            (distance - config.nominal_distance_m) * config.scale,  # closer to the camera -> -y
            (xy[:, 1] - origin[1]) * metres,  # image y -> +z
        ])
        frames = np.arange(num)
        # np.interp holds the first / last found value beyond the ends: the "edges held" of the doc.
        targets = base + np.column_stack([np.interp(frames, seen, offsets[:, k]) for k in range(3)])
        log_size = np.interp(frames, seen, 0.5 * np.log(area[seen] / np.median(area[seen])))
    limit = config.reach_fraction * config.robot_reach_m
    radius = np.linalg.norm(targets, axis=1)
    too_far = radius > limit
    targets[too_far] *= (limit / radius[too_far])[:, None]
    world = targets @ X[:3, :3].T + X[:3, 3]
    return RetargetedPath(targets_base=targets, targets_world=world, valid=found.copy(), log_size=log_size)
