"""Hand segmentation: HSV colour extraction and SSGA-1 flexible-template tracking (seed 001, section 2.1).

Per frame (numpy/OpenCV only, no pydrake):

1. Colour. The RGB frame goes to HSV (``cv2.cvtColor``) and a :class:`ColourModel` (a 3-D
   hue/saturation/value look-up table, applied by ``cv2.calcBackProject``) gives every pixel the
   probability ``p`` of having the target colour: skin by default (light to dark), or the paper's blue
   glove. ``ColourModel.calibrate`` fits the table from frames with known hand pixels.
2. Motion. The absolute difference of consecutive grey frames, graded (0 below ``motion_threshold``
   grey levels, 1 from ``motion_full``) and dilated, feeds a motion energy ``E`` that decays by
   ``motion_decay`` per frame. Target pixels are weighted by motion,
   ``w = p * (still_weight + (1 - still_weight) * E)``, so a moving hand beats a still face or a still
   other hand of the same colour; while a track exists, ``w`` is also multiplied by a Gaussian prior
   around the previous estimate.
3. SSGA-1. A steady-state GA over flexible templates (chromosome below) maximises Eq. 1,
   ``f = C_target - eta * C_other``, with ``C_target`` the sum of ``w`` and ``C_other`` the number of
   non-target pixels (``1 - p``) inside the template. Elitist crossover, adaptive mutation, delete least
   fitness (Table 1). The population is warm-started from the previous frame's; part of it is re-seeded
   on the blobs of moving target-colour pixels (connected components at half resolution)
   so the hand is re-acquired when it re-enters the view.
4. Output. Inside the best template (grown by ``mask_margin``), the colour probability is refined by a
   guided filter (He et al. 2013) whose guide is the grey image: JPEG/MJPEG video keeps luminance at full
   resolution but halves the chroma (4:2:0), so the hue, hence ``p``, is smeared over the hand's
   silhouette; the filter re-draws ``p``'s edge along the luminance edge. The guide is the grey level's
   contrast to the window's background level (median grey of its pixels outside the template), since a lit hand is
   brighter than the wall but its shaded rim darker. Contrasted rim pixels touching the mask join it when
   their chroma is skin-ish or they are too dark for chroma to mean anything. The hand mask is the refined
   probability above ``mask_threshold`` plus that rim, its largest connected part (and parts at least
   ``min_part_fraction`` of it). The centroid is the mask's centroid in the image frame (x right, y up,
   origin at the image centre, ``gest_drake.core.camera``).
5. Found. A mask counts only with colour and motion evidence: at least ``min_area_frac`` of the image
   and, inside it, a mean motion energy of ``acquire_motion`` to start a track and ``keep_motion`` to keep
   one; a still scene therefore loses the track within about ``log(keep_motion) / log(motion_decay)``
   frames (9 at the defaults).
Chromosome (10 genes, Table 1): ``[u, v, r_0, ..., r_7]``: the template's centre in pixel column/row
coordinates and 8 radii (pixels) of a star-shaped polygon at angles ``k * 45`` degrees
(counterclockwise on screen from the +x axis); the radius between two genes is interpolated linearly in
angle. A template is evaluated by polar quadrature: the weight map is sampled at ``n_rays`` directions
x ``n_radii`` radii around each candidate's centre, each sample weighted by its area element times the
fraction of its radial cell inside ``R(theta)``. The whole batch of candidates is evaluated at once.

Steady-state schedule: each GA step makes ``batch`` offspring and replaces the ``batch`` least fit
members of the population (delete least fitness, as the paper's one-at-a-time replacement but
vectorised); ``steps * batch = evaluations`` (5 x 60) = 300 new evaluations per frame (Table 1). The
carried-over population is re-scored on the new frame first (not counted in the 300). The random
numbers of a frame's 5 steps are drawn at once.

State lives in :class:`TrackerState` (explicit, immutable use), so a Drake LeafSystem can keep it in its
context; :meth:`HandTracker.step` is pure and draws its randomness from
``np.random.default_rng(np.random.SeedSequence([seed, frame_index]))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from gest_drake.core.camera import pixel_to_image
from gest_drake.core.colour import ColourModel, check_frame
from gest_drake.core.face import FaceBox, FaceDetector
from gest_drake.core.opencv_threads import one_thread, single_threaded
from gest_drake.errors import InvalidArgument

N_RADII_GENES = 8
CHROMOSOME_LENGTH = 2 + N_RADII_GENES


@dataclass(frozen=True)
class HandConfig:
    """Parameters of hand segmentation. Table 1 / section 2.1 of seed 001 where cited; the rest are ours.

    Attributes are documented inline; set fields by keyword (unknown keywords raise, as dataclasses do).
    """

    # --- SSGA-1, seed 001 Table 1 and section 2.1 ---
    chromosome_length: int = CHROMOSOME_LENGTH  # seed 001 Table 1: 10 (centre u, v + 8 radii)
    population: int = 120  # seed 001 Table 1: population size 120
    evaluations: int = 300  # seed 001 Table 1: 300 evaluations (per frame)
    crossover_rate: float = 0.2  # seed 001 Table 1: crossover rate 0.2 (elitist crossover, sec. 2.1)
    mutation_rate: float = 1.0  # seed 001 Table 1: mutation rate 1.0 (adaptive mutation, sec. 2.1)
    # seed 001 Eq. 1: f = C_target - eta * C_other; eta is not given in the paper. 0.7 makes a pixel that
    # is target colour with probability above 1 / (1 + eta) = 0.59 worth including.
    eta: float = 0.7
    batch: int = 60  # ours: offspring per steady-state step; they replace the `batch` least fit
    # --- template geometry (ours) ---
    min_radius_frac: float = 0.01  # smallest radius gene, fraction of the image height
    max_radius_frac: float = 0.14  # largest radius gene, fraction of the image height
    n_rays: int = 16  # quadrature directions for the template evaluation
    n_radii: int = 8  # quadrature samples along each ray (cells of r_max / 8: 2 px at 160 x 120)
    # --- adaptive mutation (seed 001 sec. 2.1: variance changes with the fitness in the population) ---
    sigma_centre_frac: float = 0.03  # mutation step of the centre at the worst fitness, fraction of H
    sigma_radius_frac: float = 0.015  # mutation step of a radius at the worst fitness, fraction of H
    sigma_min_factor: float = 0.15  # the step of the best member, relative to the worst member's
    # --- motion and tracking (ours) ---
    # Graded motion: a grey-level difference d counts (d - motion_threshold) / (motion_full - motion_threshold),
    # clipped to [0, 1]. Graded, not yes/no, so a face nodding by a pixel or two (differences of a few levels
    # at its edges) weighs far less than a hand sweeping across the wall (tens of levels).
    motion_threshold: float = 8.0  # grey-level difference below which a change is noise (MJPEG stays below)
    motion_full: float = 40.0  # grey-level difference that counts as full motion
    motion_dilate: int = 5  # dilation (pixels) of the motion mask, so a uniform hand's inside counts
    motion_decay: float = 0.8  # motion energy kept from one frame to the next
    still_weight: float = 0.15  # weight of a target pixel without motion energy
    track_sigma_frac: float = 0.12  # width of the prior around the previous estimate, fraction of H
    gate_frac: float = 0.15  # largest jump of the track per frame, fraction of H
    reseed_fraction: float = 0.2  # share of the population re-seeded on moving blobs each frame
    # --- found / not found (ours) ---
    min_area_frac: float = 0.001  # smallest hand mask, fraction of the image (19 px at 160 x 120)
    acquire_motion: float = 0.25  # mean motion energy inside the mask needed to start a track
    # ... on persistent skin (the face prior's): the face is there. 0.35, not more: a hand raised and moving
    # in depth has motion only along its rim, a mean of ~0.4 over its mask (closer/away g4_024: 0.43)
    acquire_motion_persistent: float = 0.35
    # mean motion energy needed to keep a track: high enough that a hand hanging still beside the body (real
    # clip 2m_Clear/clip_2) is let go within ~9 frames, so the track moves on to the arm that moves
    keep_motion: float = 0.15
    # --- output mask (ours) ---
    mask_margin: int = 2  # pixels added to the best template's radii before it cuts the colour mask
    guide_radius: int = 2  # guided filter window (2 r + 1 pixels): spans the 4:2:0 chroma smear
    guide_eps: float = 1e-3  # guided filter regulariser, grey in [0, 1]: edges below ~0.03 (8 levels) blur
    mask_threshold: float = 0.38  # refined colour probability of a mask pixel (below 0.5: border pixels mix)
    min_part_fraction: float = 0.25  # mask parts smaller than this fraction of the largest are dropped
    contrast_gain: float = 4.0  # guide = gain x |grey - background level|, so 64 grey levels of contrast span it
    rim_p: float = 0.05  # a contrasted pixel next to the mask joins it if its colour probability reaches this...
    rim_dark: int = 40  # ... or if it is this dark (grey): shaded skin, whose hue and saturation are noise
    rim_contrast: float = 20.0  # grey levels from the background level that make a pixel a rim candidate
    # --- face prior (ours; seed 001 sec. 2.1 extracts the hand by colour alone, with a glove) ---
    # Bare skin puts the face in the target colour, and on real video the face moves (the body sways, the
    # head turns) as much as a hand, so motion cannot tell them apart. Its place can: the face is skin that
    # stays put (a gesturing hand does not) and it is the top of the body. Persistence is a running mean of
    # the colour probability; the face is the highest compact blob of persistent skin.
    face_persistence_decay: float = 0.9  # share of the persistence kept per frame (memory of ~10 frames)
    face_persistence: float = 0.5  # running mean colour probability of a persistent-skin pixel
    face_min_area_frac: float = 0.002  # face blob area bounds, fractions of the image (3 m: ~0.004)
    face_max_area_frac: float = 0.03  # (2 m face and neck: ~0.01)
    face_aspect: tuple = (0.8, 3.0)  # height / width of a face (and neck) blob: upright, not a thin strip
    face_fill: float = 0.5  # smallest share of its bounding box a face blob fills (face and neck: 0.6-0.85)
    face_blob_fill: float = 0.3  # ... and any face candidate (furniture outlines at the frame's edge: ~0.2)
    face_margin: int = 2  # pixels added around the face box
    # A hand raised beside the head and moving in depth (closer/away) is the highest compact blob of
    # persistent skin: the prior boxed it as the face, and the track hung on the wrist below the box for
    # up to 70 frames. So when the highest blob's box has a mean motion energy of this or more and a blob
    # beside it (rows overlapping) is face-shaped with less, that one is the face. On the default
    # dataset's 160 takes the boxes on faces have a mean energy of 0.03 (99th percentile 0.12), those on
    # hands 0.66 (10th percentile 0.35). Real faces move more (20 real clips: median 0.12, 90th
    # percentile 0.40), hence not motion alone.
    face_max_motion: float = 0.25
    # False: no face box. For a scene with no face in it, such as the robot that the automated observer
    # watches (gest_drake.evaluation): there the highest compact blob of persistent skin is the robot's
    # hand, held still while it moves in depth, and the prior boxed it (or its top half, as a face above
    # its neck). Persistent skin still needs acquire_motion_persistent to start a track.
    face_prior: bool = True
    # --- the person's face by OpenCV's Haar cascades (gest_drake.core.face; ours, issue 14) ---
    # On a few frames the face is found; it gives the video its skin colour (the default skin model is
    # calibrated on the face's central pixels), the region left out of the hand search (instead of the
    # persistent-skin prior above, which stays the fallback while no face is found), and the person's scale
    # and body: the hand is the end of the arm's skin region away from the body.
    face_detector: bool = True  # (off as well when face_prior is False: a scene without a face)
    face_redetect: int = 10  # frames between re-detections near the last face (the box is kept in between)
    # ... once the skin model has pooled its face_calibrations detections, when the face then only follows
    # the person (ours). A search costs 3-7 ms at a 247 x 185 working view (0.3-0.7 ms per frame every 10
    # frames), but the boxes it finds move the tracks: 30 here cost 3m_Cluttered's offline track 2 of its 80
    # annotated gesture frames within one hand width (91.2 -> 88.8%, below the 90% target), so the default
    # keeps face_redetect. Scenes where no face is found (the synthetic default takes) never get here.
    face_redetect_calibrated: int = 10
    face_retry: int = 30  # frames between searches of the whole frame while no face has been found,
    # doubling after each search that finds none, up to face_retry_max (a scene without a face costs little);
    # these retries try the first cascade only (gest_drake.core.face.FaceDetector.detect, thorough=False)
    face_retry_max: int = 160
    face_exclude_margin: float = 0.35  # the face box grown by this share of its size per side: hair, ears, neck
    skin_face_weight: float = 0.7  # weight of the face-fitted skin model, blended with the default prior's
    # The first detections each calibrate the model and the tables are pooled (their maximum): one frame's
    # exposure (a webcam still adjusting on the first frame) does not decide the video's skin colour.
    face_calibrations: int = 3
    # The hand is the distal end of the arm: the region's point farthest from the body (the face's centre
    # moved down by body_drop face heights: the chest), and the region within hand_length face widths of
    # it. A region no longer than distal_extent hand lengths is the hand alone (a mitt, a sleeve to the wrist).
    distal_hand: bool = True
    body_drop: float = 2.0
    hand_length: float = 1.0  # hand (wrist to fingertips) / face box width: ~1 for adults
    distal_extent: float = 1.3
    distal_grow: float = 0.3  # colour probability of the pixels that extend the arm region beyond the template
    distal_motion: float = 0.3  # ... and their motion energy (the curtain or a table the hand passes stays still)
    # Reach: the hand is no farther from the nearer shoulder (the face's centre moved aside by one face
    # width and down by shoulder_drop face heights) than an arm's length: skin-coloured furniture beyond it
    # (a table, a door frame) is left out of the search.
    reach: float = 3.5  # arm's length, shoulder to fingertips, in face box heights
    shoulder_drop: float = 1.3
    # While the face is known, the tracking prior is let go on frames where the tracked box's mean motion
    # energy is below this and a moving target-colour blob lies beyond the gate: a hand hanging nearly still
    # (the other hand, swaying with the body) does not keep the track from the arm that gestures.
    prior_release_motion: float = 0.5
    # While the face is known, a frame whose fittest template fails the motion test (a still skin-coloured
    # door, table or lamp shade filling the largest template outweighs a small moving hand: still pixels count
    # still_weight each) tries the population's fittest template by motion alone (w = p E) as well. Off by
    # default: on the real clips it finds the hand on frames the tracker missed (bench tracker-real, all 20
    # clips: causal 77.2 -> 78.0%, offline 86.5 -> 88.2%; gesture clips unchanged or better), which moves the
    # stored-observation recognition floor (tests/test_recognition_floor.py: synthetic-only 5 of 12
    # unidentified, floor 7) until its realistic training observations are remade with it; on 15 realistic
    # takes it changes little (54.4 vs 54.4% within one hand size) but rescues takes such as W5's g1_015
    # (0 -> 84%).
    still_rescue: bool = False
    # The scene's own target colour (a slow running mean of the probability, memory ~50 frames, from the
    # first frame on) is left out of the arm region: a hand moving in front of a wooden picture frame.
    background_decay: float = 0.98
    background_skin: float = 0.5


@dataclass(frozen=True)
class HandObservation:
    """The hand in one frame.

    Attributes:
        found: whether a hand was found.
        centroid: (2,) centroid of ``mask`` in the image frame (x right, y up, centred), pixels;
            (0, 0) when not found. Never NaN.
        area: number of mask pixels (0 when not found).
        mask: H x W bool hand pixels (empty when not found).
    """

    found: bool
    centroid: np.ndarray
    area: int
    mask: np.ndarray

    @classmethod
    def not_found(cls, height: int, width: int) -> "HandObservation":
        return cls(False, np.zeros(2), 0, np.zeros((height, width), bool))


@dataclass(frozen=True)
class TrackerState:
    """Everything the tracker remembers between frames (treat as immutable).

    Attributes:
        population: (120, 10) chromosomes, pixel units (centre column, row; 8 radii).
        fitness: (120,) their fitness on the frame they were last evaluated on.
        previous_grey: H x W uint8 grey previous frame (None before the first frame).
        motion_energy: H x W float32 motion energy in [0, 1] (None before the first frame).
        last: the previous frame's observation (None before the first frame).
        frame_index: index of the next frame to process.
        best: (10,) the previous frame's best template (zeros before any).
        skin_persistence: running mean of the colour probability (the face prior, see
            ``HandConfig.face_persistence_decay``) at half resolution (None before the first frame).
        face: the person's face (``gest_drake.core.face.FaceBox``, pixel coordinates) from the cascades,
            or None while none has been found.
        face_searched: frame index of the last face search (-1 before any).
        colour: the skin model calibrated on the face (None until a face is found, or when the tracker's
            colour is not the default skin model).
        calibrations: how many face detections the calibrated model pools (see ``HandConfig.face_calibrations``).
        background_skin: slow running mean of the colour probability at half resolution while a face is
            known (``HandConfig.background_decay``), else None.
    """

    population: np.ndarray
    fitness: np.ndarray
    previous_grey: np.ndarray | None = None
    motion_energy: np.ndarray | None = None
    last: HandObservation | None = None
    frame_index: int = 0
    best: np.ndarray = field(default_factory=lambda: np.zeros(CHROMOSOME_LENGTH))
    skin_persistence: np.ndarray | None = None
    face: object | None = None
    face_searched: int = -1
    colour: "ColourModel | None" = None
    calibrations: int = 0
    background_skin: np.ndarray | None = None


def _interpolation(n_angles: int) -> np.ndarray:
    """(8, n_angles) matrix taking the 8 radius genes to the radii at ``n_angles`` equally spaced angles
    (linear interpolation in angle between neighbouring genes)."""
    pos = np.arange(n_angles) * N_RADII_GENES / n_angles
    lo = np.floor(pos).astype(int) % N_RADII_GENES
    t = pos - np.floor(pos)
    m = np.zeros((N_RADII_GENES, n_angles))
    m[lo, np.arange(n_angles)] += 1 - t
    m[(lo + 1) % N_RADII_GENES, np.arange(n_angles)] += t
    return m


@dataclass(frozen=True)
class _Geometry:
    """Per image size constants of the tracker (built once per size).

    The quadrature samples of a template are laid out flat, ray-major (``rays * radii`` columns), so one
    gather, one matrix product and a few ufuncs on contiguous (N, rays * radii) arrays score a batch.
    """

    r_min: float
    r_max: float
    pad: int
    offsets: np.ndarray  # (rays * radii,) flat offsets of the quadrature samples in the padded map
    cell_radius: np.ndarray  # (8, rays * radii): radius genes -> radius on each sample's ray, in cell widths
    cell_start: np.ndarray  # (rays * radii,) inner radius of each sample's radial cell, in cell widths
    area: np.ndarray  # (rays * radii,) area element of a sample (cell width x arc length at its radius)
    lower: np.ndarray  # (10,) smallest gene values
    upper: np.ndarray  # (10,) largest gene values
    span: np.ndarray  # (10,) mutation step of each gene at the worst fitness
    stride: np.ndarray  # (2,) flat index step of a column and a row in the padded map (float64)
    origin: float  # flat index of image pixel (0, 0) in the padded map


_NEIGHBOURS = np.ones((3, 3), np.uint8)  # 8-neighbourhood of a pixel
_OUTLINE_VERTICES = 32  # vertices of the polygon that rasterises a template (4 per radius gene)


class HandTracker:
    """SSGA-1 hand tracker (seed 001, sec. 2.1) with motion preference; see the module docstring.

    Args:
        config: parameters (:class:`HandConfig`).
        colour: target colour model; skin by default (``ColourModel.glove()`` for the paper's glove).
        seed: seed of all randomness.

    Raises:
        InvalidArgument: if the configuration is inconsistent.
    """

    def __init__(self, config: HandConfig | None = None, colour: ColourModel | None = None, seed: int = 0):
        self.config = config or HandConfig()
        c = self.config
        if c.chromosome_length != CHROMOSOME_LENGTH:
            raise InvalidArgument("chromosome_length", f"must be {CHROMOSOME_LENGTH} (centre + 8 radii), "
                                  f"not {c.chromosome_length}")
        if not 0 < c.batch < c.population:
            raise InvalidArgument("batch", f"must be between 1 and population - 1 ({c.population - 1}), not {c.batch}")
        if c.evaluations % c.batch:
            raise InvalidArgument("evaluations", f"must be a multiple of batch ({c.batch}), not {c.evaluations}")
        if c.face_redetect < 1 or c.face_redetect_calibrated < 1:
            raise InvalidArgument("face_redetect", f"re-detection intervals must be at least 1 frame, not "
                                  f"{c.face_redetect}, {c.face_redetect_calibrated}")
        if c.guide_radius < 1 or c.guide_eps <= 0:
            raise InvalidArgument("guide_radius", "must be at least 1 with guide_eps > 0")
        self.colour = colour or ColourModel.skin()
        self.seed = int(seed)
        # The face calibrates a skin model (ColourModel.skin(), given or by default) only: a glove's or a
        # model calibrated elsewhere stays as given.
        self._calibrate = self.colour.name == "skin"
        # face_prior False says the scene has no face (the robot the automated observer watches): no search
        self._face_detector = FaceDetector() if c.face_detector and c.face_prior else None
        angles = np.arange(c.n_rays) * 2 * np.pi / c.n_rays
        # Ray directions in pixel coordinates (row axis points down, so y-up angles flip the row sign).
        self._cos, self._sin = np.cos(angles), -np.sin(angles)
        self._ray_interp = _interpolation(c.n_rays)
        outline = np.arange(_OUTLINE_VERTICES) * 2 * np.pi / _OUTLINE_VERTICES
        self._outline_interp = _interpolation(_OUTLINE_VERTICES)
        self._outline_dir = np.stack([np.cos(outline), -np.sin(outline)], axis=1)
        self._motion_kernel = np.ones((c.motion_dilate, c.motion_dilate), np.uint8) if c.motion_dilate > 1 else None
        # graded motion of every grey-level difference 0..255 (float32, the arithmetic of the docstring)
        grade = np.arange(256, dtype=np.float32) - np.float32(c.motion_threshold)
        grade *= np.float32(1.0 / (c.motion_full - c.motion_threshold))
        self._motion_grade = np.clip(grade, 0.0, 1.0).reshape(1, 256)
        self._geometries: dict[tuple[int, int], _Geometry] = {}

    # ----- state -----
    def initial_state(self, face: FaceBox | None = None, face_searched: bool = False) -> TrackerState:
        """The state before the first frame (population placed on the first frame).

        Args:
            face: the person's face on the first frame, found beforehand (pixel coordinates of the frames
                this tracker is given; gest_drake.core.view.choose_view finds it): the first frame's face
                search is then a cheap one near it (it still calibrates the skin model).
            face_searched: the first frame was searched already and ``face`` is the result: with no face,
                the first frame's search is skipped (the next one is due ``face_retry`` frames later).
        """
        c = self.config
        searched = 0 if (face_searched and face is None and self._face_detector is not None) else -1
        return TrackerState(np.zeros((c.population, CHROMOSOME_LENGTH)), np.full(c.population, -np.inf),
                            face=face if self._face_detector is not None else None, face_searched=searched)

    # ----- template geometry -----
    def _geometry(self, height: int, width: int) -> _Geometry:
        geo = self._geometries.get((height, width))
        if geo is None:
            c = self.config
            r_min, r_max = c.min_radius_frac * height, c.max_radius_frac * height
            step = r_max / c.n_radii
            pad = int(np.ceil(r_max)) + 2
            padded_width = width + 2 * pad
            centres = (np.arange(c.n_radii) + 0.5) * step
            offsets = (np.rint(centres[None, :] * self._sin[:, None]).astype(np.intp) * padded_width
                       + np.rint(centres[None, :] * self._cos[:, None]).astype(np.intp))
            lower = np.array([0.0, 0.0] + [r_min] * N_RADII_GENES)
            upper = np.array([width - 1.0, height - 1.0] + [r_max] * N_RADII_GENES)
            span = np.array([c.sigma_centre_frac * height] * 2 + [c.sigma_radius_frac * height] * N_RADII_GENES)
            area = centres * step * (2 * np.pi / c.n_rays)
            geo = _Geometry(r_min, r_max, pad, offsets.ravel(),
                            np.repeat(self._ray_interp / step, c.n_radii, axis=1).astype(np.float32),
                            np.tile(np.arange(c.n_radii, dtype=np.float32), c.n_rays),
                            np.tile(area, c.n_rays).astype(np.float32), lower, upper, span,
                            np.array([1.0, padded_width]), float(pad * (padded_width + 1)))
            self._geometries[(height, width)] = geo
        return geo

    def _fitness(self, genes: np.ndarray, fmap_flat: np.ndarray, geo: _Geometry) -> np.ndarray:
        """Eq. 1 fitness of each template (N x 10) by polar quadrature on the padded per-pixel map
        ``fmap = w - eta * (1 - p)`` (so the sum inside is C_target - eta * C_other).

        Samples sit at fixed integer offsets (rays x radii) from the rounded centre; a sample counts with
        its area element times the fraction of its radial cell inside the template's radius on its ray.
        """
        centre = (np.rint(genes[:, :2]) @ geo.stride + geo.origin).astype(np.intp)  # exact: small integers
        samples = fmap_flat.take(centre[:, None] + geo.offsets)  # (N, rays * radii) float32
        # float32 throughout: OpenBLAS threads a float64 matrix-vector product of this size (20 x slower)
        weight = genes[:, 2:].astype(np.float32) @ geo.cell_radius  # radius on each sample's ray, in cells
        weight -= geo.cell_start
        np.maximum(weight, 0.0, out=weight)  # ufuncs with out: np.clip's wrapper costs more than the work
        np.minimum(weight, 1.0, out=weight)
        weight *= samples
        return weight @ geo.area

    def _outline(self, genes: np.ndarray, margin: float) -> np.ndarray:
        """(32, 2) column/row vertices of the template (10,) with ``margin`` pixels added to its radii."""
        radius = genes[2:] @ self._outline_interp + margin
        return genes[:2] + radius[:, None] * self._outline_dir

    def _rasterise(self, genes: np.ndarray, height: int, width: int, margin: float = 0.0) -> np.ndarray:
        """The template (10,) as an H x W bool mask (its radii grown by ``margin`` pixels)."""
        mask = np.zeros((height, width), np.uint8)
        cv2.fillPoly(mask, [np.rint(self._outline(genes, margin) * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
        return mask.view(bool)

    # ----- one frame -----
    @single_threaded
    def step(self, frame_rgb: np.ndarray, state: TrackerState) -> tuple[HandObservation, TrackerState]:
        """Processes one frame; returns its observation and the next state (``state`` is not modified).

        Raises:
            InvalidArgument: if the frame is not H x W x 3 uint8 or its size differs from the previous
                frame's.
        """
        c = self.config
        frame = check_frame(frame_rgb)
        height, width = frame.shape[:2]
        if state.previous_grey is not None and state.previous_grey.shape != (height, width):
            raise InvalidArgument("frame_rgb", f"size {width} x {height} differs from the previous frame's "
                                  f"{state.previous_grey.shape[1]} x {state.previous_grey.shape[0]}")
        geo = self._geometry(height, width)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(state.frame_index)]))

        # 1. motion energy (first: the face prior needs it)
        grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
        if state.previous_grey is None:
            energy = np.zeros((height, width), np.float32)
        else:
            # The grading is non-decreasing, so dilating the uint8 difference and then grading it (a table)
            # gives the same numbers as grading and then dilating, at a fraction of the cost.
            difference = cv2.absdiff(grey, self._exposure_matched(state.previous_grey, grey))
            if self._motion_kernel is not None:
                difference = cv2.dilate(difference, self._motion_kernel)
            energy = state.motion_energy * np.float32(c.motion_decay)
            np.maximum(energy, cv2.LUT(difference, self._motion_grade), out=energy)

        # 1b. the person's face (Haar cascades) on a few frames; the first one found calibrates the skin model
        person, face_searched, calibrated, calibrations = self._find_face(frame, state)

        # 2. colour
        hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)
        prob8 = (calibrated or self.colour).backproject_hsv(hsv)
        # 2b. face prior: the face box is no target colour (prob8 is this frame's own array). The cascades'
        # face when there is one; otherwise the highest compact blob of persistent skin.
        persistence = self._skin_persistence(prob8, state.skin_persistence)
        background = self._background_skin(prob8, state.background_skin) if person is not None else None
        tracking = state.last is not None and state.last.found
        if person is not None:
            face = person.slices(height, width, c.face_exclude_margin)
            prob8 &= self._reach_mask(person, height, width)
        else:
            face = self._face_box(persistence, energy, height, width) if c.face_prior else None
        if person is None and face is not None and tracking and _box_holds(face, state.best[:2]):
            # The track is on the persistent blob: a hand pausing at the turn of a gesture (greeting). The
            # face itself is boxed from the first frame, so a track never starts on it.
            face = None
        if face is not None:
            prob8[face] = 0
        prob = prob8.astype(np.float32)
        prob *= np.float32(1.0 / 255.0)

        seeds = self._blob_seeds(prob8, energy, geo)
        # fmap = w - eta (1 - p), w = p (still + (1 - still) E) [x prior]
        fmap = energy * np.float32(1 - c.still_weight)
        fmap += np.float32(c.still_weight)
        fmap *= prob
        if tracking:  # Gaussian prior around the previous estimate, applied separably
            inv = -0.5 / (c.track_sigma_frac * height) ** 2
            prior_rows = np.exp(inv * (np.arange(height, dtype=np.float32) - np.float32(state.best[1])) ** 2)
            prior_cols = np.exp(inv * (np.arange(width, dtype=np.float32) - np.float32(state.best[0])) ** 2)
            if person is None or not self._prior_released(state.best, energy, seeds, height):
                fmap *= prior_rows[:, None]
                fmap *= prior_cols[None, :]
        fmap_flat = self._padded_fitness_map(fmap, prob, geo)

        # 3. SSGA-1 population: warm start, re-seed on moving blobs (and at random before any frame)
        pop = state.population.copy()
        if state.previous_grey is None:
            pop = self._random_templates(c.population, width, height, geo, rng)
        n_seed = int(round(c.reseed_fraction * c.population))
        if len(seeds) and n_seed:
            pick = seeds[rng.integers(0, len(seeds), n_seed)]
            pick[:, :2] += rng.normal(0, 1.0, (n_seed, 2))
            pop[np.argsort(state.fitness)[:n_seed]] = pick  # replace the least fit members of the previous frame
        _clip_genes(pop, geo)
        fit = self._fitness(pop, fmap_flat, geo)

        steps, batch = c.evaluations // c.batch, c.batch
        parents = rng.integers(0, c.population, (steps, batch))
        # elitist crossover (sec. 2.1): with the crossover rate, each gene comes from the best or the parent
        cross = (rng.random((steps, batch, 1)) < c.crossover_rate) & (rng.random((steps, batch, CHROMOSOME_LENGTH)) < 0.5)
        noise = rng.standard_normal((steps, batch, CHROMOSOME_LENGTH))
        if c.mutation_rate < 1.0:  # Table 1's rate 1.0 mutates every gene: no draw needed
            noise *= rng.random((steps, batch, CHROMOSOME_LENGTH)) < c.mutation_rate
        noise *= geo.span
        keep_scale = 1.0 - c.sigma_min_factor
        for s in range(steps):
            best = pop[fit.argmax()]
            parent = parents[s]
            children = np.where(cross[s], best, pop[parent])
            # adaptive mutation: step shrinks as the parent's fitness approaches the population's best
            f_lo, f_hi = fit.min(), fit.max()
            scale = c.sigma_min_factor + keep_scale * (f_hi - fit[parent]) / (f_hi - f_lo + 1e-9)
            children += noise[s] * scale[:, None]
            np.maximum(children, geo.lower, out=children)  # _clip_genes, inline
            np.minimum(children, geo.upper, out=children)
            # delete least fitness: the batch replaces the `batch` least fit members
            worst = fit.argpartition(batch)[:batch]
            pop[worst] = children
            fit[worst] = self._fitness(children, fmap_flat, geo)
        best = pop[fit.argmax()].copy()

        # 4. observation
        mask, rows, cols = self._hand_mask(best, prob, grey)
        area = int(mask.sum())
        found = self._found(best, mask, rows, cols, area, energy, persistence, state, tracking)
        if not found and person is not None and c.still_rescue:
            best, mask, rows, cols, area, found = self._moving_instead(best, pop, prob, energy, grey, geo, state,
                                                                       persistence, tracking)
        if found and person is not None and c.distal_hand:
            mask, rows, cols = self._distal_hand(mask, rows, cols, prob, energy, background, person)
            area = int(mask.sum())
        if found:
            m = cv2.moments(mask.view(np.uint8), binaryImage=True)
            centroid = pixel_to_image(cols.start + m["m10"] / m["m00"], rows.start + m["m01"] / m["m00"], width, height)
            full = np.zeros((height, width), bool)
            full[rows, cols] = mask
            obs = HandObservation(True, np.asarray(centroid, float), area, full)
        else:
            obs = HandObservation.not_found(height, width)
        new_state = TrackerState(pop, fit, grey, energy, obs, int(state.frame_index) + 1,
                                 best if found else state.best, persistence, person, face_searched, calibrated,
                                 calibrations, background)
        return obs, new_state

    # ----- the person's face (gest_drake.core.face) -----
    def _find_face(self, frame: np.ndarray, state: TrackerState) -> tuple[FaceBox | None, int, ColourModel | None, int]:
        """(face, frame index of the last search, calibrated skin model, calibrations pooled) after this
        frame: the face is searched for near the last one every ``face_redetect`` frames
        (``face_redetect_calibrated`` once the skin model has pooled ``face_calibrations`` detections; the
        whole frame if it is lost) and in the whole frame every ``face_retry`` frames while none is known; in
        between the last box is kept."""
        c = self.config
        face, searched, calibrated, count = state.face, int(state.face_searched), state.colour, int(state.calibrations)
        if self._face_detector is None:
            return None, searched, None, 0
        index = int(state.frame_index)
        # while no face is known the wait grows: searches at frames 0, 30, 90, 210, 370, 530, ... (defaults)
        retry = min(max(searched, 0) + c.face_retry, c.face_retry_max)
        redetect = c.face_redetect_calibrated if self._calibrate and count >= c.face_calibrations else c.face_redetect
        due = searched < 0 or index - searched >= (redetect if face is not None else retry)
        if not due:
            return face, searched, calibrated, count
        found = self._face_detector.detect(frame, near=face, thorough=face is not None or searched < 0)
        if found is None and face is not None:
            found = self._face_detector.detect(frame)  # lost near the last box: the whole frame once
        if found is not None and self._calibrate and count < c.face_calibrations:
            try:
                fitted = ColourModel.from_face(frame, found, self.colour, c.skin_face_weight)
            except InvalidArgument:  # a grey or dark face centre: keep the model so far
                fitted = None
            if fitted is not None:
                calibrated = fitted if calibrated is None else ColourModel(
                    np.maximum(calibrated.table, fitted.table), fitted.name)
                count += 1
        return (found if found is not None else face), index, calibrated, count

    def _found(self, template, mask, rows, cols, area, energy, persistence, state, tracking) -> bool:
        """The found test of a template's ``mask`` (the window ``[rows, cols]``, ``area`` pixels): the mask is
        big enough and moves enough (``keep_motion`` within the gate of a track, else ``acquire_motion``, or
        ``acquire_motion_persistent`` on persistent skin)."""
        c = self.config
        height, width = energy.shape
        if area < c.min_area_frac * height * width:
            return False
        motion = float(energy[rows, cols][mask].mean())
        jump = np.hypot(template[0] - state.best[0], template[1] - state.best[1])
        if tracking and jump <= c.gate_frac * height:
            return motion >= c.keep_motion
        ys, xs = np.nonzero(mask)
        sub = self._subsampling(height, width)
        settled = persistence[(ys + rows.start) // sub, (xs + cols.start) // sub].mean()
        return motion >= (c.acquire_motion_persistent if settled >= c.face_persistence else c.acquire_motion)

    def _moving_instead(self, best, pop, prob, energy, grey, geo, state, persistence, tracking):
        """``still_rescue``: the population's fittest template under the motion-only weight ``w = p E`` (Eq. 1
        with still_weight 0 and no tracking prior), if it passes the found test where ``best`` did not.
        Returns (template, mask, rows, cols, area, found); ``best`` and an empty mask when it does not."""
        flat = self._padded_fitness_map(energy * prob, prob, geo)
        moving = pop[int(np.argmax(self._fitness(pop, flat, geo)))].copy()
        mask, rows, cols = self._hand_mask(moving, prob, grey)
        area = int(mask.sum())
        if not self._found(moving, mask, rows, cols, area, energy, persistence, state, tracking):
            return best, mask, rows, cols, 0, False
        return moving, mask, rows, cols, area, True

    def _padded_fitness_map(self, weight: np.ndarray, prob: np.ndarray, geo) -> np.ndarray:
        """Eq. 1's per-pixel fitness ``w - eta (1 - p)`` of the target weight ``weight`` (H x W float32, changed
        in place) and target probability ``prob``, padded by ``geo.pad`` with zeros (outside the image:
        neither target nor other) and flattened, as SSGA-1's template sums read it."""
        eta = np.float32(self.config.eta)
        weight += eta * prob
        weight -= eta
        return cv2.copyMakeBorder(weight, geo.pad, geo.pad, geo.pad, geo.pad, cv2.BORDER_CONSTANT, value=0.0).ravel()

    def _prior_released(self, best: np.ndarray, energy: np.ndarray, seeds: np.ndarray, height: int) -> bool:
        """Whether the tracking prior is let go this frame: the previous best template's box has a mean motion
        energy below ``prior_release_motion`` while a moving target-colour blob (a re-seeding blob) lies
        farther from it than the gate."""
        c = self.config
        if not len(seeds):
            return False
        far = np.hypot(seeds[:, 0] - best[0], seeds[:, 1] - best[1]) > c.gate_frac * height
        if not far.any():
            return False
        radius = float(np.max(best[2:]))
        r0, r1 = int(max(best[1] - radius, 0)), int(min(best[1] + radius + 1, energy.shape[0]))
        c0, c1 = int(max(best[0] - radius, 0)), int(min(best[0] + radius + 1, energy.shape[1]))
        if r1 <= r0 or c1 <= c0:
            return True
        return float(energy[r0:r1, c0:c1].mean()) < c.prior_release_motion

    def _reach_mask(self, person: FaceBox, height: int, width: int) -> np.ndarray:
        """H x W uint8, 255 within ``reach`` face heights of the nearer shoulder, else 0 (cached per box)."""
        key = (person.left, person.top, person.width, person.height, height, width)
        cached = getattr(self, "_reach_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        c = self.config
        u, v = person.centre
        v_shoulder = v + c.shoulder_drop * person.height
        cols = np.arange(width, dtype=np.float32)
        # distance to the nearer of the two shoulders (u -/+ one face width), by columns
        du = np.maximum(np.abs(cols - np.float32(u)) - np.float32(person.width), 0.0)
        dv = np.arange(height, dtype=np.float32) - np.float32(v_shoulder)
        inside = (du[None, :] ** 2 + dv[:, None] ** 2) <= np.float32(c.reach * person.height) ** 2
        mask = inside.astype(np.uint8) * np.uint8(255)
        self._reach_cache = (key, mask)
        return mask

    def _distal_hand(self, mask: np.ndarray, rows: slice, cols: slice, prob: np.ndarray, energy: np.ndarray,
                     background: np.ndarray, person: FaceBox) -> tuple[np.ndarray, slice, slice]:
        """The hand at the distal end of the arm region that ``mask`` (the window ``[rows, cols]``) lies on.

        The region is the mask plus the moving target-colour pixels (``prob`` of ``distal_grow`` or more,
        motion ``energy`` of ``distal_motion`` or more) connected to it within 1.5 hand lengths of its point farthest from the body (the template may stop short of the
        hand, e.g. an over-exposed one). If the region is longer than ``distal_extent`` hand lengths, the hand
        is its part within one hand length of its farthest point from the body; otherwise the mask is the
        hand and is returned unchanged. Target colour of the background (``background`` of
        ``background_skin`` or more: wooden furniture, a curtain, that the hand passes in front of) is no part
        of the region."""
        c = self.config
        height, width = prob.shape
        sub = self._subsampling(height, width)
        reach = c.hand_length * person.width
        anchor_u = person.centre[0]
        anchor_v = person.centre[1] + c.body_drop * person.height
        ys, xs = np.nonzero(mask)
        ys = ys + rows.start
        xs = xs + cols.start
        moving = background[ys // sub, xs // sub] < c.background_skin
        if not moving.any():
            return mask, rows, cols
        ys, xs = ys[moving], xs[moving]
        k = int(np.argmax((xs - anchor_u) ** 2 + (ys - anchor_v) ** 2))
        # the window around the far point where the region may extend beyond the template
        grow = int(np.ceil(1.5 * reach))
        r0, r1 = max(int(ys[k]) - grow, 0), min(int(ys[k]) + grow + 1, height)
        c0, c1 = max(int(xs[k]) - grow, 0), min(int(xs[k]) + grow + 1, width)
        fresh = _upsampled(background, r0, r1, c0, c1, sub) < c.background_skin
        window = ((prob[r0:r1, c0:c1] >= c.distal_grow) & (energy[r0:r1, c0:c1] >= c.distal_motion)
                  & fresh).view(np.uint8)
        inside = (ys >= r0) & (ys < r1) & (xs >= c0) & (xs < c1)
        window[ys[inside] - r0, xs[inside] - c0] = 1
        n, labels = _components(window)
        touched = np.zeros(n, bool)
        touched[labels[ys[inside] - r0, xs[inside] - c0]] = True
        touched[0] = False
        gy, gx = np.nonzero(touched[labels])
        # the region: the mask outside the window, the connected colour region inside it
        ry = np.concatenate([ys[~inside], gy + r0])
        rx = np.concatenate([xs[~inside], gx + c0])
        k = int(np.argmax((rx - anchor_u) ** 2 + (ry - anchor_v) ** 2))
        distance2 = (rx - rx[k]) ** 2 + (ry - ry[k]) ** 2
        if distance2.max() <= (c.distal_extent * reach) ** 2:
            return mask, rows, cols
        near = distance2 <= reach ** 2
        hy, hx = ry[near], rx[near]
        h0, h1, w0, w1 = int(hy.min()), int(hy.max()) + 1, int(hx.min()), int(hx.max()) + 1
        hand = np.zeros((h1 - h0, w1 - w0), bool)
        hand[hy - h0, hx - w0] = True
        return hand, slice(h0, h1), slice(w0, w1)

    # ----- output mask -----
    def _hand_mask(self, genes: np.ndarray, prob: np.ndarray, grey: np.ndarray) -> tuple[np.ndarray, slice, slice]:
        """The hand pixels inside the template ``genes``: (mask, rows, cols), the mask being the
        window ``[rows, cols]`` of the image around the template."""
        c = self.config
        height, width = grey.shape
        outline = self._outline(genes, c.mask_margin)
        border = c.guide_radius + 1  # the guided filter's window sees real pixels at the template's edge
        c0, r0 = np.maximum(np.floor(outline.min(axis=0)).astype(int) - border, 0)
        c1, r1 = np.minimum(np.ceil(outline.max(axis=0)).astype(int) + border + 1, (width, height))
        rows, cols = slice(int(r0), int(max(r1, r0 + 1))), slice(int(c0), int(max(c1, c0 + 1)))
        template = np.zeros((rows.stop - rows.start, cols.stop - cols.start), np.uint8)
        cv2.fillPoly(template, [np.rint((outline - (c0, r0)) * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
        grey_w, prob_w = grey[rows, cols], prob[rows, cols]
        background = grey_w[template == 0]  # the window's ring outside the template: mostly wall
        if background.size:
            # Contrast to the background level, not the grey level itself, guides the filter: a lit hand is
            # brighter than the wall and its shaded rim darker, so only the contrast grows with hand-ness.
            contrast = np.abs(grey_w - np.float32(_median_uint8(background)), dtype=np.float32)
            guide = np.minimum(contrast * np.float32(c.contrast_gain), 255).astype(np.uint8)
        else:
            contrast, guide = None, grey_w
        refined = _guided_filter(guide, prob_w, c.guide_radius, c.guide_eps)
        selected = (refined >= c.mask_threshold).view(np.uint8) & template
        if contrast is not None:
            # The rim: contrasted pixels touching the mask whose chroma is skin-ish (4:2:0 mixes it with the
            # wall's) or that are too dark for chroma to mean anything (the shaded side of the hand).
            rim = (contrast >= c.rim_contrast) & ((prob_w >= c.rim_p) | (grey_w <= c.rim_dark))
            selected |= rim.view(np.uint8) & template & cv2.dilate(selected, _NEIGHBOURS)
        n, labels, stats, _ = components_with_stats(selected)
        if n <= 1:
            return np.zeros(template.shape, bool), rows, cols
        areas = stats[1:, cv2.CC_STAT_AREA]
        keep = np.concatenate([[False], areas >= c.min_part_fraction * areas.max()])
        return keep[labels], rows, cols

    # ----- helpers -----
    def _random_templates(self, n, width, height, geo: _Geometry, rng) -> np.ndarray:
        genes = np.empty((n, CHROMOSOME_LENGTH))
        genes[:, 0] = rng.uniform(0, width - 1, n)
        genes[:, 1] = rng.uniform(0, height - 1, n)
        genes[:, 2:] = (rng.uniform(geo.r_min, 0.5 * (geo.r_min + geo.r_max), (n, 1))
                        * rng.uniform(0.8, 1.2, (n, N_RADII_GENES)))
        return genes

    @staticmethod
    def _subsampling(height: int, width: int) -> int:
        """Row/column step of the half-resolution maps (blob seeds, face prior)."""
        return 2 if min(height, width) >= 32 else 1

    @staticmethod
    def _exposure_matched(previous: np.ndarray, grey: np.ndarray) -> np.ndarray:
        """The previous grey frame with its exposure matched to the current one's (a global gain and offset
        that match the two frames' grey mean and spread)."""
        mean0, std0 = cv2.meanStdDev(previous)
        mean1, std1 = cv2.meanStdDev(grey)
        gain = float(std1[0, 0]) / max(float(std0[0, 0]), 1.0)
        offset = float(mean1[0, 0]) - gain * float(mean0[0, 0])
        return cv2.addWeighted(previous, gain, previous, 0.0, offset)

    def _background_skin(self, prob8: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
        """Slow running mean of the colour probability (``background_decay``): the scene's own target
        colour (furniture), which a moving hand does not stay in long enough to reach."""
        return self._running_mean(prob8, previous, self.config.background_decay)

    def _skin_persistence(self, prob8: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
        """Running mean of the colour probability (``face_persistence_decay``)."""
        return self._running_mean(prob8, previous, self.config.face_persistence_decay)

    def _running_mean(self, prob8: np.ndarray, previous: np.ndarray | None, decay: float) -> np.ndarray:
        """Exponential running mean of the colour probability at half resolution (starts at the first
        frame's), ``decay`` per frame."""
        sub = self._subsampling(*prob8.shape)
        current = prob8[::sub, ::sub].astype(np.float32)
        current *= np.float32(1.0 / 255.0)
        if previous is None:
            return current
        return cv2.addWeighted(previous, decay, current, 1.0 - decay, 0.0)

    def _face_box(self, persistence: np.ndarray, energy: np.ndarray, height: int,
                  width: int) -> tuple[slice, slice] | None:
        """The face as (rows, cols) slices of the image, or None: the highest compact blob of persistent
        skin (area, upright aspect, filled, clear of the image border; see HandConfig face_*), or the
        still face-shaped blob beside it when the highest one's box moves like a hand (mean motion
        ``energy`` of ``face_max_motion`` or more)."""
        c = self.config
        sub = self._subsampling(height, width)
        persistent = (persistence >= c.face_persistence).view(np.uint8)
        # An opening cuts thin persistent skin (a picture frame's wooden edge behind the head) off the face
        persistent = cv2.morphologyEx(persistent, cv2.MORPH_OPEN, _NEIGHBOURS)
        n, _, stats, _ = components_with_stats(persistent)
        if n <= 1:
            return None
        left, top, w, h, area = stats[1:].T
        area_frac = area * float(sub * sub) / (height * width)
        aspect = h / w
        fill = area / (w * h)
        cols_sub = persistent.shape[1]
        # Candidates: blobs of a face's area clear of the border, and blob-like (furniture outlines and the
        # wall's colour noise fill far less of their box). The highest one is the face if it is shaped like
        # one; otherwise there is no face this frame (never a lower blob: that is a resting hand), unless
        # it moves like a hand and a still face-shaped blob lies beside it.
        candidate = ((area_frac >= c.face_min_area_frac) & (area_frac <= c.face_max_area_frac)
                     & (fill >= c.face_blob_fill) & (aspect <= c.face_aspect[1])
                     & (left > 0) & (top > 0) & (left + w < cols_sub))
        if not candidate.any():
            return None
        m = c.face_margin

        def box_of(k: int) -> tuple[slice, slice]:
            box_h = min(float(h[k]), 1.5 * float(w[k]))  # the face, not the whole neck and chest below it
            r0, c0 = max(int(top[k]) * sub - m, 0), max(int(left[k]) * sub - m, 0)
            r1 = min(int(np.ceil((top[k] + box_h) * sub)) + m, height)
            c1 = min(int(left[k] + w[k]) * sub + m, width)
            return slice(r0, r1), slice(c0, c1)

        def face_shaped(k: int) -> bool:
            return c.face_aspect[0] <= aspect[k] <= c.face_aspect[1] and fill[k] >= c.face_fill

        order = np.flatnonzero(candidate)[np.argsort(top[candidate], kind="stable")]
        highest, highest_box = order[0], box_of(order[0])
        if float(energy[highest_box].mean()) >= c.face_max_motion:
            # The highest blob moves like a hand: a hand raised beside the head. A still, face-shaped blob
            # beside it (their rows overlap) is the face. Not motion alone: on real video a face often moves
            # as much, and the still blob found lower down is then a resting hand.
            for k in order[1:]:
                box = box_of(k)
                if (box[0].start < highest_box[0].stop and face_shaped(k)
                        and float(energy[box].mean()) < c.face_max_motion):
                    return box
        return highest_box if face_shaped(highest) else None

    def _blob_seeds(self, prob8: np.ndarray, energy: np.ndarray, geo: _Geometry) -> np.ndarray:
        """Templates on the blobs of moving target-colour pixels (one per blob, circles of the blob's area),
        found at half resolution (every other row and column) where the image is large enough."""
        c = self.config
        height, width = prob8.shape
        sub = self._subsampling(height, width)
        moving = (prob8[::sub, ::sub] >= 128) & (energy[::sub, ::sub] >= 0.5)
        n, _, stats, centroids = components_with_stats(moving.view(np.uint8))
        if n <= 1:
            return np.zeros((0, CHROMOSOME_LENGTH))
        areas = stats[1:, cv2.CC_STAT_AREA] * float(sub * sub)
        keep = areas >= 0.25 * c.min_area_frac * height * width
        if not keep.any():
            return np.zeros((0, CHROMOSOME_LENGTH))
        radius = np.clip(np.sqrt(areas[keep] / np.pi), geo.r_min, geo.r_max)
        return np.column_stack([centroids[1:][keep] * sub, np.repeat(radius[:, None], N_RADII_GENES, axis=1)])


def components_with_stats(mask: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """``cv2.connectedComponentsWithStats(mask, connectivity=8)`` (uint8 mask): the same labels, statistics
    and centroids by OpenCV's block-based BBDT algorithm, which on one thread costs 55-60% of the default
    (Spaghetti) algorithm's time on the tracker's masks (its labels are numbered in the same order)."""
    return cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)


def _components(mask: np.ndarray) -> tuple[int, np.ndarray]:
    """``cv2.connectedComponents(mask, connectivity=8)`` by the BBDT algorithm (see components_with_stats)."""
    return cv2.connectedComponentsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)


def _upsampled(half: np.ndarray, r0: int, r1: int, c0: int, c1: int, sub: int) -> np.ndarray:
    """Rows r0..r1 and columns c0..c1 (end exclusive) of the full-resolution image whose pixel (r, c) is
    ``half[r // sub, c // sub]``: ``half[np.arange(r0, r1)[:, None] // sub, np.arange(c0, c1)[None, :] // sub]``,
    the same values, by slicing and repeating the half-resolution block instead of indexing every pixel."""
    if sub == 1:
        return half[r0:r1, c0:c1]
    block = half[r0 // sub:(r1 - 1) // sub + 1, c0 // sub:(c1 - 1) // sub + 1]
    full = block.repeat(sub, axis=0).repeat(sub, axis=1)
    return full[r0 % sub:r0 % sub + (r1 - r0), c0 % sub:c0 % sub + (c1 - c0)]


def _box_holds(box: tuple[slice, slice], point: np.ndarray) -> bool:
    """Whether the pixel (column, row) ``point`` lies in the (rows, cols) box."""
    rows, cols = box
    return rows.start <= point[1] < rows.stop and cols.start <= point[0] < cols.stop


def _clip_genes(genes: np.ndarray, geo: _Geometry) -> None:
    """Clips genes (N x 10) in place to the image and the radius range."""
    np.maximum(genes, geo.lower, out=genes)
    np.minimum(genes, geo.upper, out=genes)


def _guided_filter(guide: np.ndarray, source: np.ndarray, radius: int, eps: float) -> np.ndarray:
    """Grey-guided filter of ``source`` (He, Sun and Tang, "Guided image filtering", TPAMI 2013, Alg. 1):
    locally ``q = a I + b``, so the output's edges follow the guide's. ``guide`` uint8, ``source`` float32."""
    guide = guide.astype(np.float32)
    guide *= np.float32(1.0 / 255.0)
    size = (2 * radius + 1, 2 * radius + 1)

    def box(x):  # one call per array: cheaper than merging them into channels and splitting the result
        return cv2.boxFilter(x, -1, size, borderType=cv2.BORDER_REFLECT)

    mean_i, mean_p = box(guide), box(source)
    a = box(guide * source)
    a -= mean_i * mean_p
    variance = box(guide * guide)
    variance -= mean_i * mean_i
    variance += np.float32(eps)
    a /= variance
    b = mean_p
    b -= a * mean_i
    out = box(a)
    out *= guide
    out += box(b)
    return out


def _median_uint8(values: np.ndarray) -> float:
    """``np.median`` of a non-empty uint8 array, by its histogram (a counting sort: no float sort)."""
    n = values.size
    cumulative = np.bincount(values, minlength=256).cumsum()
    low, high = cumulative.searchsorted(((n - 1) // 2 + 1, n // 2 + 1))
    return 0.5 * float(low + high)


def segment_video(frames, config: HandConfig | None = None, seed: int = 0,
                  colour: ColourModel | None = None, view=None) -> list[HandObservation]:
    """Runs a :class:`HandTracker` over frames (T x H x W x 3 uint8 RGB); one observation per frame.

    With ``view`` (a gest_drake.core.view.WorkingView, e.g. ``choose_view(frames[0], W, H)``) the tracker
    runs on the working frames, as the perception diagram's segmenter does, and each observation is mapped
    back to the input frame (centroid in the input image frame, area in input px, input-sized mask)."""
    tracker = HandTracker(config, colour, seed)
    if view is not None and view.face_searched:  # as the segmenter does: the view's face search is handed over
        state = tracker.initial_state(None if view.face is None else view.face_to_working(view.face), True)
    else:
        state = tracker.initial_state()
    with one_thread():
        return [obs for obs, _ in _stepped(tracker, frames, state, view)]


def _stepped(tracker: "HandTracker", frames, state: TrackerState, view):
    """(observation, state) per frame of :func:`segment_video`, observations in the input frame."""
    for frame in frames:
        obs, state = tracker.step(frame if view is None else view.working_rgb(frame), state)
        if view is not None and not view.identity:
            obs = (HandObservation(True, view.point_to_input(obs.centroid), int(round(view.area_to_input(obs.area))),
                                   view.mask_to_input(obs.mask)) if obs.found
                   else HandObservation.not_found(view.input_size[1], view.input_size[0]))
        yield obs, state
