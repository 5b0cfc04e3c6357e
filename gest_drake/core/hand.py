"""Hand segmentation: HSV colour extraction and SSGA-1 flexible-template tracking (seed 001, section 2.1).

Per frame (numpy/OpenCV only, no pydrake):

1. Colour. The RGB frame goes to HSV (``cv2.cvtColor``) and a :class:`ColourModel` (a 3-D
   hue/saturation/value look-up table, applied by ``cv2.calcBackProject``) gives every pixel the
   probability ``p`` of having the target colour: skin by default (light to dark), or the paper's blue
   glove. ``ColourModel.calibrate`` fits the table from frames with known hand pixels.
2. Motion. The absolute difference of consecutive grey frames, thresholded and dilated, feeds a motion
   energy ``E`` that decays by ``motion_decay`` per frame. Target pixels are weighted by motion,
   ``w = p * (still_weight + (1 - still_weight) * E)``, so a moving hand beats a still face or a still
   other hand of the same colour; while a track exists, ``w`` is also multiplied by a Gaussian prior
   around the previous estimate.
3. SSGA-1. A steady-state GA over flexible templates (chromosome below) maximises Eq. 1,
   ``f = C_target - eta * C_other``, with ``C_target`` the sum of ``w`` and ``C_other`` the number of
   non-target pixels (``1 - p``) inside the template. Elitist crossover, adaptive mutation, delete least
   fitness (Table 1). The population is warm-started from the previous frame's; part of it is re-seeded
   on the blobs of moving target-colour pixels (``cv2.connectedComponentsWithStats``) so the hand is
   re-acquired when it re-enters the view.
4. Output. The hand mask is the target-colour pixels inside the best template, cleaned by a
   morphological open and close; the centroid is the mask's centroid in the image frame (x right, y up,
   origin at the image centre, ``gest_drake.core.camera``).

Chromosome (10 genes, Table 1): ``[u, v, r_0, ..., r_7]``: the template's centre in pixel column/row
coordinates and 8 radii (pixels) of a star-shaped polygon at angles ``k * 45`` degrees
(counterclockwise on screen from the +x axis); the radius between two genes is interpolated linearly in
angle. A template is evaluated by polar quadrature: the weight maps are sampled at ``n_rays`` directions
x ``n_radii`` radii around each candidate's centre, and a cumulative sum along each ray gives the pixel
counts inside radius ``R(theta)``. The whole batch of candidates is evaluated at once.

Steady-state schedule: each GA step makes ``batch`` offspring and replaces the ``batch`` least fit
members of the population (delete least fitness, as the paper's one-at-a-time replacement but
vectorised); ``steps * batch = evaluations`` (5 x 60) = 300 new evaluations per frame (Table 1). The carried-over
population is re-scored on the new frame first (not counted in the 300).

State lives in :class:`TrackerState` (explicit, immutable use), so a Drake LeafSystem can keep it in its
context; :meth:`HandTracker.step` is pure and draws its randomness from
``np.random.default_rng(np.random.SeedSequence([seed, frame_index]))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from gest_drake.core.camera import pixel_to_image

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
    n_radii: int = 12  # quadrature samples along each ray
    # --- adaptive mutation (seed 001 sec. 2.1: variance changes with the fitness in the population) ---
    sigma_centre_frac: float = 0.03  # mutation step of the centre at the worst fitness, fraction of H
    sigma_radius_frac: float = 0.015  # mutation step of a radius at the worst fitness, fraction of H
    sigma_min_factor: float = 0.15  # the step of the best member, relative to the worst member's
    # --- motion and tracking (ours) ---
    motion_threshold: float = 20.0  # grey-level difference that counts as motion (MJPEG noise stays below)
    motion_dilate: int = 5  # dilation (pixels) of the motion mask, so a uniform hand's inside counts
    motion_decay: float = 0.8  # motion energy kept from one frame to the next
    still_weight: float = 0.15  # weight of a target pixel without motion energy
    track_sigma_frac: float = 0.12  # width of the prior around the previous estimate, fraction of H
    gate_frac: float = 0.15  # largest jump of the track per frame, fraction of H
    reseed_fraction: float = 0.2  # share of the population re-seeded on moving blobs each frame
    # --- found / not found (ours) ---
    min_area_frac: float = 0.0015  # smallest hand mask, fraction of the image (29 px at 160 x 120)
    acquire_motion: float = 0.25  # mean motion energy inside the mask needed to start a track
    keep_motion: float = 0.02  # mean motion energy needed to keep a track
    # --- output mask ---
    mask_threshold: float = 0.5  # colour probability for a pixel of the final mask
    mask_margin: int = 2  # the best template is dilated by this many pixels before it cuts the colour mask
    morph_kernel: int = 3  # open/close kernel size (pixels)


def _circular_hue_distance(h: np.ndarray, centre: float) -> np.ndarray:
    d = np.abs(h - centre) % 180.0
    return np.minimum(d, 180.0 - d)


HUE_BINS, SAT_BINS, VAL_BINS = 45, 32, 32


class ColourModel:
    """Probability of the target colour per pixel, from a hue x saturation x value table (OpenCV HSV).

    Args:
        table: (45, 32, 32) float32 probabilities over OpenCV hue (0-180) x saturation x value (0-256)
            bins. Build one with :meth:`skin`, :meth:`glove` or :meth:`calibrate`.
        name: a label for reports.
    """

    def __init__(self, table: np.ndarray, name: str = "custom"):
        table = np.asarray(table, dtype=np.float32)
        if table.shape != (HUE_BINS, SAT_BINS, VAL_BINS):
            raise ValueError(f"table must be {(HUE_BINS, SAT_BINS, VAL_BINS)}, not {table.shape}")
        self.table = np.clip(table, 0.0, 1.0)
        # A 3-D table must be wrapped as a 3-D Mat: a bare (45, 32, 32) array reads as 45 x 32 x 32 channels.
        self._table255 = cv2.Mat(np.ascontiguousarray(self.table * 255.0, dtype=np.float32), wrap_channels=False)
        self.name = name

    @staticmethod
    def _bin_centres():
        h = (np.arange(HUE_BINS) + 0.5) * 180.0 / HUE_BINS
        s = (np.arange(SAT_BINS) + 0.5) * 256.0 / SAT_BINS
        v = (np.arange(VAL_BINS) + 0.5) * 256.0 / VAL_BINS
        return np.meshgrid(h, s, v, indexing="ij")

    @classmethod
    def skin(cls, hue_centre: float = 12.0, hue_sigma: float = 7.0, hue_sigma_dark: float = 300.0,
             sat_range: tuple = (25.0, 200.0), val_min: float = 10.0) -> "ColourModel":
        """Default skin model, light to dark skin.

        Hue (OpenCV units, 0-180) is Gaussian around ``hue_centre`` with standard deviation
        ``hue_sigma + hue_sigma_dark / V`` (hue is noisy on dark pixels, so its tolerance grows as the
        value V drops); saturation must lie in ``sat_range`` and value above ``val_min``.
        """
        h, s, v = cls._bin_centres()
        sigma = hue_sigma + hue_sigma_dark / np.maximum(v, 1.0)
        p = np.exp(-0.5 * (_circular_hue_distance(h, hue_centre) / sigma) ** 2)
        p = p * (s >= sat_range[0]) * (s <= sat_range[1]) * (v >= val_min)
        return cls(p, "skin")

    @classmethod
    def glove(cls, hue_centre: float = 113.0, hue_sigma: float = 8.0, hue_sigma_dark: float = 300.0,
              sat_min: float = 60.0, val_min: float = 10.0) -> "ColourModel":
        """The paper's blue glove (seed 001, sec. 2.1): hue around ``hue_centre`` (tolerance growing on dark
        pixels as for skin), saturated."""
        h, s, v = cls._bin_centres()
        sigma = hue_sigma + hue_sigma_dark / np.maximum(v, 1.0)
        p = np.exp(-0.5 * (_circular_hue_distance(h, hue_centre) / sigma) ** 2)
        return cls(p * (s >= sat_min) * (v >= val_min), "glove")

    @classmethod
    def calibrate(cls, frames: np.ndarray, masks: np.ndarray, prior: float = 0.5,
                  smoothing: float = 1.0) -> "ColourModel":
        """Fits the table from frames (N x H x W x 3 RGB uint8) with known target pixels (N x H x W bool).

        p(target | bin) by Bayes from the target and non-target histograms, each normalised and
        Gaussian-smoothed (``smoothing`` bins), with class prior ``prior``.
        """
        frames = np.asarray(frames)
        masks = np.asarray(masks, dtype=bool)
        if frames.ndim == 3:
            frames, masks = frames[None], masks[None]
        if frames.shape[:3] != masks.shape or frames.shape[-1] != 3:
            raise ValueError("frames must be N x H x W x 3 and masks N x H x W")
        if not masks.any():
            raise ValueError("calibration masks contain no target pixels")
        hsv = np.concatenate([cv2.cvtColor(np.ascontiguousarray(f, dtype=np.uint8), cv2.COLOR_RGB2HSV)
                              .reshape(-1, 3) for f in frames])
        idx = _bin_index(hsv)
        m = masks.reshape(-1)
        size = HUE_BINS * SAT_BINS * VAL_BINS
        fg = np.bincount(idx[m], minlength=size).astype(float).reshape(HUE_BINS, SAT_BINS, VAL_BINS)
        bg = np.bincount(idx[~m], minlength=size).astype(float).reshape(HUE_BINS, SAT_BINS, VAL_BINS)
        from scipy.ndimage import gaussian_filter

        fg = gaussian_filter(fg / fg.sum(), smoothing, mode=("wrap", "nearest", "nearest"))
        bg = gaussian_filter(bg / max(bg.sum(), 1.0), smoothing, mode=("wrap", "nearest", "nearest"))
        p = prior * fg / (prior * fg + (1 - prior) * bg + 1e-12)
        p[fg < 1e-7] = 0.0
        return cls(p, "calibrated")

    def probability_hsv(self, hsv: np.ndarray) -> np.ndarray:
        """Target probability (H x W float32) of an OpenCV HSV image (H x W x 3 uint8)."""
        # calcBackProject writes the input's depth (uint8): table scaled to 0-255, result back to [0, 1].
        out = cv2.calcBackProject([hsv], [0, 1, 2], self._table255, [0, 180, 0, 256, 0, 256], 1.0)
        return out.astype(np.float32) * np.float32(1.0 / 255.0)

    def probability(self, frame_rgb: np.ndarray) -> np.ndarray:
        """Target probability (H x W float32 in [0, 1]) of an RGB frame (H x W x 3 uint8)."""
        return self.probability_hsv(cv2.cvtColor(check_frame(frame_rgb), cv2.COLOR_RGB2HSV))

    def mask(self, frame_rgb: np.ndarray, threshold: float = 0.5) -> np.ndarray:
        """Target-colour pixels (H x W bool)."""
        return self.probability(frame_rgb) >= threshold


def _bin_index(hsv: np.ndarray) -> np.ndarray:
    h = np.minimum(hsv[:, 0].astype(np.int64) * HUE_BINS // 180, HUE_BINS - 1)
    s = hsv[:, 1].astype(np.int64) * SAT_BINS // 256
    v = hsv[:, 2].astype(np.int64) * VAL_BINS // 256
    return (h * SAT_BINS + s) * VAL_BINS + v


def check_frame(frame_rgb) -> np.ndarray:
    """Validates an RGB frame: H x W x 3 (or 4, alpha dropped) uint8, at least 8 x 8. Raises ValueError."""
    frame = np.asarray(frame_rgb)
    if frame.ndim != 3 or frame.shape[2] not in (3, 4):
        raise ValueError(f"frame must be H x W x 3 RGB, not shape {frame.shape}")
    if frame.dtype != np.uint8:
        raise ValueError(f"frame must be uint8, not {frame.dtype}")
    if frame.shape[0] < 8 or frame.shape[1] < 8:
        raise ValueError(f"frame must be at least 8 x 8 pixels, not {frame.shape[1]} x {frame.shape[0]}")
    return np.ascontiguousarray(frame[..., :3])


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
    """

    population: np.ndarray
    fitness: np.ndarray
    previous_grey: np.ndarray | None = None
    motion_energy: np.ndarray | None = None
    last: HandObservation | None = None
    frame_index: int = 0
    best: np.ndarray = field(default_factory=lambda: np.zeros(CHROMOSOME_LENGTH))


class HandTracker:
    """SSGA-1 hand tracker (seed 001, sec. 2.1) with motion preference; see the module docstring.

    Args:
        config: parameters (:class:`HandConfig`).
        colour: target colour model; skin by default (``ColourModel.glove()`` for the paper's glove).
        seed: seed of all randomness.
    """

    def __init__(self, config: HandConfig | None = None, colour: ColourModel | None = None, seed: int = 0):
        self.config = config or HandConfig()
        if self.config.chromosome_length != CHROMOSOME_LENGTH:
            raise ValueError(f"chromosome_length must be {CHROMOSOME_LENGTH} (centre + 8 radii)")
        if self.config.evaluations % self.config.batch:
            raise ValueError("evaluations must be a multiple of batch")
        self.colour = colour or ColourModel.skin()
        self.seed = int(seed)
        c = self.config
        angles = np.arange(c.n_rays) * 2 * np.pi / c.n_rays
        # Ray directions in pixel coordinates (row axis points down, so y-up angles flip the row sign).
        self._cos = np.cos(angles)
        self._sin = -np.sin(angles)
        gene_pos = angles / (2 * np.pi / N_RADII_GENES)
        lo = np.floor(gene_pos).astype(int) % N_RADII_GENES
        self._ray_lo, self._ray_hi = lo, (lo + 1) % N_RADII_GENES
        self._ray_t = gene_pos - np.floor(gene_pos)

    # ----- state -----
    def initial_state(self) -> TrackerState:
        """The state before the first frame (population placed on the first frame)."""
        c = self.config
        return TrackerState(np.zeros((c.population, CHROMOSOME_LENGTH)), np.full(c.population, -np.inf))

    # ----- template geometry -----
    def _ray_radii(self, genes: np.ndarray) -> np.ndarray:
        r = genes[:, 2:]
        return r[:, self._ray_lo] * (1 - self._ray_t) + r[:, self._ray_hi] * self._ray_t

    def _fitness(self, genes: np.ndarray, fmap: np.ndarray, offsets: np.ndarray, area: np.ndarray,
                 pad: int) -> np.ndarray:
        """Eq. 1 fitness of each template (N x 10) by polar quadrature on the padded per-pixel map
        ``fmap = w - eta * (1 - p)`` (so the sum inside is C_target - eta * C_other).

        Samples sit at fixed integer offsets (rays x radii) from the rounded centre; a sample counts when
        its radius is below the template's radius along its ray, weighted by its area element.
        """
        width = fmap.shape[1]
        centre = (np.rint(genes[:, 1]).astype(np.intp) + pad) * width + np.rint(genes[:, 0]).astype(np.intp) + pad
        samples = fmap.ravel()[centre[:, None, None] + offsets]  # (N, rays, radii)
        inside = self._radii_samples < self._ray_radii(genes)[:, :, None]
        return np.where(inside, samples, np.float32(0.0)).sum(axis=1) @ area

    def _rasterise(self, genes: np.ndarray, height: int, width: int) -> np.ndarray:
        """The template (10,) as an H x W bool mask."""
        u0, v0 = genes[0], genes[1]
        rmax = float(genes[2:].max()) + 1.0
        c0, c1 = int(max(0, np.floor(u0 - rmax))), int(min(width, np.ceil(u0 + rmax) + 1))
        r0, r1 = int(max(0, np.floor(v0 - rmax))), int(min(height, np.ceil(v0 + rmax) + 1))
        mask = np.zeros((height, width), bool)
        if c0 >= c1 or r0 >= r1:
            return mask
        vv, uu = np.mgrid[r0:r1, c0:c1]
        dx, dy = uu - u0, v0 - vv
        ang = np.arctan2(dy, dx) % (2 * np.pi)
        pos = ang / (2 * np.pi / N_RADII_GENES)
        lo = np.floor(pos).astype(int) % N_RADII_GENES
        t = pos - np.floor(pos)
        r = genes[2:]
        radius = r[lo] * (1 - t) + r[(lo + 1) % N_RADII_GENES] * t
        mask[r0:r1, c0:c1] = np.hypot(dx, dy) < radius
        return mask

    # ----- one frame -----
    def step(self, frame_rgb: np.ndarray, state: TrackerState) -> tuple[HandObservation, TrackerState]:
        """Processes one frame; returns its observation and the next state (``state`` is not modified).

        Raises:
            ValueError: if the frame is not H x W x 3 uint8 or its size differs from the previous frame's.
        """
        c = self.config
        frame = check_frame(frame_rgb)
        height, width = frame.shape[:2]
        if state.previous_grey is not None and state.previous_grey.shape != (height, width):
            raise ValueError(f"frame size {width} x {height} differs from the previous frame's "
                             f"{state.previous_grey.shape[1]} x {state.previous_grey.shape[0]}")
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(state.frame_index)]))

        # 1. colour
        hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)
        prob = self.colour.probability_hsv(hsv)
        grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)

        # 2. motion energy
        if state.previous_grey is None:
            energy = np.zeros((height, width), np.float32)
        else:
            moving = (cv2.absdiff(grey, state.previous_grey) > c.motion_threshold).astype(np.uint8)
            if c.motion_dilate > 1:
                moving = cv2.dilate(moving, np.ones((c.motion_dilate, c.motion_dilate), np.uint8))
            energy = np.maximum(state.motion_energy * np.float32(c.motion_decay), moving.astype(np.float32))
        weight = prob * (np.float32(c.still_weight) + np.float32(1 - c.still_weight) * energy)
        tracking = state.last is not None and state.last.found
        if tracking:
            sigma = c.track_sigma_frac * height
            u_prev, v_prev = state.best[0], state.best[1]
            gu = np.exp(-0.5 * ((np.arange(width) - u_prev) / sigma) ** 2).astype(np.float32)
            gv = np.exp(-0.5 * ((np.arange(height) - v_prev) / sigma) ** 2).astype(np.float32)
            weight = weight * (gv[:, None] * gu[None, :])

        r_min, r_max = c.min_radius_frac * height, c.max_radius_frac * height
        r_step = r_max / c.n_radii
        pad = int(np.ceil(r_max)) + 2
        # outside the image: neither target nor other
        fmap = cv2.copyMakeBorder(weight - np.float32(c.eta) * (1.0 - prob), pad, pad, pad, pad,
                                  cv2.BORDER_CONSTANT, value=0.0)
        radii = (np.arange(c.n_radii) + 0.5) * r_step
        self._radii_samples = radii
        offsets = (np.rint(radii[None, :] * self._sin[:, None]).astype(np.intp) * fmap.shape[1]
                   + np.rint(radii[None, :] * self._cos[:, None]).astype(np.intp))
        area = radii * r_step * (2 * np.pi / c.n_rays)
        args = (fmap, offsets, area, pad)

        # 3. SSGA-1 population: warm start, re-seed on moving blobs (and at random before any frame)
        pop = state.population.copy()
        n_seed = int(round(c.reseed_fraction * c.population))
        seeds = self._blob_seeds(prob, energy, rng, r_min, r_max)
        if state.previous_grey is None:
            pop = self._random_templates(c.population, width, height, r_min, r_max, rng)
        if len(seeds):
            pick = seeds[rng.integers(0, len(seeds), n_seed)]
            pick[:, :2] += rng.normal(0, 1.0, (n_seed, 2))
            order = np.argsort(state.fitness)  # replace the least fit members of the previous frame
            pop[order[:n_seed]] = pick
        pop = self._clip(pop, width, height, r_min, r_max)
        fit = self._fitness(pop, *args)

        span = np.array([c.sigma_centre_frac * height] * 2 + [c.sigma_radius_frac * height] * N_RADII_GENES)
        for _ in range(c.evaluations // c.batch):
            best = pop[np.argmax(fit)]
            parent_idx = rng.integers(0, c.population, c.batch)
            parents = pop[parent_idx]
            # elitist crossover (sec. 2.1): with the crossover rate, each gene comes from the best or the parent
            cross = (rng.random(c.batch) < c.crossover_rate)[:, None] & (rng.random((c.batch, CHROMOSOME_LENGTH)) < 0.5)
            children = np.where(cross, best[None, :], parents)
            # adaptive mutation: step shrinks as the parent's fitness approaches the population's best
            f_lo, f_hi = fit.min(), fit.max()
            rel = (f_hi - fit[parent_idx]) / (f_hi - f_lo + 1e-9)
            scale = c.sigma_min_factor + (1 - c.sigma_min_factor) * rel
            mutate = rng.random((c.batch, CHROMOSOME_LENGTH)) < c.mutation_rate
            children = children + mutate * rng.standard_normal((c.batch, CHROMOSOME_LENGTH)) * scale[:, None] * span
            children = self._clip(children, width, height, r_min, r_max)
            child_fit = self._fitness(children, *args)
            # delete least fitness: the batch replaces the `batch` least fit members
            worst = np.argpartition(fit, c.batch)[: c.batch]
            pop[worst] = children
            fit[worst] = child_fit
        best = pop[np.argmax(fit)].copy()

        # 4. observation
        template = self._rasterise(best, height, width)
        if c.mask_margin > 0:  # the colour draws the hand's outline; the template only has to contain it
            k = 2 * c.mask_margin + 1
            template = cv2.dilate(template.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))).astype(bool)
        mask = template & (prob >= c.mask_threshold)
        if c.morph_kernel > 1:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (c.morph_kernel, c.morph_kernel))
            m8 = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, kernel)
            m8 = cv2.morphologyEx(m8, cv2.MORPH_CLOSE, kernel)
            mask = m8.astype(bool) & template
        area = int(mask.sum())
        found = area >= c.min_area_frac * height * width
        if found:
            motion = float(energy[mask].mean())
            jump = np.hypot(best[0] - state.best[0], best[1] - state.best[1])
            if tracking and jump <= c.gate_frac * height:
                found = motion >= c.keep_motion
            else:
                found = motion >= c.acquire_motion
        if found:
            rows, cols = np.nonzero(mask)
            centroid = pixel_to_image(cols.mean(), rows.mean(), width, height)
            obs = HandObservation(True, np.asarray(centroid, float), area, mask)
        else:
            obs = HandObservation.not_found(height, width)
        new_state = TrackerState(pop, fit, grey, energy, obs, int(state.frame_index) + 1,
                                 best if found else state.best)
        return obs, new_state

    # ----- helpers -----
    def _clip(self, genes, width, height, r_min, r_max):
        out = genes.copy()
        out[:, 0] = np.clip(out[:, 0], 0, width - 1)
        out[:, 1] = np.clip(out[:, 1], 0, height - 1)
        out[:, 2:] = np.clip(out[:, 2:], r_min, r_max)
        return out

    def _random_templates(self, n, width, height, r_min, r_max, rng):
        genes = np.empty((n, CHROMOSOME_LENGTH))
        genes[:, 0] = rng.uniform(0, width - 1, n)
        genes[:, 1] = rng.uniform(0, height - 1, n)
        genes[:, 2:] = rng.uniform(r_min, 0.5 * (r_min + r_max), (n, 1)) * rng.uniform(0.8, 1.2, (n, N_RADII_GENES))
        return genes

    def _blob_seeds(self, prob, energy, rng, r_min, r_max) -> np.ndarray:
        """Templates on the blobs of moving target-colour pixels (one per blob, circles of the blob's area)."""
        c = self.config
        moving = ((prob >= c.mask_threshold) & (energy >= 0.5)).astype(np.uint8)
        n, _, stats, centroids = cv2.connectedComponentsWithStats(moving, connectivity=8)
        if n <= 1:
            return np.zeros((0, CHROMOSOME_LENGTH))
        height, width = prob.shape
        areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
        keep = areas >= 0.25 * c.min_area_frac * height * width
        if not keep.any():
            return np.zeros((0, CHROMOSOME_LENGTH))
        cen, areas = centroids[1:][keep], areas[keep]
        radius = np.clip(np.sqrt(areas / np.pi), r_min, r_max)
        return np.column_stack([cen, np.repeat(radius[:, None], N_RADII_GENES, axis=1)])


def segment_video(frames, config: HandConfig | None = None, seed: int = 0,
                  colour: ColourModel | None = None) -> list[HandObservation]:
    """Runs a :class:`HandTracker` over frames (T x H x W x 3 uint8 RGB); one observation per frame."""
    tracker = HandTracker(config, colour, seed)
    state = tracker.initial_state()
    out = []
    for frame in frames:
        obs, state = tracker.step(frame, state)
        out.append(obs)
    return out
