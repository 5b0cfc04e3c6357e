"""Hand segmentation (gest_drake.core.hand): accuracy on simulated takes, motion preference, re-acquisition,
bad input, determinism and purity of the tracker step."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gest_drake.core.camera import mask_centroid
from gest_drake.core.hand import ColourModel, HandConfig, HandObservation, HandTracker, segment_video


@pytest.fixture(scope="module")
def takes():
    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed

    return {g: render_take(sample_take(f"hand_{g}", g, "validation", take_seed(0, g, 0))) for g in (1, 2, 3, 4)}


def _scores(obs, truth):
    ious, errs, face_closer = [], [], []
    for o, m, hand, face in zip(obs, truth["hand_mask"], truth["hand_px"], truth["face_px"]):
        union = (o.mask | m).sum()
        ious.append((o.mask & m).sum() / union if union else 1.0)
        errs.append(np.linalg.norm(o.centroid - mask_centroid(m)) if o.found else np.inf)
        if o.found:
            face_closer.append(np.linalg.norm(o.centroid - face) < np.linalg.norm(o.centroid - hand))
    return np.median(ious), np.median(errs), np.mean(face_closer)


@pytest.mark.parametrize("gesture", [1, 2, 3, 4])
def test_skin_accuracy_per_gesture(takes, gesture):
    take = takes[gesture]
    obs = segment_video(take.frames, seed=0)
    iou, err, face_closer = _scores(obs, take.truth)
    assert iou >= 0.85, iou
    assert err <= 2.0, err
    assert face_closer < 0.05
    found = [o.centroid for o in obs if o.found]
    assert np.median(np.linalg.norm(np.array(found) - take.truth["face_px"][0], axis=1)) > 10.0


def test_calibrated_model_from_truth(takes):
    take = takes[1]
    model = ColourModel.calibrate(take.frames[:3], take.truth["hand_mask"][:3])
    p = model.probability(take.frames[10])
    m = take.truth["hand_mask"][10]
    assert p.shape == m.shape and p.dtype == np.float32
    assert p[m].mean() > 0.6 and p[~m].mean() < 0.05


def test_glove():
    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed

    take = render_take(sample_take("glove", 3, "validation", take_seed(0, 3, 0), glove=True))
    obs = segment_video(take.frames, seed=0, colour=ColourModel.glove())
    iou, err, _ = _scores(obs, take.truth)
    assert iou >= 0.85 and err <= 2.0


def test_leaves_and_reenters_view(takes):
    take = takes[3]
    frames = take.frames.copy()
    masks = take.truth["hand_mask"]
    absent = range(25, 40)
    # The hand leaves the view: its pixels are painted with the wall colour (sampled far from the person).
    wall = np.median(take.frames[0][:10, :10].reshape(-1, 3), axis=0).astype(np.uint8)
    for k in absent:
        frames[k][masks[k]] = wall
    obs = segment_video(frames, seed=0)
    assert not any(obs[k].found for k in list(absent)[3:])
    for k in list(absent)[3:]:
        assert obs[k].area == 0 and not obs[k].mask.any() and np.all(obs[k].centroid == 0)
    back = [obs[k].found for k in range(absent[-1] + 1, absent[-1] + 6)]
    assert any(back[:4]), back
    k = absent[-1] + 5
    assert np.linalg.norm(obs[k].centroid - mask_centroid(masks[k])) < 3.0


def test_deterministic_and_pure(takes):
    frames = takes[2].frames[:12]
    tracker = HandTracker(seed=7)
    state = tracker.initial_state()
    for f in frames[:6]:
        _, state = tracker.step(f, state)
    pop = state.population.copy()
    obs_a, next_a = tracker.step(frames[6], state)
    obs_b, next_b = tracker.step(frames[6], state)
    assert np.array_equal(state.population, pop)  # the input state is not mutated
    assert np.array_equal(obs_a.mask, obs_b.mask) and np.array_equal(next_a.population, next_b.population)
    a = segment_video(frames, seed=3)
    b = segment_video(frames, seed=3)
    assert all(np.array_equal(x.centroid, y.centroid) and np.array_equal(x.mask, y.mask) for x, y in zip(a, b))
    assert state.population.shape == (120, 10) and state.fitness.shape == (120,)


def test_config_cites_table_1():
    c = HandConfig()
    assert (c.chromosome_length, c.population, c.evaluations, c.crossover_rate, c.mutation_rate) == (10, 120, 300, 0.2, 1.0)
    with pytest.raises(ValueError):
        HandTracker(dataclasses.replace(c, batch=7))


def test_bad_input():
    tracker = HandTracker()
    state = tracker.initial_state()
    with pytest.raises(ValueError):
        tracker.step(np.zeros((120, 160), np.uint8), state)
    with pytest.raises(ValueError):
        tracker.step(np.zeros((120, 160, 3), np.float64), state)
    with pytest.raises(ValueError):
        tracker.step(np.zeros((4, 4, 3), np.uint8), state)
    _, state = tracker.step(np.full((120, 160, 3), 200, np.uint8), state)
    with pytest.raises(ValueError):
        tracker.step(np.zeros((121, 161, 3), np.uint8), state)
    # odd sizes and hand-free frames: not found, zero area, never NaN
    rng = np.random.default_rng(0)
    for shape in [(121, 161, 3), (37, 53, 3)]:
        obs = segment_video(rng.integers(0, 256, (4,) + shape, dtype=np.uint8)[..., [0, 0, 0]] // 2 + 60)
        for o in obs:
            assert isinstance(o, HandObservation) and not o.found and o.area == 0
            assert np.all(np.isfinite(o.centroid)) and o.mask.shape == shape[:2]


def test_guided_filter_reference_cases():
    """He et al.'s guided filter: a flat guide gives the box mean of the source (a = 0); a guide equal to
    the source returns it unchanged as eps -> 0 (a = 1, b = 0)."""
    import cv2

    from gest_drake.core.hand import _guided_filter

    rng = np.random.default_rng(0)
    source = rng.random((20, 24)).astype(np.float32)
    flat = np.full((20, 24), 128, np.uint8)
    box = cv2.blur(source, (5, 5), borderType=cv2.BORDER_REFLECT)
    np.testing.assert_allclose(_guided_filter(flat, source, 2, 1e-3), cv2.blur(box, (5, 5), borderType=cv2.BORDER_REFLECT),
                               atol=1e-5)
    guide = (rng.random((20, 24)) * 255).astype(np.uint8)
    np.testing.assert_allclose(_guided_filter(guide, guide.astype(np.float32) / 255, 2, 1e-8), guide / 255.0, atol=1e-3)


def test_config_errors_name_the_argument():
    from gest_drake.errors import InvalidArgument

    with pytest.raises(InvalidArgument, match="^batch"):
        HandTracker(HandConfig(batch=120))
    with pytest.raises(InvalidArgument, match="^evaluations"):
        HandTracker(HandConfig(evaluations=310))


def _pulsing_blob(frames: int = 40) -> np.ndarray:
    """A skin-coloured upright ellipse high in the picture, growing and shrinking in place (a hand moving
    in depth) on a grey wall: the only skin in view, as the robot's mitt is."""
    import cv2

    rng = np.random.default_rng(0)
    out = []
    for k in range(frames):
        image = np.full((120, 160, 3), (110, 120, 130), np.uint8)
        scale = 1.0 + 0.25 * np.sin(2 * np.pi * k / 20)
        cv2.ellipse(image, (60, 40), (int(round(6 * scale)), int(round(10 * scale))), 0, 0, 360, (205, 150, 120), -1)
        out.append(np.clip(image.astype(int) + rng.integers(-3, 4, image.shape), 0, 255).astype(np.uint8))
    return np.array(out)


def test_without_the_face_prior_the_only_skin_in_view_is_tracked():
    frames = _pulsing_blob()
    # With the prior it is the highest compact persistent skin: boxed as a face, never found.
    assert not any(o.found for o in segment_video(frames, config=HandConfig(), seed=0))
    observed = segment_video(frames, config=HandConfig(face_prior=False), seed=0)
    found = np.array([o.found for o in observed])
    assert found[5:].all()
    # Column 60, row 40 in the image frame (x right, y up, origin at the centre of 160 x 120), by hand.
    centroids = np.array([o.centroid for o in observed if o.found])
    np.testing.assert_allclose(np.median(centroids, axis=0), [60 - 79.5, 59.5 - 40], atol=0.5)


def _raised_hand_beside_face(frames: int = 40) -> np.ndarray:
    """A still face-shaped skin ellipse (column 100, row 45) and, beside it and higher, a skin ellipse
    growing and shrinking in place (column 60, row 30: a hand raised and moving in depth) on a grey wall."""
    import cv2

    rng = np.random.default_rng(1)
    out = []
    for k in range(frames):
        image = np.full((120, 160, 3), (110, 120, 130), np.uint8)
        scale = 1.0 + 0.25 * np.sin(2 * np.pi * k / 20)
        cv2.ellipse(image, (100, 45), (7, 10), 0, 0, 360, (205, 150, 120), -1)
        cv2.ellipse(image, (60, 30), (int(round(6 * scale)), int(round(10 * scale))), 0, 0, 360, (205, 150, 120), -1)
        out.append(np.clip(image.astype(int) + rng.integers(-3, 4, image.shape), 0, 255).astype(np.uint8))
    return np.array(out)


@pytest.mark.parametrize("config", [HandConfig(), HandConfig(face_max_motion=float("inf"))], ids=["moving", "motion-blind"])
def test_a_hand_raised_beside_the_face_is_not_taken_for_it(config):
    """The raised hand is the highest compact blob of persistent skin. The prior used to box it as the face
    (face_max_motion = inf restores that): the hand was never found. Its box moves, the face beside it
    does not, so the face is boxed and the whole hand is tracked."""
    observed = segment_video(_raised_hand_beside_face(), config=config, seed=0)
    found = np.array([o.found for o in observed])
    if np.isinf(config.face_max_motion):
        assert found.mean() < 0.2
        return
    assert found[5:].all()
    # the hand's centre: column 60, row 30 in the image frame (x right, y up, origin at the centre of 160 x 120)
    centroids = np.array([o.centroid for o in observed[5:]])
    np.testing.assert_allclose(np.median(centroids, axis=0), [60 - 79.5, 59.5 - 30], atol=0.5)
    # the whole hand, not its rim: the area follows the ellipse's (pi a b, a = 6 s, b = 10 s)
    scale = 1.0 + 0.25 * np.sin(2 * np.pi * np.arange(5, 40) / 20)
    areas = np.array([o.area for o in observed[5:]])
    assert np.median(areas / (np.pi * 60 * scale ** 2)) > 0.85


def test_connected_components_match_opencvs_default_and_scipy():
    """The tracker's connected components (BBDT, for speed) against OpenCV's default algorithm (the same
    labels, statistics and centroids: the label order decides which blob seeds the GA) and against
    scipy.ndimage.label (the same partition into 8-connected parts)."""
    import cv2
    from scipy import ndimage

    from gest_drake.core.hand import _components, components_with_stats

    rng = np.random.default_rng(3)
    masks = [(rng.random((93, 124)) < p).astype(np.uint8) for p in (0.02, 0.2, 0.5, 0.8)]
    for n in (1, 4, 20):
        m = np.zeros((60, 81), np.uint8)
        for _ in range(n):
            cv2.circle(m, (int(rng.integers(0, 81)), int(rng.integers(0, 60))), int(rng.integers(1, 9)), 1, -1)
        masks.append(m)
    masks += [np.zeros((7, 9), np.uint8), np.ones((7, 9), np.uint8)]
    for m in masks:
        n, labels, stats, centroids = components_with_stats(m)
        n0, labels0, stats0, centroids0 = cv2.connectedComponentsWithStats(m, connectivity=8)
        assert n == n0
        np.testing.assert_array_equal(labels, labels0)
        np.testing.assert_array_equal(stats, stats0)
        np.testing.assert_array_equal(centroids, centroids0)
        assert _components(m)[0] == n and np.array_equal(_components(m)[1], labels)
        reference, count = ndimage.label(m, structure=np.ones((3, 3)))
        assert count == n - 1
        # the same parts: each label of one is exactly one label of the other
        pairs = {(a, b) for a, b in zip(labels.ravel().tolist(), reference.ravel().tolist())}
        present = len(np.unique(labels))
        assert len(pairs) == present == len({a for a, _ in pairs}) == len({b for _, b in pairs})


def test_upsampled_block_is_the_per_pixel_lookup_of_the_half_resolution_map():
    # the distal hand reads the half-resolution background map over a full-resolution window; the sliced and
    # repeated block must hold exactly what indexing every pixel (r // sub, c // sub) gives, at odd sizes too
    from gest_drake.core.hand import _upsampled

    rng = np.random.default_rng(5)
    for shape in ((93, 124), (60, 80), (1, 7)):
        half = rng.random(shape).astype(np.float32)
        for sub in (1, 2):
            height, width = shape[0] * sub - (sub - 1), shape[1] * sub - (sub - 1)  # an odd full size
            for _ in range(200):
                r0 = int(rng.integers(0, height)); r1 = int(rng.integers(r0 + 1, height + 1))
                c0 = int(rng.integers(0, width)); c1 = int(rng.integers(c0 + 1, width + 1))
                expected = half[np.arange(r0, r1)[:, None] // sub, np.arange(c0, c1)[None, :] // sub]
                got = _upsampled(half, r0, r1, c0, c1, sub)
                assert got.shape == expected.shape and np.array_equal(got, expected)


def test_face_redetection_interval_after_calibration():
    """face_redetect_calibrated spaces the searches near the face once the skin model has pooled its
    face_calibrations detections (by default it equals face_redetect: every 10 frames throughout); an
    interval under one frame is refused."""
    from conftest import real_data_missing, real_data_root
    from gest_drake.core.face import FaceDetector
    from gest_drake.core.view import choose_view
    from gest_drake.errors import InvalidArgument
    from gest_drake.video import read_video

    with pytest.raises(InvalidArgument, match="face_redetect"):
        HandTracker(HandConfig(face_redetect_calibrated=0))
    path = real_data_root() / "dynamic-gestures" / "2m_Clear" / "clip_0.avi"
    if not path.is_file():
        pytest.skip(real_data_missing("dynamic-gestures"))
    frames = read_video(path)[:60]
    view = choose_view(frames[0], frames.shape[2], frames.shape[1])
    searched = {}
    for interval in (10, 25):
        tracker = HandTracker(HandConfig(face_redetect_calibrated=interval))
        real, calls = FaceDetector(), []
        tracker._face_detector = type("Counting", (), {"detect": lambda self, frame, near=None, thorough=True:
                                                       calls.append(1) or real.detect(frame, near, thorough)})()
        state, frames_searched = tracker.initial_state(), []
        for k, frame in enumerate(frames):
            before = len(calls)
            _, state = tracker.step(view.working_rgb(frame), state)
            if len(calls) > before:
                frames_searched.append(k)
        assert state.calibrations == 3 and state.face is not None
        searched[interval] = frames_searched
    assert searched[10] == [0, 10, 20, 30, 40, 50]
    assert searched[25] == [0, 10, 20, 45]  # three calibrations at 0, 10, 20, then every 25 frames
