"""The ``gest-drake`` command line.

Each subcommand is a pair of functions: ``_add_<name>(subparsers)`` declares its arguments and
``_run_<name>(args) -> int`` does the work. A new subcommand adds one pair and one line in
:data:`_COMMANDS`. User mistakes surface as one line on stderr and exit status 2, never a traceback
(set ``GEST_DRAKE_DEBUG=1`` to see it anyway).
"""

from __future__ import annotations

import argparse
import os
import re
import sqlite3
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from gest_drake import __version__
from gest_drake.core.gestures import GESTURES
from gest_drake.core.presets import DEFAULT, MODE_NAMES, MODES, PRESET_NAMES, PRESETS, TRAJECTORY, mode_of
from gest_drake.errors import GestDrakeError, InvalidArgument

PROG = "gest-drake"
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a reader that stopped early (| head)

# Bounds of the numeric options (README, "Commands"), checked while parsing: before any side effect.
from gest_drake.bounds import FRAME_MAX, JOBS_MAX, SEED_MAX, SSGA_BUDGET_MAX  # noqa: E402

DESCRIPTION = """\
Robot imitation of human arm gestures from monocular video, as a Drake systems diagram.

A person (here: a simulated demonstrator) performs one of {count} gestures -- {names} -- in front of a camera. The pipeline segments the hand, measures its affine
optical flow, feeds motion-tuned neurons and a motion history image, recognises the gesture (SNN +
SOM), makes a simulated 6-DOF arm imitate it (frame by frame with a GRNN, or as a trajectory planned
by SSGA-2 from a knowledge database) and scores the imitation beside the papers' tables. After Nope et al.,
"Bio-inspired system for gesture imitation applied in robotics", and Kubota et al., "Gesture
clustering and imitative behavior generation for partner robots"."""

EPILOG = """\
Start with 'gest-drake demo': dataset, training, evaluation and HTML recordings on built-in defaults.
Run 'gest-drake COMMAND --help' for a command's options. Set GEST_DRAKE_DEBUG=1 to get a traceback
instead of a one-line error."""


class _UsageError(Exception):
    """A command-line mistake found by argparse (unknown option, missing argument, bad number)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (main prints them), like every other user mistake."""

    def error(self, message: str):
        # "argument --seed: -1: must be ..." -> "--seed -1: must be ..."
        message = re.sub(r"^argument (\S+?)(/\S+)?: ", r"\1 ", message)
        raise _UsageError(f"{message} (see '{self.prog} --help')")


class _HelpFormatter(argparse.HelpFormatter):
    """Shows a default only where it says something: not on required options, flags, None defaults,
    list defaults, or help texts that give their default already."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("%(default)" in text or "default:" in text or action.required or default is None
                or isinstance(default, (bool, list)) or default is argparse.SUPPRESS):
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return f"{text} (default: %(default)s)"
        return text


def _whole(minimum: int, maximum: int) -> Callable[[str], int]:
    """An argparse type: a whole number from ``minimum`` to ``maximum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not minimum <= value <= maximum:
            raise argparse.ArgumentTypeError(f"{text}: must be a whole number from {minimum} to {maximum}")
        return value

    return parse


def _number(minimum: float, maximum: float) -> Callable[[str], float]:
    """An argparse type: a finite number from ``minimum`` to ``maximum``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is None or not minimum <= value <= maximum:  # NaN fails both comparisons
            raise argparse.ArgumentTypeError(f"{text}: must be a number from {minimum:g} to {maximum:g}")
        return value

    return parse


def _size(text: str) -> str:
    """An argparse type: WIDTHxHEIGHT within gest_drake.bounds (kept as text; the job parses it again)."""
    from gest_drake.bounds import parse_size

    try:
        parse_size(text)
    except InvalidArgument as error:
        raise argparse.ArgumentTypeError(error.problem) from None
    return text


def _add_seed(parser, what: str) -> None:
    parser.add_argument("--seed", type=_whole(0, SEED_MAX), default=0, metavar="N", help=what)


def _add_jobs(parser, what: str, default: int | None = 1, scheduler: bool = False) -> None:
    parser.add_argument("--jobs", type=_whole(1, JOBS_MAX), default=default, metavar="N", help=what)
    if scheduler:
        from gest_drake.cluster import SCHEDULER_ENV

        parser.add_argument("--scheduler", metavar="ADDRESS", default=os.environ.get(SCHEDULER_ENV) or None,
                            help="run the parallel work on the Dask cluster of this scheduler (tcp://HOST:PORT; "
                                 f"default: ${SCHEDULER_ENV}) in place of --jobs local processes; the workers need "
                                 "gest-drake, not the files (README, 'Scaling out'); same results")


# --------------------------------------------------------------------------------------------------
# dataset


def _add_dataset(subparsers) -> None:
    from gest_drake import bounds as dataset  # the dataset's bounds and defaults, without importing it

    parser = subparsers.add_parser(
        "dataset", help="render a dataset of simulated gesture videos with ground truth",
        description=f"Render takes of the simulated demonstrator performing gestures {GESTURES.describe()} (and random "
                    "motion) into OUT_DIR: manifest.json, videos/<id>.avi and truth/<id>.npz (joint angles, "
                    "hand position, size and mask per frame). Every file is written atomically; running "
                    "the same command again skips complete takes, so an interrupted run resumes.",
        formatter_class=_HelpFormatter)
    parser.add_argument("out_dir", metavar="OUT_DIR", help="dataset folder (created if missing)")
    parser.add_argument("--per-gesture", type=_whole(1, dataset.MAX_TAKES), metavar="N",
                        default=dataset.PAPER_PER_GESTURE, help=f"takes of each of the {len(GESTURES)} gestures")
    parser.add_argument("--train-per-gesture", type=_whole(0, dataset.MAX_TAKES), metavar="N",
                        default=dataset.PAPER_TRAIN_PER_GESTURE,
                        help="how many of them are for training (the rest validate)")
    parser.add_argument("--random", type=_whole(0, dataset.MAX_TAKES), metavar="N", default=0,
                        help="extra validation takes of random motion")
    _add_seed(parser, "dataset seed: the same seed, the same dataset")
    (min_w, min_h), (max_w, max_h) = dataset.MIN_SIZE, dataset.MAX_SIZE
    parser.add_argument("--size", type=_size, default="160x120", metavar="WxH",
                        help=f"video size WIDTHxHEIGHT in pixels, from {min_w}x{min_h} to {max_w}x{max_h}")
    parser.add_argument("--fps", type=_number(*dataset.FPS_RANGE), metavar="HZ", default=30.0,
                        help=f"frame rate, {dataset.FPS_RANGE[0]:g} to {dataset.FPS_RANGE[1]:g}")
    _add_jobs(parser, "takes rendered in parallel (does not change the result)", scheduler=True)
    parser.add_argument("--glove", action="store_true", help="the demonstrator wears a blue glove")
    parser.add_argument("--realism", action="store_true",
                        help="takes that look like webcam footage: full body at 1.5-4 m anywhere in the frame, short "
                             "sleeves on part of them, a furnished room with bright windows, motion blur, exposure, "
                             "white balance, noise and low-quality Motion-JPEG, gestures at 0.5-2 Hz")
    parser.add_argument("--mixed-format", action="store_true",
                        help="with --realism: each take draws its size (160x120 to 640x480) and frame rate "
                             "(15-30 fps) instead of --size and --fps")
    parser.add_argument("--negatives", type=_whole(0, dataset.MAX_TAKES), metavar="N", default=0,
                        help="takes of motions that are none of the gestures (clockwise circles, horizontal sweeps, "
                             "idle, touching the face, arms crossing), gesture 'none'")
    parser.add_argument("--quiet", action="store_true",
                        help="print nothing but errors (no progress bar, no summary)")
    parser.set_defaults(run=_run_dataset, parser=parser)


def _run_dataset(args: argparse.Namespace) -> int:
    from gest_drake.demonstrator.dataset import write_dataset

    summary = write_dataset(args.out_dir, per_gesture=args.per_gesture, train_per_gesture=args.train_per_gesture,
                            random=args.random, seed=args.seed, size=args.size, fps=args.fps, jobs=args.jobs,
                            glove=args.glove, progress=not args.quiet, realism=args.realism,
                            mixed_format=args.mixed_format, negatives=args.negatives, scheduler=args.scheduler)
    if not args.quiet:
        print(f"dataset {summary.out_dir}: {summary.planned} takes, {summary.written} written, "
              f"{summary.skipped} skipped (complete already), {summary.elapsed_s:.1f} s")
    return 0


# --------------------------------------------------------------------------------------------------
# bench


def _add_bench(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench", help="measure how fast the stages run on this machine",
        description="Wall-clock benchmarks (best of three where repeated). Suites: render (ms per frame of "
                    "the simulated camera at 160x120 and 320x240), perception (ms per frame of each "
                    "perception stage and of the whole perception diagram at 160x120 and 320x240, beside "
                    "OpenCV's DIS and Farneback dense flow on the same frames; the whole diagram and DIS also "
                    "on a shared real clip upscaled to 640x480 and 1280x720, skipped without the clips), planning (SSGA-2 wall time at the "
                    "paper's settings for T = 30 and 90, batch forward kinematics against the MultibodyPlant's), "
                    "imitation (GRNN prediction per frame, the imitation diagram's real-time factor) and dataset (writing the "
                    "default 4 x 35-take dataset into a temporary folder with the process pool, then on a Dask "
                    "LocalCluster of as many workers in the same run; about five minutes on 2 cores); on request, "
                    "tracker-real (the hand tracker against the hand annotations of the shared real clips: "
                    "$GEST_DRAKE_REAL_DATA or ../shared/data/real beside the checkout), tracker-rendered (the "
                    "hand tracker against the truth of 12 realistic takes it renders at 320x180: found, within "
                    "one hand size, on the face, face known; a few minutes) and memory (peak "
                    "resident memory of observe and imitate on a 5-minute 640x480 video and on 30 s of it: "
                    "videos are streamed; about 15 minutes on 2 cores). "
                    "Figures go to the README's benchmark table.",
        formatter_class=_HelpFormatter)
    parser.add_argument("suites", nargs="*", metavar="SUITE",
                        default=["render", "perception", "planning", "imitation", "dataset"],
                        help="which suites to run: render, perception, planning, imitation, dataset, tracker-real, "
                             "tracker-rendered, memory (default: all but tracker-real, tracker-rendered and "
                             "memory)")
    _add_jobs(parser, "parallel jobs for the dataset suite (default: all cores)", default=None)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON instead of a table")
    parser.set_defaults(run=_run_bench, parser=parser)


def _run_bench(args: argparse.Namespace) -> int:
    import json

    from gest_drake import bench

    unknown = [suite for suite in args.suites if suite not in bench.SUITES]
    if unknown:
        raise InvalidArgument("suites", f"has no suite {unknown[0]!r} (choose from {', '.join(bench.SUITES)})")
    rows = []
    for suite in args.suites:
        rows += bench.SUITES[suite](jobs=args.jobs)
    print(json.dumps([row.to_json() for row in rows], indent=2) if args.json else bench.format_table(rows))
    return 0


# --------------------------------------------------------------------------------------------------
# perception settings shared by observe, train, imitate, evaluate and figure


def _add_glove(parser, help: str = "track a blue glove instead of skin (the colour model of 'dataset --glove')"):
    parser.add_argument("--glove", action="store_true", help=help)


def _perception(args: argparse.Namespace, model=None):
    """The PerceptionConfig of a command: ``model``'s (or the defaults), the glove's colour model with
    --glove, tracker seed --seed."""
    from gest_drake.core.perception import PerceptionConfig

    config = PerceptionConfig.of_model(model) if model is not None else PerceptionConfig()
    if getattr(args, "glove", False):
        config = config.replace(colour="glove")
    return config.with_seed(args.seed)


# --------------------------------------------------------------------------------------------------
# observe


def _add_observe(subparsers) -> None:
    parser = subparsers.add_parser(
        "observe", help="run the perception diagram on a video and record what it saw per frame",
        description="Runs video_source -> hand_segmenter (HSV + SSGA-1) -> affine_flow -> tuned_neurons -> "
                    "motion_history on VIDEO and records per frame: found, centroid (image frame: x right, "
                    "y up, origin at the image centre, px), area (px), theta [v0, vx, vy, u0, ux, uy] "
                    "(px/frame) and the 36-bin MHI histogram (Eq. 4).",
        formatter_class=_HelpFormatter)
    parser.add_argument("video", metavar="VIDEO", help="a colour video file (any format OpenCV reads)")
    parser.add_argument("--out", metavar="FILE.npz", help="write the per-frame arrays here (atomically)")
    parser.add_argument("--mst", action="store_true", help="also record the MST population (T x 3 x 12 x N)")
    parser.add_argument("--json", action="store_true",
                        help="print the results as JSON Lines: one object per frame (frame, time_s, found, "
                             "centroid, area, theta, histogram, direction)")
    parser.add_argument("--offline", action="store_true",
                        help="also record the offline hand track of the file (offline_hand: found, x, y, area per "
                             "frame; offline_source): the causal track run backwards from the performing hand and "
                             "held where it rests (gest_drake.core.backtrack); the other arrays stay causal")
    parser.add_argument("--hand", choices=("either", "left", "right"), default="either",
                        help="with --offline: the person's hand that performs (left: on the picture's right); "
                             "either: the tracker's choice")
    _add_seed(parser, "seed of the SSGA-1 tracker")
    _add_glove(parser)
    parser.set_defaults(run=_run_observe, parser=parser)


def _run_observe(args: argparse.Namespace) -> int:
    import json

    from gest_drake.observe import observe
    from gest_drake.store import check_output_file, save_npz_atomic
    from gest_drake.video import check_video_file

    check_video_file(args.video)
    if args.out:
        check_output_file(args.out, "out")
    offline = None
    if args.offline:
        from gest_drake.core.backtrack import BacktrackConfig

        offline = BacktrackConfig(hand=args.hand)
    elif args.hand != "either":
        raise InvalidArgument("hand", "needs --offline (the live, causal tracker follows whichever hand moves)")
    result = observe(args.video, _perception(args), keep_mst=args.mst, progress=not args.json, offline=offline)
    from gest_drake.observe import check_hand_found, face_fallback_line

    check_hand_found(result, args.video)
    fallback = face_fallback_line(result, args.video)
    if fallback and not args.json:  # --json: each frame's "body" says it
        print(fallback, file=sys.stderr)
    if args.out:
        save_npz_atomic(args.out, **result)
    if args.json:
        for line in json_lines(result):
            print(line)
    else:
        found = result["found"]
        offline_line = (f"; offline track: found on {np.mean(result['offline_hand'][:, 0] > 0.5):.0%}"
                        if "offline_hand" in result else "")
        print(f"{args.video}: {len(found)} frames, hand found on {found.mean():.0%}{offline_line}"
              + (f"; wrote {args.out}" if args.out else ""))
    return 0


def json_lines(observation: dict):
    """The per-frame arrays of an observation (gest_drake.diagrams.run_perception) as JSON Lines: one
    object per frame, ``frame`` and ``time_s`` first."""
    import json

    count = len(observation["found"])
    fps = float(observation["fps"])
    per_frame = {key: np.asarray(value) for key, value in observation.items()
                 if key not in ("fps", "image_size") and np.ndim(value) >= 1 and len(value) == count}
    for k in range(count):
        yield json.dumps({"frame": k, "time_s": round(k / fps, 6), **{key: value[k].tolist()
                                                                      for key, value in per_frame.items()}})


# --------------------------------------------------------------------------------------------------
# demo


def _add_demo(subparsers) -> None:
    parser = subparsers.add_parser(
        "demo", help="the whole job on built-in defaults: dataset, training, evaluation, HTML recordings",
        description=f"Renders a small dataset of the simulated demonstrator ({len(GESTURES)} gestures x 8 takes and 4 takes "
                    "of random motion), trains the default preset, evaluates both presets and both imitation "
                    "modes with the automated observer (report.md beside the papers' tables), and records one "
                    "trajectory-mode imitation per gesture to a self-contained HTML file. SSGA-2 runs a quarter "
                    "of the paper's budget (250 T evaluations). Measured: 176 s of wall time, 212 CPU-seconds, "
                    "on a 2-core machine (README, Benchmarks). Running it again on the same DIR needs --force (it replaces the model, report and "
                    "recordings) and reuses the dataset.",
        formatter_class=_HelpFormatter)
    parser.add_argument("--out", default="gest-drake-demo", metavar="DIR", help="folder for everything")
    _add_jobs(parser, "worker processes (default: all cores)", default=None)
    _add_seed(parser, "seed of everything")
    parser.add_argument("--force", action="store_true",
                        help="replace the model (its knowledge database included), report and recordings of an "
                             "earlier demo in DIR (its dataset is reused)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(run=_run_demo, parser=parser)


def _run_demo(args: argparse.Namespace) -> int:
    from gest_drake.demo import run_demo

    demo = run_demo(args.out, jobs=args.jobs, seed=args.seed, progress=not args.quiet, force=args.force,
                    log=(lambda *a: None) if args.quiet else (lambda text: print(text, file=sys.stderr)))
    print(f"gest-drake demo finished in {demo.seconds:.0f} s")
    print(f"demo settings: {demo.settings}")
    print("steps: " + ", ".join(f"{name} {seconds:.0f} s" for name, seconds in demo.stages_s.items()))
    print(summary_lines(demo.results, demo.report.parent))
    for name, item in demo.html.items():
        score = "" if item.get("indicator") is None else f", Table 1 indicator {item['indicator']:.1f}"
        print(f"  {name:12s} take {item['take']}: recognised as {item['recognised']}{score}; {item['html']}")
    print("open the HTML files in a browser to watch the arm; the report has the tables and plots")
    return 0


# --------------------------------------------------------------------------------------------------
# train


def _add_train(subparsers) -> None:
    parser = subparsers.add_parser(
        "train", help="train the visuo-motor map (GRNN) and the gesture classifier (SNN + SOM) on a dataset",
        description="Observes the training takes of DATASET through the perception diagram and fits: the "
                    "GRNN visuo-motor map (per-frame features -> the demonstrator's 6 joint angles), the "
                    "5x5 SNN's Hebbian weights and the SOM gesture classifier. Writes MODEL_DIR atomically "
                    "(manifest.json, grnn.npz, snn.npz, som.npz; grnn_gesture_<g>.npz with the default "
                    "preset). Presets: 'paper' (Eq. 4 histogram, GRNN sigma 1, SOM on the SNN pulse sums, as "
                    "in the papers) and 'default' (adds the V1/MT direction distribution, hand position, size "
                    "and velocity to the GRNN with sigma by grouped cross-validation, one more GRNN per "
                    "gesture that maps a frame once the classifier has recognised that gesture, and motion "
                    "and path descriptors to the SOM).",
        formatter_class=_HelpFormatter)
    parser.add_argument("dataset", metavar="DATASET", help="a dataset folder (gest-drake dataset)")
    parser.add_argument("--out", required=True, metavar="MODEL_DIR",
                        help="model folder to write: new, empty, or a model to replace with --force")
    parser.add_argument("--force", action="store_true",
                        help="replace the model in MODEL_DIR, its knowledge database included")
    parser.add_argument("--preset", choices=PRESET_NAMES, default=DEFAULT.name, help="feature preset")
    _add_jobs(parser, "videos observed in parallel (does not change the result)", scheduler=True)
    _add_seed(parser, "seed of the trackers and the SOM")
    _add_glove(parser, "track a blue glove instead of skin (default: the dataset's own: the glove when it was "
                       "rendered with 'dataset --glove'); the model records it for imitate and evaluate")
    parser.add_argument("--videos", metavar="LABELS.csv",
                        help="your own labelled clips, added to the classifier's training (they have no joint "
                             "angles, so the GRNN learns from the takes only): a CSV with a header row and the "
                             "columns path (relative to the CSV's folder) and gesture (1-4 or its name; blank, 0 "
                             "or none: none of the four, a negative that teaches 'unidentified'); other columns "
                             "are ignored. The model's manifest records each clip's path, SHA-256 and label")
    parser.add_argument("--quiet", action="store_true", help="no progress bars, no summary")
    parser.set_defaults(run=_run_train, parser=parser)


def _run_train(args: argparse.Namespace) -> int:
    from gest_drake.training import train_model

    model, _ = train_model(args.dataset, args.out, preset=args.preset, jobs=args.jobs, seed=args.seed,
                           progress=not args.quiet, force=args.force,
                           perception=_perception(args) if args.glove else None, videos=args.videos,
                           scheduler=args.scheduler)
    if not args.quiet:
        info = model.info
        clips = info.get("videos", {}).get("clips", [])
        print(f"model {args.out}: preset {model.preset}, {info['takes']} training takes"
              + (f" + {len(clips)} labelled clips ({sum(1 for c in clips if not c['gesture'])} of none)"
                 if clips else "") + f", {info['frames']} frames, "
              f"GRNN sigma {info['grnn_sigma']:g}"
              + "".join(f", gesture {g}: {sigma:g}" for g, sigma in info.get("gesture_grnn_sigma", {}).items()))
    return 0


# --------------------------------------------------------------------------------------------------
# imitate


def _add_imitate(subparsers) -> None:
    parser = subparsers.add_parser(
        "imitate", help="watch a video, recognise the gesture and make the arm imitate it",
        description="Runs the imitation diagram on VIDEO: perception -> GRNN -> the imitator arm, with the "
                    "SNN + SOM classifier beside it. Mode 'trajectory' (Kubota et al., the default: it works "
                    "best): SSGA-2 plans the arm's trajectory for the retargeted hand path, seeded from the "
                    "knowledge database of the model (MODEL_DIR/knowledge.sqlite, improved trial after trial), "
                    "from Drake inverse kinematics and from the GRNN. Mode 'visuomotor' (Nope et al.): the arm "
                    "takes the GRNN's joint angles frame by frame. Prints the imitation's Table 1 indicator "
                    "for the recognised gesture and, with --observer, the automated observer's verdict. "
                    "--html records the arm's motion beside the observed hand path as one self-contained "
                    "HTML file (Meshcat): titled, with a legend, seen from the demonstrator's camera, looping, "
                    "with a side view. "
                    "--camera N imitates a live camera instead (cv2.VideoCapture(N), visuomotor mode): "
                    "it takes the newest frame at each frame period (dropping frames rather than falling "
                    "behind), prints a line each time the recognised gesture changes, and stops at the end "
                    "of the stream or on Ctrl-C with a summary (frames imitated, dropped, lag; exit status 0). "
                    "Tests put a fake capture device in place of the camera: set GEST_DRAKE_CAPTURE="
                    "module:callable, a factory called with N that returns an object with "
                    "cv2.VideoCapture's isOpened/read/get/release (e.g. gest_drake.sources.FakeCapture, "
                    "which plays a video at a set rate).",
        formatter_class=_HelpFormatter)
    parser.add_argument("video", metavar="VIDEO", nargs="?", help="a colour video file (or give --camera)")
    parser.add_argument("--camera", type=_whole(0, 1000), metavar="N",
                        help="imitate live from camera index N instead of a video (see above)")
    parser.add_argument("--model", required=True, metavar="MODEL_DIR", help="a model folder (gest-drake train)")
    parser.add_argument("--mode", choices=MODE_NAMES, default=TRAJECTORY.name,
                        help="imitation mode (a live --camera is always visuomotor); trajectory works best: the "
                             "automated observer recognises 91-100%% "
                             "of its imitations per gesture, 4-87%% for visuomotor (README, Table 3)")
    parser.add_argument("--observer", action="store_true",
                        help="also run the automated observer: render the imitation with the demonstrator's "
                             "nominal camera, observe it and classify it (a few seconds more)")
    parser.add_argument("--gesture", type=_gesture_argument, metavar="G",
                        help="imitate gesture G (1-4 or its name) whatever the classifier recognises (it is still "
                             "reported): for a clip whose gesture you know")
    parser.add_argument("--follow", choices=("auto", "gesture", "path"), default="auto",
                        help="trajectory mode: the arm follows the known gesture performed with the person's rhythm "
                             "and amplitude in body units (hand widths), robust to a noisy hand path ('gesture'), or "
                             "the observed hand path along the camera's rays ('path'); 'auto': the gesture for a "
                             "video file when a gesture is recognised or given")
    parser.add_argument("--html", metavar="FILE.html", help="write the Meshcat recording here")
    parser.add_argument("--meshcat", action="store_true",
                        help="show the arm live in Meshcat (prints its URL; waits for Enter before exiting)")
    parser.add_argument("--no-knowledge", action="store_true",
                        help="trajectory mode: neither read nor update the knowledge database")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    _add_seed(parser, "seed of the tracker and of SSGA-2")
    _add_glove(parser, "track a blue glove instead of skin (default: the colour model MODEL_DIR was trained with)")
    parser.set_defaults(run=_run_imitate, parser=parser)


def _run_imitate(args: argparse.Namespace) -> int:
    import json

    from gest_drake.imitation import imitate, new_meshcat
    from gest_drake.knowledge import KnowledgeBase
    from gest_drake.model import GestureModel
    from gest_drake.store import check_output_file
    from gest_drake.video import check_video_file

    if (args.video is None) == (args.camera is None):
        raise InvalidArgument("video", "give a video file or --camera N, not both" if args.video else
                              "is missing: give a video file or --camera N")
    if args.camera is not None:
        return _run_imitate_live(args)
    check_video_file(args.video)
    if args.html:
        check_output_file(args.html, "html", (".html", ".htm"))
    model = GestureModel.load(args.model)
    meshcat = None
    if args.meshcat:
        meshcat = new_meshcat()
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
    knowledge = None
    if mode_of(args.mode).plans_trajectory and not args.no_knowledge:
        knowledge = KnowledgeBase(model.knowledge_path)
    try:
        result = imitate(args.video, model, mode=args.mode, html=args.html, meshcat=meshcat, knowledge=knowledge,
                         seed=args.seed, progress=not args.json, perception=_perception(args, model),
                         observer=args.observer, gesture=args.gesture, follow=args.follow)
    finally:
        if knowledge is not None:
            knowledge.close()
    from gest_drake.observe import face_fallback_line

    fallback = face_fallback_line(result.observation, args.video)
    if fallback and not args.json:  # --json: "face_found"
        print(fallback, file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        from gest_drake.imitation import followed_line, score_lines

        given = (f" (given; recognised: {GESTURES.name(result.recognised_gesture)})" if result.gesture_given else "")
        print(f"{args.video}: {result.frames} frames, gesture {result.gesture_name}"
              f"{'' if result.gesture is None else f' ({result.gesture})'}{given}, SOM node {result.som_node}, "
              f"mode {result.mode}" + (f"; wrote {result.html}" if result.html else ""))
        for line in (*followed_line(result), *score_lines(result.gesture_name, result.indicator,
                                                           result.observer_gesture)):
            print(f"  {line}")
    if args.meshcat and sys.stdin.isatty():
        input("Meshcat is serving the arm; press Enter to exit. ")
    return 0


def _gesture_argument(text: str) -> int:
    """--gesture: 1-4 or a gesture's name (as in a labels file), not none."""
    from gest_drake.labelled_clips import parse_gesture

    gesture = parse_gesture(text)
    if not gesture:
        names = ", ".join(f"{g.id} ({g.name})" for g in GESTURES)
        raise argparse.ArgumentTypeError(f"must be one of {names}, not {text!r}")
    return gesture


def _run_imitate_live(args: argparse.Namespace) -> int:
    """``imitate --camera N``: gest_drake.live.imitate_live, a line per change of the verdict."""
    import json

    from gest_drake.imitation import new_meshcat
    from gest_drake.live import imitate_live
    from gest_drake.model import GestureModel
    from gest_drake.sources import LiveCamera

    if args.html:
        raise InvalidArgument("html", "does not apply to --camera (a live stream has no end to record)")
    if args.gesture is not None:
        raise InvalidArgument("gesture", "does not apply to --camera (the live imitation is visuomotor)")
    model = GestureModel.load(args.model)
    perception = _perception(args, model)
    with LiveCamera(args.camera) as camera:
        meshcat = None
        if args.meshcat:
            meshcat = new_meshcat()
            print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
        if not args.json:
            print(f"watching camera {args.camera} ({camera.size[0]}x{camera.size[1]}, {camera.fps:g} fps); "
                  "Ctrl-C stops", file=sys.stderr, flush=True)

        def changed(verdict: dict) -> None:
            print(json.dumps(verdict) if args.json else
                  f"frame {verdict['frame']} ({verdict['time_s']:.1f} s): {verdict['name']}", flush=True)

        summary = imitate_live(camera, model, meshcat=meshcat, perception=perception, on_change=changed)
    print(json.dumps(dict(summary=summary.to_json())) if args.json else summary.text(), flush=True)
    if args.meshcat and sys.stdin.isatty():
        input("Meshcat is serving the arm; press Enter to exit. ")
    return 0


# --------------------------------------------------------------------------------------------------
# evaluate


def _add_evaluate(subparsers) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="score imitation and recognition on a dataset's validation takes, beside the papers",
        description=f"Every validation take of DATASET, both imitation modes ({', '.join(MODE_NAMES)}), both "
                    "presets (MODEL_DIR's, and the other one trained here on the same training takes): "
                    "Nope et al.'s Table 1 indicators of the end effector's path (and of the demonstrator's "
                    "hand as the ceiling), an automated observer in place of the poll (the imitation rendered by the "
                    "take's camera and recognised by the same perception and classifier: Tables 2 and 3), "
                    "GRNN joint errors, recognition of the demonstrations (random motion should be "
                    "unidentified) and SSGA-2 statistics. Writes REPORT_DIR/report.md, results.json and PNG "
                    "plots, atomically. --jobs N gives the same results.json as --jobs 1.",
        formatter_class=_HelpFormatter)
    parser.add_argument("dataset", metavar="DATASET", help="a dataset folder (gest-drake dataset)")
    parser.add_argument("--model", required=True, metavar="MODEL_DIR", help="a model folder (gest-drake train)")
    parser.add_argument("--out", required=True, metavar="REPORT_DIR",
                        help="report folder to write: new, empty, or a report to replace with --force")
    parser.add_argument("--force", action="store_true", help="replace the report in REPORT_DIR")
    parser.add_argument("--real", metavar="DIR",
                        help="also classify the labelled real clips in DIR (DIR/labels.csv: columns path, gesture, "
                             "as for train --videos) with each preset's synthetic-only model and with "
                             "leave-one-condition-out models (the classifier trained again with the other "
                             "conditions' clips; a condition is a clip's first folder, a clip without one is its "
                             "own): 'recognised k of n' for the labelled clips, 'unidentified k of n' for the "
                             "none-clips, per clip and per gesture")
    _add_jobs(parser, "worker processes (same results)", scheduler=True)
    _add_seed(parser, "seed of trackers, SOM and SSGA-2")
    parser.add_argument("--ssga-budget", type=_whole(1, SSGA_BUDGET_MAX), default=None, metavar="N",
                        help="SSGA-2 evaluations per configuration (default: the paper's 1000)")
    parser.add_argument("--no-observer", action="store_true", help="skip the automated observer (no rendering)")
    _add_glove(parser, "track a blue glove instead of skin (default: the colour model MODEL_DIR was trained with)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars, no summary")
    parser.set_defaults(run=_run_evaluate, parser=parser)


def _run_evaluate(args: argparse.Namespace) -> int:
    from gest_drake.evaluation import evaluate

    perception = None
    if args.glove:
        from gest_drake.model import GestureModel

        perception = _perception(args, GestureModel.load(args.model))
    results = evaluate(args.dataset, args.model, args.out, real=args.real, jobs=args.jobs, seed=args.seed,
                       progress=not args.quiet, ssga_budget=args.ssga_budget, observer=not args.no_observer,
                       force=args.force, perception=perception, scheduler=args.scheduler)
    if not args.quiet:
        print(summary_lines(results, args.out))
    return 0


def summary_lines(results: dict, out) -> str:
    """A few lines of what an evaluation found (printed by evaluate and demo)."""
    lines = []
    for preset in PRESETS:
        section = results["presets"][preset.name]
        parts = [f"{preset.name + ' preset':14s}: demonstrations recognised {100 * section['human_accuracy']:.0f}%"]
        if section["random_unidentified"] is not None:
            parts.append(f"random motion unidentified {100 * section['random_unidentified']:.0f}%")
        for mode in MODES:
            table1 = section["modes"][mode.name]["table1"]
            text = (f"{mode.name} indicator mean {table1['mean']:.1f}" if table1["mean"] is not None
                    else f"{mode.name}: n/a")
            recognition = section["modes"][mode.name].get("observer_recognition")
            if recognition:
                text += f", observer recognises {np.mean(list(recognition.values())):.0f}%"
            parts.append(text)
        lines.append("; ".join(parts))
    if "real" in results:
        from gest_drake.labelled_clips import k_of_n

        for preset in PRESETS:
            real = results["real"]["presets"][preset.name]
            lines.append(f"{preset.name + ' preset':14s}: real clips, synthetic-only: recognised "
                         f"{k_of_n(real['synthetic']['recognised'])}, unidentified "
                         f"{k_of_n(real['synthetic']['unidentified'])}; leave-one-condition-out: recognised "
                         f"{k_of_n(real['leave_one_condition_out']['recognised'])}, unidentified "
                         f"{k_of_n(real['leave_one_condition_out']['unidentified'])}")
            imitation = real.get("imitation")
            if imitation:
                lines.append(f"{preset.name + ' preset':14s}: real clips imitated (indicator >= "
                             f"{results['real']['imitation_threshold']:g} and the observer agrees): "
                             + "; ".join(f"{name} {entry['k']} of {entry['n']}" for name, entry in (
                                 ("label as given", imitation["labels"]), ("synthetic-only verdict", imitation["synthetic"]),
                                 ("leave-one-condition-out verdict", imitation["leave_one_condition_out"]))))
    lines.append(f"published (Nope et al.): indicator mean {results['paper']['mean']:.1f}, poll recognition "
                 f"{np.mean(list(results['paper']['recognition'].values())):.1f}%")
    lines.append(f"report: {Path(out) / 'report.md'}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
# figure


def _add_figure(subparsers) -> None:
    from gest_drake.figures import POPULATIONS

    parser = subparsers.add_parser(
        "figure", help="draw a figure of the papers for a video (neurons: Nope et al.'s Figure 1)",
        description="neurons: runs the perception diagram on VIDEO up to frame N and draws Nope et al.'s "
                    "Figure 1 for that frame: 3 rings (slow to fast speeds, inside out) x 12 angles "
                    "(0 degrees on the right, counterclockwise) of neuron response maps, the frame with "
                    "the hand outline in the centre.",
        formatter_class=_HelpFormatter)
    parser.add_argument("kind", choices=["neurons"], help="which figure")
    parser.add_argument("video", metavar="VIDEO", help="a colour video file")
    parser.add_argument("--frame", type=_whole(0, FRAME_MAX), required=True, metavar="N",
                        help="frame index (0 = first)")
    parser.add_argument("--out", required=True, metavar="FILE.png", help="PNG file to write (atomically)")
    parser.add_argument("--population", choices=POPULATIONS, default="mst",
                        help="MST pattern neurons (the paper's figure) or V1/MT direction neurons")
    _add_seed(parser, "seed of the SSGA-1 tracker")
    parser.set_defaults(run=_run_figure, parser=parser)


def _run_figure(args: argparse.Namespace) -> int:
    from gest_drake.diagrams import build_perception_diagram, observe_frame
    from gest_drake.figures import neuron_figure
    from gest_drake.store import check_output_file
    from gest_drake.video import check_video_file

    check_video_file(args.video)
    check_output_file(args.out, "out", (".png",))
    perception = build_perception_diagram(args.video, _perception(args))
    seen = observe_frame(perception, args.frame)
    fields = perception.neurons.fields
    neuron_figure(seen[args.population], fields, args.out, frame_rgb=seen["image"], hand_mask=seen["hand_mask"],
                  population=args.population, title=f"{Path(args.video).name}, frame {args.frame}",
                  speeds=tuple(fields.config.speeds))
    print(f"wrote {args.out}")
    return 0


# --------------------------------------------------------------------------------------------------

_COMMANDS: tuple[Callable, ...] = (_add_demo, _add_dataset, _add_train, _add_imitate, _add_evaluate, _add_observe, _add_figure,
                                   _add_bench)


def build_parser() -> argparse.ArgumentParser:
    """The ``gest-drake`` argument parser with every subcommand."""
    import textwrap

    description = "\n\n".join(textwrap.fill(" ".join(paragraph.split()), 100) for paragraph in DESCRIPTION.format(
        count=len(GESTURES), names=", ".join(GESTURES.names())).split("\n\n"))
    parser = _Parser(prog=PROG, description=description, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    subparsers = parser.add_subparsers(title="commands", metavar="COMMAND", dest="command")
    for add_command in _COMMANDS:
        add_command(subparsers)
    return parser


def _spelling(parser: argparse.ArgumentParser, argument: str) -> str:
    """How the command line spells a Python parameter name (``per_gesture`` -> ``--per-gesture``)."""
    for action in parser._actions:  # argparse offers no public way to list a parser's arguments
        if action.dest == argument:
            return action.option_strings[-1] if action.option_strings else (action.metavar or argument.upper())
    return argument


def _fail(message: str, status: int = EXIT_USAGE) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``gest-drake`` with ``argv`` (default: ``sys.argv[1:]``).

    Returns:
        The exit status: 0 on success, 2 for a user mistake, 130 when interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as error:
        return _fail(str(error))
    except SystemExit as done:  # --help and --version
        return done.code if isinstance(done.code, int) else 0
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    debug = bool(os.environ.get("GEST_DRAKE_DEBUG"))
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except InvalidArgument as error:
        if debug:
            raise
        return _fail(f"{_spelling(args.parser, error.argument)} {error.problem}")
    except (GestDrakeError, ValueError) as error:
        if debug:
            raise
        return _fail(str(error))
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as error:  # a failure of the operating system on a user's file: one line, its path and cause
        if debug:
            raise
        return _fail(os_error_line(error))
    except sqlite3.Error as error:  # the knowledge database (trajectory mode), e.g. a full disk
        if debug:
            raise
        return _fail(f"the knowledge database of {getattr(args, 'model', 'the model')} failed: {error}")


def os_error_line(error: OSError) -> str:
    """ "PATH: cause" for an operating-system failure (the cause alone when it names no file)."""
    from gest_drake.store import os_error_reason

    names = [name for name in (error.filename, error.filename2) if name is not None]
    reason = os_error_reason(error)
    return f"{' -> '.join(str(name) for name in names)}: {reason}" if names else reason


def _silence_stdout() -> None:
    # The reader of our stdout is gone: drop what is still buffered instead of failing again at exit.
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    raise SystemExit(main())
