"""Benchmarks behind ``gest-drake bench``: wall-clock figures measured on this machine, never asserted
in tests. Each suite returns rows of (what, figure, unit) so the CLI can print a table or JSON."""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gest_drake.core.presets import VISUOMOTOR


@dataclass(frozen=True)
class BenchRow:
    suite: str
    what: str
    value: float
    unit: str

    def to_json(self) -> dict:
        return dict(suite=self.suite, what=self.what, value=self.value, unit=self.unit)


def _best_of(function, repeats: int, clock=time.perf_counter) -> float:
    """Least time ``clock`` measures over ``repeats`` runs of ``function``: wall time by default;
    ``time.process_time`` gives the process's CPU time (every thread of this process, user + system), which
    on a machine shared with other work is what this process itself used, unlike wall time."""
    best = np.inf
    for _ in range(repeats):
        start = clock()
        function()
        best = min(best, clock() - start)
    return best


def bench_render(sizes=((160, 120), (320, 240)), frames: int = 60) -> list[BenchRow]:
    """Milliseconds per frame of the demonstrator diagram: the camera image with sensor noise, the label
    image and the hand-only label image, as ``render_take`` evaluates them."""
    import dataclasses

    from gest_drake.demonstrator.scene import build_demonstrator_diagram
    from gest_drake.demonstrator.take import sample_take, take_seed

    rows = []
    for width, height in sizes:
        spec = dataclasses.replace(sample_take("bench", 3, "train", take_seed(0, 3, 0)), width=width, height=height)
        built = build_demonstrator_diagram(spec)
        context = built.diagram.CreateDefaultContext()
        ports = [built.diagram.GetOutputPort(name) for name in ("color_image", "label_image", "hand_only_label_image")]

        def render_all():
            for k in range(frames):
                context.SetTime(k / spec.fps)
                for port in ports:
                    port.Eval(context)

        render_all()  # warm up the renderer
        seconds = _best_of(render_all, 3)
        rows.append(BenchRow("render", f"demonstrator frame {width}x{height} (colour+noise, labels)",
                             1000 * seconds / frames, "ms/frame"))
    rows += bench_render_realistic(frames=frames)
    return rows


def bench_render_realistic(sizes=((320, 240), (640, 480)), frames: int = 60) -> list[BenchRow]:
    """Milliseconds per frame of a realistic take (``dataset --realism``: room, open hand, motion blur's
    sub-frames, the webcam pipeline, the label images), as ``render_take`` computes them: a greeting take
    whose hand moves fast enough for the motion blur to render sub-frames (their mean count is in the row)."""
    import dataclasses

    from gest_drake.demonstrator.scene import build_demonstrator_diagram
    from gest_drake.demonstrator.take import sample_take, take_seed
    from gest_drake.demonstrator.scene import blur_sample_counts, render_realistic_frames

    rows = []
    for width, height in sizes:
        spec = sample_take("bench", 1, "train", take_seed(0, 1, 0), width, height, 30.0, realism=True)
        spec = dataclasses.replace(spec, motion=dataclasses.replace(
            spec.motion, cycles=spec.motion.frequency_hz * frames / spec.fps))
        built = build_demonstrator_diagram(spec)
        render_realistic_frames(built, spec)  # warm up the renderer
        seconds = _best_of(lambda: render_realistic_frames(built, spec), 3)
        samples = blur_sample_counts(built, spec).mean()
        rows.append(BenchRow("render", f"realistic take frame {width}x{height} (motion blur: {samples:.1f} "
                             "sub-frames, webcam, labels)",
                             1000 * seconds / spec.num_frames, "ms/frame"))
    return rows


def bench_dataset(per_gesture: int = 35, train_per_gesture: int = 12, jobs: int | None = None,
                  cluster: bool = True) -> list[BenchRow]:
    """Wall time of writing the default dataset (seed 000's 4 x 35 takes) into a temporary folder with
    ``jobs`` local worker processes (gest_drake.parallel.ProcessPool), then (``cluster``) the same dataset
    on a Dask LocalCluster of ``jobs`` worker processes (gest_drake.cluster.local_cluster, its start
    included) in the same run: their ratio is the cluster's overhead, and both must give the same files."""
    from gest_drake.demonstrator.dataset import write_dataset

    jobs = jobs or os.cpu_count() or 1
    settings = dict(per_gesture=per_gesture, train_per_gesture=train_per_gesture, progress=True)
    with tempfile.TemporaryDirectory(prefix="gest-drake-bench-") as folder:
        pool_dir, cluster_dir = Path(folder) / "pool", Path(folder) / "cluster"
        start = time.perf_counter()
        summary = write_dataset(pool_dir, jobs=jobs, **settings)
        seconds = time.perf_counter() - start
        frames = _count_frames(str(pool_dir))
        rows = [BenchRow("dataset", f"write {summary.planned} takes ({frames} frames, --jobs {jobs}: process pool)",
                         seconds, "s"),
                BenchRow("dataset", "throughput", frames / seconds, "frames/s")]
        if cluster:
            from gest_drake.cluster import local_cluster

            start = time.perf_counter()
            with local_cluster(jobs) as running:
                started = time.perf_counter() - start
                write_dataset(cluster_dir, scheduler=running.scheduler_address, **settings)
                cluster_seconds = time.perf_counter() - start
            same = _same_files(pool_dir, cluster_dir)
            rows += [BenchRow("dataset", f"write {summary.planned} takes (Dask LocalCluster, {jobs} workers, its "
                                         f"{started:.1f} s start included)", cluster_seconds, "s"),
                     BenchRow("dataset", "Dask cluster / process pool (same run)", cluster_seconds / seconds, "x"),
                     BenchRow("dataset", "the cluster's files are the pool's, bit for bit (1 yes, 0 no)",
                              float(same), "")]
    return rows


def _same_files(a: Path, b: Path) -> bool:
    files = sorted(path.relative_to(a) for path in a.rglob("*") if path.is_file())
    return files == sorted(path.relative_to(b) for path in b.rglob("*") if path.is_file()) and all(
        (a / name).read_bytes() == (b / name).read_bytes() for name in files)


def _count_frames(dataset_dir: str) -> int:
    from gest_drake.demonstrator.dataset import read_manifest

    return int(sum(take["frames"] for take in read_manifest(dataset_dir)["takes"]))


def _rendered_take(width: int, height: int, gesture: int = 3):
    import dataclasses

    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed

    spec = sample_take("bench", gesture, "validation", take_seed(0, gesture, 0))
    return render_take(dataclasses.replace(spec, width=width, height=height))


def _per_frame_ms(step, count: int, repeats: int = 3) -> float:
    return 1000 * _best_of(lambda: [step(k) for k in range(count)], repeats) / count


def bench_perception(sizes=((160, 120), (320, 240))) -> list[BenchRow]:
    """Milliseconds per frame of each perception stage's core, of the whole perception diagram (Drake
    simulator included), and of OpenCV's DIS (medium preset; with OpenCV's default threads and on one
    thread) and Farneback dense optical flow, all on the same frames: one rendered rotating take per size
    (about 70 frames)."""
    import cv2

    from gest_drake.core import flow as flow_core
    from gest_drake.core import mhi as mhi_core
    from gest_drake.core import neurons as neuron_core
    from gest_drake.core.opencv_threads import one_thread
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.diagrams import build_perception_diagram, run_perception
    from gest_drake.sources import FrameArray

    rows = []
    for width, height in sizes:
        take = _rendered_take(width, height)
        frames, count, size = take.frames, len(take.frames), f"{width}x{height}"
        grey = np.stack([cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY) for frame in frames])
        perception = PerceptionConfig()
        tracker = perception.make_tracker()
        states = [tracker.initial_state()]
        observations = []
        with one_thread():
            for frame in frames:
                observation, state = tracker.step(frame, states[-1])
                observations.append(observation)
                states.append(state)
        masks = [observation.mask for observation in observations]
        thetas = [flow_core.affine_flow(grey[k - 1], grey[k], masks[k - 1]) if k and masks[k - 1].any()
                  else np.zeros(6) for k in range(count)]
        fields = neuron_core.ReceptiveFields(width, height)

        def neurons(k):
            u, v = flow_core.affine_flow_field(thetas[k], height, width)
            return neuron_core.neuron_responses(u, v, masks[max(k - 1, 0)], fields)

        responses = [neurons(k).mst for k in range(count)]
        histories = [np.zeros_like(responses[0])]
        for response in responses:
            histories.append(mhi_core.mhi_step(histories[-1], response))

        def whole_diagram():
            run_perception(build_perception_diagram(FrameArray(frames, take.spec.fps), perception))

        built = build_perception_diagram(FrameArray(frames, take.spec.fps), perception)

        def simulation_only():  # the built diagram played again from a fresh context: per-frame cost
            run_perception(built)

        dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
        # The cores run OpenCV on one thread; a loop over frames sets that once (one_thread), as the
        # diagram's simulation does, rather than on every call (which costs more than a small core's work).
        with one_thread():
            stage_ms = {
                "hand_segmenter (SSGA-1)": _per_frame_ms(lambda k: tracker.step(frames[k], states[k]), count),
                "affine_flow": _per_frame_ms(lambda k: flow_core.affine_flow(grey[k - 1], grey[k], masks[k - 1])
                                             if k and masks[k - 1].any() else None, count),
                "tuned_neurons": _per_frame_ms(neurons, count),
                "motion_history + histogram": _per_frame_ms(
                    lambda k: mhi_core.histogram(mhi_core.mhi_step(histories[k], responses[k])), count),
            }
        stage_ms.update({
            "whole perception diagram (simulation)": 1000 * _best_of(simulation_only, 3) / count,
            "whole perception diagram (incl. building it)": 1000 * _best_of(whole_diagram, 3) / count,
            "OpenCV DIS flow (medium)": _per_frame_ms(lambda k: dis.calc(grey[k - 1], grey[k], None), count),
            "OpenCV Farneback flow": _per_frame_ms(
                lambda k: cv2.calcOpticalFlowFarneback(grey[k - 1], grey[k], None, 0.5, 3, 15, 3, 5, 1.2, 0),
                count),
        })
        # The perception cores run OpenCV on one thread: DIS on one thread too, for a per-core comparison
        # beside OpenCV's default above.
        with one_thread():
            stage_ms["OpenCV DIS flow (medium), one thread"] = _per_frame_ms(
                lambda k: dis.calc(grey[k - 1], grey[k], None), count)
        rows += [BenchRow("perception", f"{what} {size}", value, "ms/frame") for what, value in stage_ms.items()]
    rows.append(BenchRow("perception", "load average (1 min) at the end of the perception rows",
                         os.getloadavg()[0], ""))
    return rows


BENCH_REAL_CLIP = "2m_Clear/clip_3.avi"  # counterclockwise circle: the hand moves on every frame


def _content_box(frames: np.ndarray, dark: int = 24) -> tuple[int, int, int, int]:
    """Rows and columns (top, bottom, left, right; end exclusive) of the picture inside black bars: the
    rows and columns whose brightest pixel over the clip exceeds ``dark``."""
    peak = frames.max(axis=(0, 3))
    rows, cols = np.flatnonzero(peak.max(axis=1) > dark), np.flatnonzero(peak.max(axis=0) > dark)
    if not len(rows) or not len(cols):
        return 0, frames.shape[1], 0, frames.shape[2]
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


def upscaled_clip(frames: np.ndarray, width: int, height: int) -> np.ndarray:
    """``frames`` (T x H x W x 3) as a ``width`` x ``height`` video: the picture inside its black bars scaled
    with OpenCV (bilinear) to fit, keeping its aspect, and centred between new black bars where the aspects
    differ (a 4:3 picture fills 640x480 and is pillarboxed in 1280x720)."""
    import cv2

    top, bottom, left, right = _content_box(frames)
    picture_h, picture_w = bottom - top, right - left
    scale = min(width / picture_w, height / picture_h)
    new_w, new_h = min(width, round(picture_w * scale)), min(height, round(picture_h * scale))
    x0, y0 = (width - new_w) // 2, (height - new_h) // 2
    out = np.zeros((len(frames), height, width, 3), np.uint8)
    for k, frame in enumerate(frames):
        out[k, y0:y0 + new_h, x0:x0 + new_w] = cv2.resize(frame[top:bottom, left:right], (new_w, new_h),
                                                          interpolation=cv2.INTER_LINEAR)
    return out


def bench_perception_real(sizes=((640, 480), (1280, 720)), clip: str = BENCH_REAL_CLIP,
                          data_dir: os.PathLike | str | None = None, repeats: int = 3) -> list[BenchRow]:
    """Milliseconds per frame of the whole perception diagram (Drake simulator included) and of OpenCV's
    DIS (medium preset; OpenCV's default threads and one thread) on the same frames, in the same run, and
    the ratio of the diagram's time to DIS's, and both on one core by CPU time (time.process_time, OpenCV on one
    thread: the issue's "<= 3.3 ms per frame on one core"): one real clip of the shared real clips
    (gest_drake.realclips.real_data_dir, ``dynamic-gestures/<clip>``, 100 frames at 20 fps) upscaled to each
    size (:func:`upscaled_clip`). Without the clips each size's row says so (value NaN). Each time is the best
    of ``repeats`` runs."""
    import cv2

    from gest_drake.core.opencv_threads import one_thread
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.diagrams import build_perception_diagram, run_perception, working_view
    from gest_drake.realclips import real_data_dir
    from gest_drake.sources import FrameArray
    from gest_drake.video import read_video, video_fps

    path = (real_data_dir() if data_dir is None else Path(data_dir)) / "dynamic-gestures" / clip
    if not path.is_file():
        return [BenchRow("perception", f"real clip upscaled to {width}x{height}: skipped, no {path} "
                         "(set GEST_DRAKE_REAL_DATA to the folder holding dynamic-gestures/)", float("nan"), "")
                for width, height in sizes]
    original, fps = read_video(path), video_fps(path)
    rows = []
    for width, height in sizes:
        frames = upscaled_clip(original, width, height)
        grey = np.stack([cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY) for frame in frames])
        count, size = len(frames), f"{width}x{height} (real clip {clip} upscaled)"
        source = FrameArray(frames, fps)
        view = working_view(source, PerceptionConfig())
        built = build_perception_diagram(source, PerceptionConfig())
        diagram_ms = 1000 * _best_of(lambda: run_perception(built), repeats) / count
        dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
        dis_ms = _per_frame_ms(lambda k: dis.calc(grey[k - 1], grey[k], None), count, repeats)
        with one_thread():
            dis_one_ms = _per_frame_ms(lambda k: dis.calc(grey[k - 1], grey[k], None), count, repeats)
            # one core: the diagram (its cores run OpenCV on one thread) and DIS on one thread, by the CPU time
            # this process used, alternating so that both see the same load
            diagram_cpu = dis_cpu = np.inf
            for _ in range(repeats):
                diagram_cpu = min(diagram_cpu, 1000 * _best_of(lambda: run_perception(built), 1, time.process_time) / count)
                dis_cpu = min(dis_cpu, 1000 * _best_of(
                    lambda: [dis.calc(grey[k - 1], grey[k], None) for k in range(count)], 1, time.process_time) / count)
        top, bottom, left, right = view.box
        rows += [BenchRow("perception", f"working view of {size}: picture {right - left}x{bottom - top} at "
                          f"{view.size[0]}x{view.size[1]} (face {view.face_height:.0f} px), scale",
                          view.scale[1], "x"),
                 BenchRow("perception", f"whole perception diagram (simulation) {size}", diagram_ms, "ms/frame"),
                 BenchRow("perception", f"OpenCV DIS flow (medium) {size}", dis_ms, "ms/frame"),
                 BenchRow("perception", f"OpenCV DIS flow (medium), one thread {size}", dis_one_ms, "ms/frame"),
                 BenchRow("perception", f"diagram / DIS (medium) {size}", diagram_ms / dis_ms, "x"),
                 BenchRow("perception", f"diagram / DIS (medium, one thread) {size}", diagram_ms / dis_one_ms, "x"),
                 BenchRow("perception", f"{width}x{height} perception, one thread, CPU ms/frame", diagram_cpu, "ms/frame"),
                 BenchRow("perception", f"OpenCV DIS flow (medium), one thread, CPU ms/frame {size}", dis_cpu, "ms/frame"),
                 BenchRow("perception", f"perception / DIS (medium), one thread, CPU {size}", diagram_cpu / dis_cpu, "x"),
                 BenchRow("perception", f"{width}x{height} perception, one thread: real time at 30 fps",
                          (1000 / 30) / diagram_cpu, "x")]
        del frames, grey, built
    rows.append(BenchRow("perception", "load average (1 min) at the end of the real-clip rows", os.getloadavg()[0], ""))
    return rows


def _smooth_reachable_path(chain, frames: int) -> np.ndarray:
    """A smooth joint trajectory inside the limits (a rotating-like sweep) for planning benchmarks."""
    t = np.arange(frames) / 30.0
    q = np.column_stack([0.6 + 0.35 * np.sin(2.2 * t), 0.3 + 0.25 * np.cos(2.2 * t), 0.1 * np.sin(1.1 * t),
                         1.2 + 0.3 * np.sin(2.2 * t + 0.5), 0.2 * np.sin(1.7 * t), 0.1 * np.cos(1.3 * t)])
    return np.clip(q, chain.position_lower, chain.position_upper)


def bench_planning(frames=(30, 90)) -> list[BenchRow]:
    """SSGA-2 at the paper's settings (population 200, 1000 T evaluations) on a reachable path, and the
    numpy batch forward kinematics against the MultibodyPlant's own on the same configurations."""
    from gest_drake.core.kinematics import forward_kinematics
    from gest_drake.core.ssga import ssga2
    from gest_drake.robot.kinematics import load_arm_chain, plant_forward_kinematics

    chain = load_arm_chain()

    def fk(q):
        return forward_kinematics(chain, q)

    rows = []
    for T in frames:
        targets = fk(_smooth_reachable_path(chain, T))
        result = {}

        def plan():
            result["r"] = ssga2(targets, fk, chain.position_lower, chain.position_upper, seed=0)

        seconds = _best_of(plan, 3)
        rows.append(BenchRow("planning", f"SSGA-2 T={T}, paper settings ({result['r'].n_evaluations} evaluations)",
                             seconds, "s"))
        rows.append(BenchRow("planning", f"SSGA-2 T={T} final f_p (unseeded)", 100 * result["r"].f_p, "cm"))
    # What imitation plans: the same with the mitt's apparent size as a fourth target column
    # (gest_drake.imitation.mitt_view: one more vector rotation per joint in every evaluation).
    from gest_drake.imitation import demonstrator_camera, mitt_view

    view = mitt_view(chain, *demonstrator_camera(160, 120))
    T = frames[-1]
    sized = view(_smooth_reachable_path(chain, T))
    seconds = _best_of(lambda: ssga2(sized, view, chain.position_lower, chain.position_upper, seed=0), 3)
    rows.append(BenchRow("planning", f"SSGA-2 T={T}, paper settings, with the apparent-size term (imitation)",
                         seconds, "s"))
    q = chain.random_configurations(2000, np.random.default_rng(0))
    batch = _best_of(lambda: fk(q), 5)
    plant = _best_of(lambda: plant_forward_kinematics(q), 1)
    rows.append(BenchRow("planning", "batch FK, 2000 configurations (numpy)", 1e6 * batch / len(q), "us/config"))
    rows.append(BenchRow("planning", "plant FK, same configurations (MultibodyPlant)", 1e6 * plant / len(q),
                         "us/config"))
    rows.append(BenchRow("planning", "plant FK / batch FK", plant / batch, "x"))
    return rows


def bench_imitation() -> list[BenchRow]:
    """GRNN prediction per frame at the default dataset's size (5,239 training frames x 53 features),
    and the whole imitation diagram's real-time factor at 30 fps (video seconds per wall second) on the
    validation takes of a small rendered dataset, without and with Meshcat recording."""
    from gest_drake.core.grnn import GRNN
    from gest_drake.demonstrator.dataset import write_dataset
    from gest_drake.imitation import imitate, new_meshcat
    from gest_drake.training import dataset_takes, train_model

    rng = np.random.default_rng(0)
    grnn = GRNN(sigma=1.0).fit(rng.random((5239, 53)), rng.random((5239, 6)))
    rows_one = rng.random((1, 53))
    per_frame = _best_of(lambda: [grnn.predict(rows_one) for _ in range(200)], 3) / 200
    rows = [BenchRow("imitation", "GRNN predict, one frame (5239 x 53 training rows)", 1000 * per_frame, "ms/frame")]
    with tempfile.TemporaryDirectory(prefix="gest-drake-bench-") as folder:
        dataset = os.path.join(folder, "dataset")
        write_dataset(dataset, per_gesture=2, train_per_gesture=1, progress=False)
        model, _ = train_model(dataset, os.path.join(folder, "model"), progress=False)
        videos = dataset_takes(dataset, "validation").video_paths()
        from gest_drake.video import read_video

        from gest_drake.diagrams import build_imitation_diagram, record_frames
        from gest_drake.sources import FrameArray

        clips = [read_video(v) for v in videos]
        seconds_of_video = sum(len(frames) for frames in clips) / 30.0

        def simulate(meshcat):
            for frames in clips:  # the diagram's simulation alone: built, then played over the video
                built = build_imitation_diagram(FrameArray(frames, 30.0), model, meshcat)
                port = built.diagram.GetOutputPort("joint_angles")
                record_frames(built.diagram, built.fps, built.num_frames, {"q": lambda c: port.Eval(c)})

        for label, meshcat in (("no Meshcat", None), ("Meshcat", new_meshcat())):
            wall = _best_of(lambda: simulate(meshcat), 2)
            rows.append(BenchRow("imitation", f"imitation diagram (visuomotor, {label}), real-time factor at 30 fps",
                                 seconds_of_video / wall, "x"))
            if meshcat is not None:
                meshcat.Delete()
        wall = _best_of(lambda: [imitate(v, model, mode=VISUOMOTOR) for v in videos], 2)
        rows.append(BenchRow("imitation", "gest-drake imitate --mode visuomotor end to end (decode, build, run, retarget), real-time "
                             "factor", seconds_of_video / wall, "x"))
    return rows


def bench_tracker_real() -> list[BenchRow]:
    """The hand tracker against the hand annotations of the shared real clips (gest_drake.realclips): found
    rate, median / 90th-percentile error in hand widths, share within one hand width, frames on the face,
    per condition and overall, on all visible annotated frames and on those where the hand moves, over all
    20 clips and over the 16 gesture clips; for the causal tracker (the perception chain's, live) and for
    the offline track of a recorded file (gest_drake.core.backtrack: backward pass and hold)."""
    from gest_drake.realclips import SEGMENTERS, measure_tracker

    rows = []
    for tracker, segment in SEGMENTERS.items():
        for clips, figures in measure_tracker(segment).items():
            for group, subsets in figures.items():
                for subset, f in subsets.items():
                    label = f"{tracker}, {clips}, {group}, {subset}"
                    rows += [BenchRow("tracker-real", f"{label}: found", 100 * f.found, "%"),
                             BenchRow("tracker-real", f"{label}: median error", f.median_error, "hand widths"),
                             BenchRow("tracker-real", f"{label}: p90 error", f.p90_error, "hand widths"),
                             BenchRow("tracker-real", f"{label}: within 1 hand width", 100 * f.within_one, "%")]
                    if subset == "all frames":
                        rows.append(BenchRow("tracker-real", f"{label}: frames on the face", f.on_face, "frames"))
    return rows


def bench_tracker_rendered(jobs: int | None = None, per_gesture: int = 2, negatives: int = 4) -> list[BenchRow]:
    """The hand tracker against the render's truth on realistic takes (gest_drake.demonstrator.tracking_check):
    ``per_gesture`` takes of each gesture and ``negatives`` negatives of ``gest-drake dataset --realism --size
    320x180 --fps 30`` (seed 0), rendered into a temporary folder: frames with the hand visible, found, within
    one hand size, on the face, and the frames on which the tracker knows the face."""
    from gest_drake.demonstrator.dataset import write_dataset
    from gest_drake.demonstrator.tracking_check import measure_dataset

    with tempfile.TemporaryDirectory(prefix="gest-drake-bench-") as folder:
        write_dataset(folder, per_gesture=per_gesture, train_per_gesture=0, size=(320, 180), fps=30.0,
                      realism=True, negatives=negatives, jobs=jobs or os.cpu_count() or 1, progress=False)
        total, _ = measure_dataset(folder)
    label = f"{total.takes} realistic 320x180 takes"
    return [BenchRow("tracker-rendered", f"{label}: frames with the hand visible", total.frames, "frames"),
            BenchRow("tracker-rendered", f"{label}: found", 100 * total.found, "%"),
            BenchRow("tracker-rendered", f"{label}: within 1 hand size", 100 * total.within_one, "%"),
            BenchRow("tracker-rendered", f"{label}: within 1 hand size, frames the hand moves on",
                     100 * total.moving_within_one, "%"),
            BenchRow("tracker-rendered", f"{label}: frames on the face", total.on_face, "frames"),
            BenchRow("tracker-rendered", f"{label}: face known", 100 * total.face_known, "% of frames")]


def long_video(path: str, seconds: float = 300.0, size=(640, 480), fps: float = 30.0) -> int:
    """Writes a long colour video (Motion-JPEG) for the memory benchmark: a rendered rotating take at
    ``size`` played forwards and backwards, over and over, for ``seconds``. Returns its frame count."""
    import cv2

    frames = _rendered_take(*size).frames
    cycle = np.concatenate([frames, frames[::-1]])
    count = int(round(seconds * fps))
    writer = cv2.VideoWriter(path, cv2.CAP_OPENCV_MJPEG, cv2.VideoWriter_fourcc(*"MJPG"), fps, tuple(size))
    try:
        for k in range(count):  # frame by frame: the benchmark itself must not hold the video
            writer.write(cv2.cvtColor(cycle[k % len(cycle)], cv2.COLOR_RGB2BGR))
    finally:
        writer.release()
    return count


# Run in the measured process: the command, then its own peak resident memory (VmHWM, Linux). The
# rusage of a child is no good here: Linux counts the parent's memory at fork into the child's maxrss.
_MEASURED = """
import sys
from gest_drake.cli import main
status = main(sys.argv[1:])
peak = next(line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print("peak_kb", peak, file=sys.stderr)
sys.exit(status)
"""


def _peak_rss_mb(arguments: list[str]) -> float:
    """Peak resident memory (MB) of ``gest-drake ARGUMENTS`` run to its end in a process of its own."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _MEASURED, *arguments], stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)
    peaks = [line.split()[1] for line in done.stderr.splitlines() if line.startswith("peak_kb ")]
    if done.returncode != 0 or not peaks:
        raise RuntimeError(f"gest-drake {' '.join(arguments)} failed (exit {done.returncode}): "
                           f"{done.stderr.strip().splitlines()[-1:] }")
    return int(peaks[-1]) / 1024.0


def bench_memory(seconds: float = 300.0) -> list[BenchRow]:
    """Peak resident memory of ``gest-drake observe`` and ``gest-drake imitate`` (visuo-motor, a small
    model) on a ``seconds``-long 640x480 video at 30 fps, each in a process of its own; beside them
    the same commands on a tenth of it, to show memory does not grow with the length. Takes a few
    minutes per command on 2 cores (perception at 640x480)."""
    from gest_drake.demonstrator.dataset import write_dataset
    from gest_drake.training import train_model

    rows = []
    with tempfile.TemporaryDirectory(prefix="gest-drake-bench-") as folder:
        write_dataset(os.path.join(folder, "dataset"), per_gesture=2, train_per_gesture=1, progress=False)
        model = os.path.join(folder, "model")
        train_model(os.path.join(folder, "dataset"), model, progress=False)
        for length in (seconds / 10, seconds):
            video = os.path.join(folder, f"long_{int(length)}s.avi")
            count = long_video(video, length)
            label = f"{length / 60:g} min 640x480 ({count} frames)" if length >= 60 else \
                f"{length:g} s 640x480 ({count} frames)"
            rows.append(BenchRow("memory", f"peak RSS, gest-drake observe, {label}",
                                 _peak_rss_mb(["observe", video, "--out", os.path.join(folder, "o.npz")]), "MB"))
            rows.append(BenchRow("memory", f"peak RSS, gest-drake imitate, {label}",
                                 _peak_rss_mb(["imitate", video, "--model", model, "--mode", VISUOMOTOR.name,
                                               "--no-knowledge"]), "MB"))
            os.remove(video)
    return rows


# Every suite is called with the CLI's --jobs; only the dataset suite runs in parallel, the others
# measure one core on purpose (per-frame costs).
SUITES = {
    "render": lambda jobs=None: bench_render(),
    "perception": lambda jobs=None: bench_perception() + bench_perception_real(),
    "planning": lambda jobs=None: bench_planning(),
    "imitation": lambda jobs=None: bench_imitation(),
    "dataset": lambda jobs=None: bench_dataset(jobs=jobs),
    "tracker-real": lambda jobs=None: bench_tracker_real(),  # not a speed: accuracy on the real clips
    "tracker-rendered": lambda jobs=None: bench_tracker_rendered(jobs),  # accuracy on realistic renders
    "memory": lambda jobs=None: bench_memory(),  # not a speed: peak memory on a 5-minute video
}


def format_table(rows: list[BenchRow]) -> str:
    width = max(len(row.what) for row in rows)
    suite_width = max(len("suite"), *(len(row.suite) for row in rows))
    lines = [f"{'suite':<{suite_width}} {'what':<{width}}  figure"]
    for row in rows:
        lines.append(f"{row.suite:<{suite_width}} {row.what:<{width}}  {row.value:10.2f} {row.unit}")
    return "\n".join(lines)
