"""Realistic takes (``dataset --realism``) and the negatives (``--negatives``): their promised properties,
measured on the sampled specs, the kinematic truth and tiny rendered takes; and the default dataset
unchanged."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import numpy as np
import pytest

from gest_drake.core.camera import image_to_pixel
from gest_drake.core.noise import frame_rng
from gest_drake.core.webcam import WebcamLook, apply_webcam
from gest_drake.demonstrator.dataset import make_settings, plan_dataset
from gest_drake.demonstrator.negatives import NEGATIVE_KINDS, NONE, WEBCAM_NEGATIVE_KINDS
from gest_drake.demonstrator.take import TakeSpec, sample_negative_take, sample_take, take_seed
from gest_drake.demonstrator.webcam import DISTANCE_M, MIXED_FPS, MIXED_SIZES
from gest_drake.errors import InvalidArgument

# sha256 of the JSON of plan_dataset(per_gesture=3, train_per_gesture=1, random=2) computed with the code of
# main at 0e487e3, before realistic takes existed: the default takes' draws must never change. The draws
# come from numpy's Generator, whose streams numpy may change between releases: this hash is 0e487e3's
# under numpy 2.4.6 (the 2026-12-17 hash, b56cc83d..., was made under the numpy of that day). The same
# code at 0e487e3 gives this hash under numpy 2.4.6, so a mismatch here is our change, not numpy's.
DEFAULT_PLAN_SHA256 = "afa56728a2a96b67385c10ef050ca1120619b86be3eca3234b9a3ae090124313"


def _plan_hash(takes) -> str:
    return hashlib.sha256(json.dumps([t.to_json() for t in takes], sort_keys=True).encode()).hexdigest()


def test_default_takes_are_unchanged():
    takes = plan_dataset(per_gesture=3, train_per_gesture=1, random=2)
    assert _plan_hash(takes) == DEFAULT_PLAN_SHA256
    assert all("realism" not in t.to_json() for t in takes)
    assert set(make_settings().to_json()) == {"per_gesture", "train_per_gesture", "random", "seed", "width",
                                              "height", "fps", "glove", "codec"}


def test_realistic_takes_keep_the_person_and_change_the_filming():
    default = plan_dataset(per_gesture=2, train_per_gesture=1)
    real = plan_dataset(per_gesture=2, train_per_gesture=1, realism=True)
    for d, r in zip(default, real):
        assert (r.take_id, r.seed, r.gesture, r.skin_rgb, r.arm_scale) == (d.take_id, d.seed, d.gesture, d.skin_rgb,
                                                                            d.arm_scale)
        assert r.realism is not None and r.camera_distance != d.camera_distance
        assert TakeSpec.from_json(json.loads(json.dumps(r.to_json()))) == r


def _realistic_specs(count=60, mixed_format=True):
    return [sample_take(f"g{1 + k % 4}", 1 + k % 4, "train", take_seed(7, 1 + k % 4, k), realism=True,
                        mixed_format=mixed_format) for k in range(count)]


def test_framing_format_and_performance_ranges():
    specs = _realistic_specs()
    distances = np.array([s.camera_distance for s in specs])
    assert distances.min() >= DISTANCE_M[0] and distances.max() <= DISTANCE_M[1]
    assert distances.max() - distances.min() > 1.5  # the whole range is used
    sizes = {(s.width, s.height) for s in specs}
    assert sizes <= set(MIXED_SIZES) and len(sizes) >= 3
    assert all(160 <= w <= 640 and 120 <= h <= 480 for w, h in sizes)
    rates = {s.fps for s in specs}
    assert rates <= set(MIXED_FPS) and min(rates) >= 15 and max(rates) <= 30 and len(rates) >= 3
    frequencies = np.array([s.motion.frequency_hz for s in specs])
    assert frequencies.min() >= 0.25 and frequencies.max() <= 2.0 and np.ptp(frequencies) > 1.0
    # fanning and rotating as slow as the real clips' person (0.25-0.6 Hz) too; greeting, closer/away >= 0.5
    slow = [s.gesture for s in specs if s.motion.frequency_hz < 0.5]
    assert slow and set(slow) <= {2, 3}
    amplitudes = np.array([s.motion.amplitude for s in specs])
    assert np.ptp(amplitudes) > 0.4
    # Without --mixed-format the size and rate are the dataset's.
    assert {(s.width, s.height, s.fps) for s in _realistic_specs(8, mixed_format=False)} == {(160, 120, 30.0)}
    sleeves = [s.realism.sleeves for s in specs]
    assert 0.3 < sleeves.count("short") / len(sleeves) < 0.9


def test_the_person_is_anywhere_in_the_frame():
    from gest_drake.demonstrator.scene import kinematic_truth

    specs = _realistic_specs(24, mixed_format=False)
    # The face's position as a share of the half width and half height (image frame, centre 0).
    positions = np.array([kinematic_truth(s)["face_px"][0] / [s.width / 2, s.height / 2] for s in specs])
    assert np.all(np.abs(positions) < 1.0)  # in the frame
    # not always at one place (0.59 and 0.6+ across, the head 1.25x: demonstrator.webcam.HEAD_SCALE)
    assert np.ptp(positions[:, 0]) > 0.5 and np.ptp(positions[:, 1]) > 0.4


def _tiny(spec: TakeSpec, seconds: float = 0.6, size=(96, 72), fps=15.0) -> TakeSpec:
    # the performance alone, without the person's lead-in from rest (a few frames of the motion)
    style = {k: v for k, v in spec.motion.style.items() if k == "variant"}
    motion = dataclasses.replace(spec.motion, cycles=spec.motion.frequency_hz * seconds, style=style)
    return dataclasses.replace(spec, width=size[0], height=size[1], fps=fps, motion=motion)


def _first(predicate, gesture=1):
    for k in range(100):
        spec = sample_take("t", gesture, "train", take_seed(3, gesture, k), realism=True)
        if predicate(spec):
            return spec
    raise AssertionError("no such take in 100 seeds")


@pytest.fixture(scope="module")
def short_sleeved():
    from gest_drake.demonstrator.scene import render_take

    spec = _tiny(_first(lambda s: s.realism.sleeves == "short" and s.camera_distance < 2.5), size=(128, 96))
    return render_take(spec)


def test_short_sleeves_show_skin_forearms(short_sleeved):
    from gest_drake.demonstrator.scene import ARM_SKIN_LABEL, FACE_LABEL, build_demonstrator_diagram

    truth = short_sleeved.truth
    assert np.mean(truth["arm_skin_area_px"] > 0) > 0.8
    # The forearm's pixels (per the label image) have the colour of the face's, not of the shirt's.
    built = build_demonstrator_diagram(short_sleeved.spec)
    context = built.diagram.CreateDefaultContext()
    labels = built.diagram.GetOutputPort("label_image").Eval(context).data[:, :, 0]
    colour = built.diagram.GetOutputPort("clean_color_image").Eval(context).data[:, :, :3].astype(float)
    arm, face = labels == ARM_SKIN_LABEL, labels == FACE_LABEL
    assert arm.sum() >= 5 and face.sum() >= 5

    def chroma(mask):
        rgb = colour[mask].mean(axis=0)
        return rgb / rgb.sum()

    skin = np.asarray(short_sleeved.spec.skin_rgb) / np.sum(short_sleeved.spec.skin_rgb)
    shirt = np.asarray(short_sleeved.spec.shirt_rgb) / np.sum(short_sleeved.spec.shirt_rgb)
    assert np.linalg.norm(chroma(arm) - chroma(face)) < 0.05
    assert np.linalg.norm(chroma(arm) - skin) < np.linalg.norm(chroma(arm) - shirt)


def test_long_sleeves_show_no_forearm_skin():
    from gest_drake.demonstrator.scene import render_take

    rendered = render_take(_tiny(_first(lambda s: s.realism.sleeves == "long"), seconds=0.3))
    assert not rendered.truth["arm_skin_area_px"].any()


def test_truth_of_a_realistic_take_is_complete_and_right(short_sleeved):
    truth, frames = short_sleeved.truth, short_sleeved.frames
    T, H, W = frames.shape[:3]
    for key in ("joint_angles", "hand_px", "hand_area_px", "hand_mask", "hand_visible_fraction",
                "hand_fully_visible", "face_px", "face_area_px", "shoulder_px", "camera_K", "X_WC"):
        assert key in truth
        assert np.all(np.isfinite(np.asarray(truth[key], float)))
    assert truth["hand_mask"].shape == (T, H, W)
    np.testing.assert_array_equal(truth["hand_area_px"], truth["hand_mask"].sum(axis=(1, 2)))
    # Where the hand is fully visible, its mask's centroid lies near the projected hand centre.
    for k in np.flatnonzero(truth["hand_fully_visible"]):
        rows, cols = np.nonzero(truth["hand_mask"][k])
        u, v = image_to_pixel(truth["hand_px"][k], W, H)
        assert np.hypot(cols.mean() - u, rows.mean() - v) < 0.6 * np.sqrt(truth["hand_area_px"][k]) + 2
    assert truth["face_area_px"].min() > 0


def test_realistic_takes_are_reproducible_bit_for_bit(short_sleeved):
    from gest_drake.demonstrator.scene import render_take

    again = render_take(TakeSpec.from_json(json.loads(json.dumps(short_sleeved.spec.to_json()))))
    np.testing.assert_array_equal(again.frames, short_sleeved.frames)
    for key, value in short_sleeved.truth.items():
        np.testing.assert_array_equal(again.truth[key], value)


def test_webcam_pipeline_clips_highlights_and_adds_noise():
    rng = np.random.default_rng(0)
    flat = np.full((48, 64, 3), 200, np.uint8)
    bright = apply_webcam(flat, WebcamLook(exposure_ev=1.5, jpeg_quality=90), rng)
    assert bright.min() >= 250  # overexposed: clipped to white
    noisy = apply_webcam(flat, WebcamLook(read_noise=4.0, jpeg_quality=90), rng)
    assert 1.0 < noisy.astype(float).std() < 8.0
    warm = apply_webcam(flat, WebcamLook(white_balance=(1.2, 1.0, 0.8), jpeg_quality=90), rng).mean(axis=(0, 1))
    assert warm[0] > warm[1] > warm[2]
    same = [apply_webcam(flat, WebcamLook(read_noise=4.0), frame_rng(5, 2)) for _ in range(2)]
    np.testing.assert_array_equal(*same)


def test_motion_blur_smears_a_fast_hand():
    from gest_drake.demonstrator.scene import render_take

    fast = _first(lambda s: s.realism.shutter > 0.8 and s.motion.frequency_hz > 1.4, gesture=3)
    rendered = render_take(_tiny(fast, seconds=0.4, size=(160, 120), fps=15.0))
    assert rendered.truth["blur_samples"].max() >= 2


def _path(spec):
    from gest_drake.demonstrator.scene import kinematic_truth

    truth = kinematic_truth(spec)
    return truth["hand_px"], truth


def _signed_area(path):
    x, y = path[:, 0], path[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def _negative(kind, k=0, **kwargs):
    return sample_negative_take("n", kind, "validation", take_seed(2, NONE, k), **kwargs)


@pytest.mark.parametrize("k", range(3))
def test_negatives_differ_from_the_gestures(k):
    width = 160
    # Clockwise on screen (image frame: y up), where rotating goes counterclockwise.
    circle, _ = _path(_negative("circle_cw", k))
    rotating, _ = _path(sample_take("r", 3, "train", take_seed(2, 3, k)))
    assert _signed_area(circle) < 0 < _signed_area(rotating)
    # The sweep: a horizontal stroke of the straight arm at about shoulder height.
    sweep, truth = _path(_negative("sweep", k))
    assert np.ptp(sweep[:, 0]) > 2.5 * np.ptp(sweep[:, 1])
    assert np.abs(sweep[:, 1] - truth["shoulder_px"][:, 1]).max() < 0.25 * width
    # Idle: the hand barely moves, below the shoulder.
    idle, truth = _path(_negative("idle", k))
    assert np.ptp(idle, axis=0).max() < 0.08 * width and np.all(idle[:, 1] < truth["shoulder_px"][:, 1])
    # Touching the face: the hand reaches the face and rests there.
    touch, truth = _path(_negative("face_touch", k))
    near = np.linalg.norm(touch - truth["face_px"], axis=1) < 0.12 * width
    assert near.mean() > 0.15
    # Arms crossing: the right hand crosses the body's midline (the face's x) to the other side.
    cross, truth = _path(_negative("arms_cross", k))
    assert cross[:, 0].max() > truth["face_px"][0, 0]
    assert _path(sample_take("g", 1, "train", take_seed(2, 1, k)))[0][:, 0].max() < truth["face_px"][0, 0]


def test_negatives_in_a_dataset_plan():
    takes = plan_dataset(per_gesture=4, train_per_gesture=2, negatives=10, realism=True)
    negatives = [t for t in takes if t.gesture == NONE]
    assert [t.take_id for t in negatives] == [f"none_{i:03d}" for i in range(10)]
    kinds = list(WEBCAM_NEGATIVE_KINDS) * 2
    assert [t.motion.random_terms["negative"] for t in negatives] == kinds[:10]
    default = [t for t in plan_dataset(per_gesture=4, train_per_gesture=2, negatives=10) if t.gesture == NONE]
    assert [t.motion.random_terms["negative"] for t in default] == list(NEGATIVE_KINDS) * 2
    assert [t.split for t in negatives] == ["train"] * 5 + ["validation"] * 5
    assert len({t.seed for t in takes}) == len(takes)
    assert all(t.realism is not None for t in negatives)
    # Adding negatives leaves the gestures' takes as they were.
    assert takes[:16] == plan_dataset(per_gesture=4, train_per_gesture=2, realism=True)
    settings = make_settings(per_gesture=4, train_per_gesture=2, negatives=10, realism=True).to_json()
    assert settings["negatives"] == 10 and settings["realism"] is True
    with pytest.raises(InvalidArgument, match="mixed_format"):
        make_settings(mixed_format=True)
    with pytest.raises(InvalidArgument, match="negatives"):
        make_settings(negatives=-1)


def test_a_realistic_take_written_and_read_back(tmp_path):
    from gest_drake.demonstrator.dataset import load_take, write_take

    (tmp_path / "videos").mkdir()
    (tmp_path / "truth").mkdir()
    spec = _tiny(_negative("face_touch", 1, realism=True), seconds=0.4)
    write_take(spec.to_json(), str(tmp_path))
    from gest_drake.demonstrator.dataset import _manifest
    from gest_drake.store import write_json_atomic

    write_json_atomic(tmp_path / "manifest.json", _manifest(make_settings(negatives=1, realism=True), [spec], True))
    frames, truth = load_take(tmp_path, spec.take_id)
    assert frames.shape == (spec.num_frames, spec.height, spec.width, 3)
    assert truth["arm_skin_area_px"].shape == (spec.num_frames,)
    # a negative is one of the split's takes that train / evaluate use, as label 0 (unidentified)
    from gest_drake.training import dataset_takes

    assert dataset_takes(tmp_path, "validation").labels == [0]


def test_cli_refuses_mixed_format_without_realism(tmp_path, capsys):
    from gest_drake import cli

    out_dir = tmp_path / "ds"
    assert cli.main(["dataset", str(out_dir), "--mixed-format"]) == 2
    assert cli.main(["dataset", str(out_dir), "--realism", "--negatives", "-1"]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 2 and "mixed" in errors[0] and "realism" in errors[0] and "negatives" in errors[1]
    assert not out_dir.exists()


# ---------------------------------------------------------------------------------- webcam performances
# The shared real clips' person (measured on their tracked hand path, in widths of the Haar face box,
# ~0.16 m on a person): "vertical" moves the hand 2.6-3.6 face widths (0.42-0.58 m) up and down at
# 0.25-0.6 Hz, the circles are 1.5-2.5 face widths (0.25-0.4 m) across. Realistic takes must cover that.
REAL_VERTICAL_M = (0.42, 0.58)
REAL_CIRCLE_M = (0.25, 0.40)


def _cycles_truth(spec):
    """The kinematic truth of a take over its cycles alone (after the lead-in, before any lowering):
    hand path in the image (px, y up), the hand in world (m), and the frame times."""
    from gest_drake.demonstrator.motion import performance_envelope
    from gest_drake.demonstrator.scene import _demonstrator_plant, kinematic_truth

    truth = kinematic_truth(spec)
    plant = _demonstrator_plant(spec)
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("hand_center")
    world = []
    for q in truth["joint_angles"]:
        plant.SetPositions(context, q)
        world.append(frame.CalcPoseInWorld(context).translation())
    on = performance_envelope(spec.motion, spec.times) >= 1.0
    return truth["hand_px"][on], np.asarray(world)[on], spec.times[on], truth


def _webcam_takes(gesture, count=24, seed=11):
    return [sample_take(f"g{gesture}", gesture, "train", take_seed(seed, gesture, k), realism=True)
            for k in range(count)]


def _roundness(path):
    """Minor over major axis of the path's covariance ellipse: 1 for a circle, 0 for a line."""
    low, high = np.linalg.eigvalsh(np.cov((path - path.mean(axis=0)).T))
    return float(np.sqrt(low / high))


def _tempo_hz(times, signal):
    """The strongest frequency of ``signal`` (periodogram on a fine grid, 0.1-3 Hz)."""
    grid = np.linspace(0.1, 3.0, 600)
    centred = signal - signal.mean()
    power = np.abs(np.exp(-2j * np.pi * grid[:, None] * times[None]) @ centred) ** 2
    return grid[int(np.argmax(power))]


def test_webcam_fanning_is_a_hand_up_and_down_at_the_real_clips_extent():
    from gest_drake.demonstrator.gestures import WEBCAM_VARIANTS

    takes = _webcam_takes(2)
    variants = {t.motion.style["variant"] for t in takes}
    assert variants == set(WEBCAM_VARIANTS["hand_fan"])  # the paper's hand fan and both whole-arm variants
    heights = []
    for spec in takes:
        path, world, times, _ = _cycles_truth(spec)
        width, height = np.ptp(path, axis=0)
        # taller than wide on screen (the paper's hand fan, elbow and wrist, the least so)
        assert height > (1.1 if spec.motion.style["variant"] == "hand_fan" else 2.0) * width, (spec.motion.style, width,
                                                                                               height)
        travel = np.ptp(world[:, 2])
        if spec.motion.style["variant"] != "hand_fan":
            heights.append(travel)
            assert 0.2 <= travel <= 0.8, (spec.motion.style, travel)  # a whole arm's travel, not more
        # its tempo, measured on the path, is the drawn one, within the realistic range
        assert 0.25 <= spec.motion.frequency_hz <= 2.0 and spec.motion.cycles >= 1.25
        assert abs(_tempo_hz(times, path[:, 1]) - spec.motion.frequency_hz) < 0.15 * spec.motion.frequency_hz + 0.05
    # the whole-arm variants cover the real clips' measured extent
    assert min(heights) < REAL_VERTICAL_M[0] and max(heights) > REAL_VERTICAL_M[1]


def test_webcam_rotating_is_a_counterclockwise_circle_at_the_real_clips_size():
    from gest_drake.demonstrator.gestures import WEBCAM_VARIANTS

    takes = _webcam_takes(3)
    assert {t.motion.style["variant"] for t in takes} == set(WEBCAM_VARIANTS["arm_circle"])
    sizes = []
    for spec in takes:
        path, world, times, _ = _cycles_truth(spec)
        assert _signed_area(path) > 0, spec.motion.style  # counterclockwise on screen (y up)
        # a circle, not a thin loop (0.38 at the least: a person at the frame's edge faces the camera, which
        # is turned to its framing by up to ~35 degrees, so the circle's width is foreshortened by cos(yaw))
        assert _roundness(path) > 0.35, spec.motion.style
        sizes.append(max(np.ptp(world[:, 0]), np.ptp(world[:, 2])))
        assert abs(_tempo_hz(times, path[:, 0]) - spec.motion.frequency_hz) < 0.15 * spec.motion.frequency_hz + 0.05
    assert min(sizes) < REAL_CIRCLE_M[0] and max(sizes) > REAL_CIRCLE_M[1]
    # slow like the real clips' person as well as fast
    tempos = [t.motion.frequency_hz for t in takes]
    assert min(tempos) < 0.45 and max(tempos) > 1.2


def test_webcam_takes_start_from_the_arm_at_rest():
    takes = _webcam_takes(2, count=12) + _webcam_takes(3, count=12)
    led = [t for t in takes if "raise_s" in t.motion.style]
    assert 0.5 * len(takes) < len(led) < len(takes)  # most takes, not all
    for spec in led:
        _, _, _, truth = _cycles_truth(spec)
        # the first frame: the hand hangs below the shoulder; the take lasts lead-in + cycles + ending
        assert truth["hand_px"][0, 1] < truth["shoulder_px"][0, 1] - 0.05 * spec.height
        assert spec.num_frames == int(round(spec.motion.duration_s * spec.fps))
        assert spec.motion.duration_s > spec.motion.cycles / spec.motion.frequency_hz


def test_webcam_negatives_at_the_real_clips_scale():
    from gest_drake.demonstrator.negatives import sample_webcam_negative

    for k in range(6):
        circle = sample_negative_take("n", "circle_cw", "validation", take_seed(5, NONE, k), realism=True)
        path, world, _, _ = _cycles_truth(circle)
        assert _signed_area(path) < 0, circle.motion.style  # clockwise on screen, both variants
        assert _roundness(path) > 0.4, circle.motion.style
        sweep = sample_negative_take("n", "sweep", "validation", take_seed(5, NONE, 10 + k), realism=True)
        path, world, _, _ = _cycles_truth(sweep)
        assert np.ptp(path[:, 0]) > 2.5 * np.ptp(path[:, 1]) and np.ptp(world[:, 0]) > 0.25  # wide, whole arm
        for spec in (circle, sweep):
            assert 0.25 <= spec.motion.frequency_hz <= 2.0 and spec.motion.cycles >= 1.25
    variants = {sample_negative_take("n", "circle_cw", "validation", take_seed(5, NONE, k), realism=True)
                .motion.style["variant"] for k in range(12)}
    assert variants == {"arm_circle", "arm_side_circle"}
    shrug = sample_negative_take("n", "shrug", "validation", take_seed(5, NONE, 3), realism=True)
    _, _, _, truth = _cycles_truth(shrug)
    # the forearm comes up and out to the side of the body, to about the shoulder's height, and back
    assert truth["hand_px"][:, 1].max() > truth["shoulder_px"][0, 1] - 0.1 * shrug.height
    assert truth["hand_px"][0, 1] < truth["shoulder_px"][0, 1] - 0.05 * shrug.height
    with pytest.raises(ValueError, match="shrug"):
        sample_webcam_negative("wave", np.random.default_rng(0))
