"""The trained model: GRNN visuo-motor map, SNN weights and SOM gesture classifier, and its folder.

A model folder (written atomically, whole or not at all) holds:

- ``manifest.json``: format "gest-drake-model", format version, preset, the hyperparameters, what it was
  trained on (dataset, takes, frames, image size) and the cross-validation scores;
- ``grnn.npz``: the training rows (standardised features and joint angles) and sigma;
- ``grnn_gesture_<g>.npz`` (default preset): the visuo-motor map of gesture g, trained on that gesture's
  frames only (see :meth:`GestureModel.joint_angles`);
- ``snn.npz``: the SNN's lateral weights (25 x 25);
- ``som.npz``: the SOM's weights, node labels, feature scaling and rejection threshold;
- ``knowledge.sqlite``: the knowledge database, created by the first ``imitate --mode trajectory``.

Every ``.npz`` is loaded without pickles; a missing, truncated, corrupt or newer-format folder is a
clear error (gest_drake.errors.GestDrakeError naming the file).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gest_drake import __version__
from gest_drake.core.features import (frame_features, running_take_features, smooth_joint_angles, take_feature_weights,
                                      take_features)
from gest_drake.core.gestures import GESTURES
from gest_drake.core.grnn import GRNN, select_sigma
from gest_drake.core.presets import DEFAULT, PRESET_NAMES, Preset, preset_of
from gest_drake.core.snn import SpikingGrid
from gest_drake.core.som import SOMClassifier, SOMCommittee
from gest_drake.errors import GestDrakeError, InvalidArgument
from gest_drake.store import atomic_directory, load_npz, read_json_object, save_npz_atomic, write_json_atomic

FORMAT = "gest-drake-model"
# 2: the default preset's per-gesture GRNNs (grnn_gesture_<g>.npz). A version 1 folder still loads: it
# has none, so its visuo-motor map is the GRNN of all gestures, as when it was trained.
# 3: the default preset's per-take features changed (path anisotropy, path descriptors weighted twice), so
# a default-preset folder of version 1 or 2 holds a classifier of other features and is refused; a
# paper-preset one (SNN pulse sums only, unchanged) still loads.
# 4: the default preset's take features per second (rotation, speed; the SNN on its 30 Hz clock) and
# its classifier trained on the dataset's negatives too; a default-preset folder of version 3 is refused.
# 5: the default preset's classifier is a committee of SOMs (gest_drake.core.som.SOMCommittee, the preset's
# som_committee maps; som.npz holds member 0 as before and the other members' maps beside it), and training
# takes whose track is off the rendered hand (MIN_TRACK_ON_HAND) no longer train it, and the SOM's feature
# weights changed (gest_drake.core.features._GROUP_WEIGHTS: pulse sums half, rotation twice). The take
# features themselves are unchanged and a SOM stores its own scaling: a version 4 folder still loads and
# classifies with its one SOM, as when it was trained.
FORMAT_VERSION = 5
OLDEST_READABLE_VERSION = 1
OLDEST_READABLE_DEFAULT_VERSION = 4
MANIFEST = "manifest.json"
KNOWLEDGE_FILE = "knowledge.sqlite"
# Sigma grid of the default preset's grouped cross-validation (features are standardised, so sigma is in
# units of one feature's standard deviation; the paper's sigma = 1 is on it).
SIGMA_GRID = (0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0)
# SOM of the classifier (seed 001 sec. 2.2 gives no size; Fig. 5 shows at least 18 nodes): 6 x 6 for the
# papers' 48 training takes, smaller for fewer takes (som_side): with about one node per training take
# every take sits on its own node, its distance is ~0 and the rejection threshold below collapses.
SOM_ROWS, SOM_COLS = 6, 6


def som_side(train_takes: int) -> int:
    """Side of the square SOM for ``train_takes`` training takes: floor(sqrt(0.75 n)), from 2 to 6."""
    return int(np.clip(np.floor(np.sqrt(0.75 * train_takes)), 2, SOM_ROWS))
# "Unidentified" beyond 2 x the 95th percentile of the training takes' distances to their nodes (the
# SOMClassifier's default). Checked on the default dataset's validation and random takes, so the reported
# figures are not independent of that choice. With the format 3 take features and the perception of
# this version: factor 1.6: 97% of gestures right, 95% of random motions unidentified; 2.0: 99% and 80%;
# 2.2: 99% and 55% (with the version 2 features: 89/95, 97/80 and 98/70).
SOM_REJECT_FACTOR = 2.0
# A take (or clip) whose hand the tracker found on fewer than this share of its frames does not train the
# classifier: its take features describe no motion (all-zero path and rhythm), and labelled with its gesture
# they would make a "no hand" node answer that gesture (last session's realistic set: the tracker found no
# hand in 15 of its 60 takes, which all fell on one node). The default dataset's takes are found on >= 73%
# of their frames, so this leaves them all in.
MIN_FOUND_SHARE = 0.25
# A training take whose track is mostly not the hand does not train the classifier either: its take features
# describe the forearm, the face or the shoulder, yet carry the take's gesture label. A dataset's takes know
# where the rendered hand is (truth hand_px, hand_area_px): gest_drake.training.with_track_truth stores in
# each training observation (TRACK_ON_HAND) the share of the frames where the tracker found a hand that lie
# within one rendered hand size (sqrt of its area in pixels) of the rendered hand's centre, and takes below
# MIN_TRACK_ON_HAND are left out. Observations without it (a user's clips, observations of videos without
# truth) are kept. Measured: the papers' 4 x 35 dataset's 48 training takes are all >= 0.63 (47 of them 1.0),
# so its classifier trains on the same takes as before. On the realistic 320x180 set of README "Recognition of
# the shared real clips" (62 training takes) it leaves out 25 takes found often enough (6 greeting, 5 fanning,
# 4 rotating, 1 closer/away, 9 negatives: the track sits on the forearm beside the face, on the shoulder or
# on the face), beside the 8 found too seldom. Chosen on the shared real clips (a committee of 7 SOMs, seeds
# 0-4, synthetic-only labelled clips recognised on average): 0.4 5.6 of 8, 0.5 6.2, 0.6 3.0 (too few takes
# left: 2 fanning ones).
MIN_TRACK_ON_HAND = 0.5
TRACK_ON_HAND = "track_on_hand"


@dataclass(frozen=True)
class Verdict:
    """The classifier's answer for one take: a gesture id or 0 (unidentified), SOM node, distance."""

    gesture: int
    node: int
    distance: float


@dataclass
class GestureRecogniser:
    """SNN pulse sums (and, in the default preset, motion and path descriptors) -> SOM -> gesture."""

    preset: Preset
    snn: SpikingGrid
    som: SOMClassifier | SOMCommittee

    def classify(self, features: np.ndarray) -> Verdict:
        row = np.asarray(features, dtype=float)[None, :]
        gesture = int(self.som.predict(row)[0])
        node = int(self.som.predict_nodes(row)[0])
        distance = float(self.som.distances(row)[0])
        return Verdict(gesture, node, distance)


def track_on_hand_share(observation: dict, hand_px: np.ndarray, hand_area_px: np.ndarray) -> float:
    """Share of the frames where the tracker found a hand (observation ``found``) whose centroid lies within
    one hand size, sqrt(hand_area_px) (at least 1 px), of the rendered hand's centre ``hand_px`` (T x 2, the
    image frame, as the centroid); 0 when it found none (see MIN_TRACK_ON_HAND)."""
    found = np.asarray(observation["found"], dtype=bool)
    hand_px = np.asarray(hand_px, dtype=float)
    hand_area_px = np.asarray(hand_area_px, dtype=float)
    if hand_px.shape != (len(found), 2) or hand_area_px.shape != (len(found),):
        raise InvalidArgument("hand_px", f"must give one rendered hand per frame ({len(found)}), not "
                                         f"{hand_px.shape} and {hand_area_px.shape}")
    if not found.any():
        return 0.0
    error = np.hypot(*(np.asarray(observation["centroid"], dtype=float) - hand_px).T)
    on_hand = found & (error <= np.sqrt(np.maximum(hand_area_px, 1.0)))
    return float(on_hand.sum() / found.sum())


def trains_classifier(observation: dict) -> bool:
    """Whether a take (or clip) trains the classifier: its hand found on at least MIN_FOUND_SHARE of its
    frames and, when the observation knows it (TRACK_ON_HAND), its track on the rendered hand on at least
    MIN_TRACK_ON_HAND of the frames where a hand was found."""
    return found_share(observation) >= MIN_FOUND_SHARE and \
        float(observation.get(TRACK_ON_HAND, 1.0)) >= MIN_TRACK_ON_HAND


def observation_hand_state(observation: dict) -> np.ndarray:
    """(T, 4) [found, x, y, area] from an observation dict."""
    found = np.asarray(observation["found"], dtype=float)
    return np.column_stack([found, observation["centroid"], observation["area"]])


def found_share(observation: dict) -> float:
    """Share of an observation's frames on which the tracker found the hand."""
    found = np.asarray(observation["found"], dtype=float)
    return float(found.mean()) if found.size else 0.0


def observation_frame_features(preset: Preset | str, observation: dict) -> np.ndarray:
    """GRNN input rows of every frame of an observation."""
    return frame_features(preset, observation["histogram"], observation["direction"],
                          observation_hand_state(observation), observation["theta"],
                          int(observation["image_size"][1]))


@dataclass
class GestureModel:
    """A trained gest-drake model (see the module doc)."""

    preset: Preset
    grnn: GRNN
    recogniser: GestureRecogniser
    info: dict = field(default_factory=dict)
    folder: Path | None = None
    # gesture -> the GRNN trained on that gesture's frames only (default preset; empty for the paper's)
    gesture_grnns: dict = field(default_factory=dict)

    # ---------------------------------------------------------------------------------------- use

    def joint_angles(self, observation: dict) -> np.ndarray:
        """The visuo-motor map's joint angles (T x 6) for every frame of an observation.

        The paper preset: the GRNN of seed 000. The default preset maps frame k with the GRNN of the
        gesture the classifier recognises after frames 0..k (:meth:`running_gestures`), falling back to
        the GRNN of all gestures while it recognises none: a GRNN averages the training frames near the
        query, and a frame of one gesture lies near frames of others (the hand passes the same places), so
        the map of all gestures moves joints that the gesture itself keeps still. Frame by frame, as the
        imitation diagram's VisuomotorMap does with the GestureClassifier's output.
        """
        features = observation_frame_features(self.preset, observation)
        if not self.gesture_grnns:
            return self.grnn.predict(features)
        return self.map_joint_angles(features, self.running_gestures(observation))

    def map_joint_angles(self, features: np.ndarray, gestures: np.ndarray) -> np.ndarray:
        """Joint angles (T x 6) of per-frame GRNN features (T x F), each frame mapped by the GRNN of its
        entry in ``gestures`` (T; 0 or a gesture without a GRNN of its own: the GRNN of all gestures)."""
        features = np.atleast_2d(features)
        gestures = np.broadcast_to(np.asarray(gestures, dtype=int), (len(features),))
        q = np.empty((len(features), self.grnn.Y_.shape[1]))
        plain = ~np.isin(gestures, list(self.gesture_grnns))
        if plain.any():
            q[plain] = self.grnn.predict(features[plain])
        for gesture, grnn in self.gesture_grnns.items():
            rows = gestures == gesture
            if rows.any():
                q[rows] = grnn.predict(features[rows])
        return q

    def running_gestures(self, observation: dict) -> np.ndarray:
        """(T,) the gesture (0: unidentified) the classifier recognises after frames 0..k, for each k."""
        rows = running_take_features(self.preset, observation_hand_state(observation), observation["direction"],
                                     observation["histogram"], self.pulses(observation),
                                     int(observation["image_size"][1]), float(observation["fps"]),
                                     observation.get("body"))
        return self.recogniser.som.predict(rows).astype(int)

    def imitation_joint_angles(self, observation: dict, lower: np.ndarray, upper: np.ndarray,
                               raw: np.ndarray | None = None) -> np.ndarray:
        """What the visuo-motor mode drives the arm with: the GRNN's joint angles (``raw``, when the
        caller has them already) clipped to the arm's limits and smoothed over time (the preset's
        visuomotor_smoothing), T x 6."""
        raw = self.joint_angles(observation) if raw is None else raw
        return smooth_joint_angles(np.clip(raw, lower, upper), self.preset.visuomotor_smoothing)

    def pulses(self, observation: dict) -> np.ndarray:
        """The SNN's pulses (T x 25) over an observation."""
        return self.recogniser.snn.run(observation["centroid"], np.asarray(observation["found"], bool),
                                       tuple(int(v) for v in observation["image_size"]),
                                       fps=float(observation["fps"]))

    def take_features(self, observation: dict) -> np.ndarray:
        return take_features(self.preset, observation_hand_state(observation), observation["direction"],
                             observation["histogram"], self.pulses(observation), int(observation["image_size"][1]),
                             float(observation["fps"]), observation.get("body"))

    def classify(self, observation: dict) -> Verdict:
        return self.recogniser.classify(self.take_features(observation))

    # ---------------------------------------------------------------------------------------- fit

    @classmethod
    def fit(cls, observations: list[dict], joint_angles: list[np.ndarray], labels: list[int],
            preset: Preset | str = DEFAULT,
            seed: int = 0, info: dict | None = None, clip_observations: list[dict] = (),
            clip_labels: list[int] = ()) -> "GestureModel":
        """Trains on takes: per-frame features against the demonstrator's joint angles (GRNN), and per-take
        features against the gesture labels (SNN + SOM).

        Args:
            observations: one observation dict per take (gest_drake.diagrams.run_perception).
            joint_angles: one T x 6 array per take (the truth's joint_angles).
            labels: gesture id per take (gest_drake.core.gestures.GESTURES).
            preset: a Preset or its name (gest_drake.core.presets).
            seed: seed of the SOM.
            clip_observations, clip_labels: a user's own labelled clips (``train --videos``): their
                observations and labels (1-4, or 0 for none of the four). They have no joint angles, so
                they train the SOM classifier only (the GRNN and the SNN's weights come from the takes);
                a none-clip is a negative (gest_drake.core.som.SOMClassifier: it votes for label 0).
        """
        preset = preset_of(preset)
        if not observations:
            raise InvalidArgument("dataset", "has no training takes")
        if not (len(observations) == len(joint_angles) == len(labels)):
            raise InvalidArgument("labels", "must give one label and one joint-angle array per observation")
        all_observations, all_labels = list(observations), [int(g) for g in labels]
        # Negatives (label 0: motions that are none of the gestures) train the classifier only: the
        # visuo-motor maps and the SNN's weights learn the gestures, as without them.
        gesture_takes = [k for k, g in enumerate(all_labels) if g != 0]
        if not gesture_takes:
            raise InvalidArgument("labels", "must hold at least one gesture (1-4), not only negatives (0)")
        observations = [all_observations[k] for k in gesture_takes]
        joint_angles = [joint_angles[k] for k in gesture_takes]
        labels = [all_labels[k] for k in gesture_takes]
        X = [observation_frame_features(preset, o) for o in observations]
        for x, q, o in zip(X, joint_angles, observations):
            if len(x) != len(q):
                raise InvalidArgument("joint_angles", f"has {len(q)} rows for a take of {len(x)} frames")
        groups = np.concatenate([np.full(len(x), i) for i, x in enumerate(X)])
        X, Y = np.vstack(X), np.vstack(joint_angles)
        scores = {}
        if preset.grnn_sigma is not None:
            sigma = preset.grnn_sigma
        else:
            n_splits = min(5, len(observations))
            sigma, scores = select_sigma(X, Y, SIGMA_GRID, groups, n_splits=n_splits) if n_splits >= 2 else (1.0, {})
        grnn = GRNN(sigma=float(sigma)).fit(X, Y)
        gesture_grnns, gesture_sigmas = {}, {}
        if preset.gesture_grnns:  # one GRNN per gesture, on its frames only (see joint_angles)
            frame_labels = np.concatenate([np.full(len(q), int(g)) for q, g in zip(joint_angles, labels)])
            for gesture in sorted(set(int(g) for g in labels)):
                rows = frame_labels == gesture
                n_splits = min(5, len(np.unique(groups[rows])))
                sigma_g = (select_sigma(X[rows], Y[rows], SIGMA_GRID, groups[rows], n_splits=n_splits)[0]
                           if n_splits >= 2 else sigma)
                gesture_grnns[gesture] = GRNN(sigma=float(sigma_g)).fit(X[rows], Y[rows])
                gesture_sigmas[str(gesture)] = float(sigma_g)
        sizes = {tuple(int(v) for v in o["image_size"]) for o in observations}
        if len(sizes) != 1:
            raise InvalidArgument("dataset", f"mixes image sizes {sorted(sizes)}; train on one size")
        image_size = sizes.pop()
        snn = SpikingGrid(clock_hz=preset.snn_clock_hz).fit(
            [(o["centroid"], np.asarray(o["found"], bool)) for o in observations], image_size,
            fps=[float(o["fps"]) for o in observations])
        recogniser = GestureRecogniser(preset, snn, None)  # type: ignore[arg-type]
        model = cls(preset, grnn, recogniser, gesture_grnns=gesture_grnns)
        recogniser.som = model.fit_classifier(all_observations, all_labels, seed, clip_observations, clip_labels)
        side = recogniser.som.rows
        model.info = dict(info or {}, image_size=list(image_size), frames=int(len(X)), takes=len(observations),
                          negative_takes=len(all_observations) - len(observations),
                          grnn_sigma=float(sigma), grnn_cv_mse={str(k): float(v) for k, v in scores.items()},
                          gesture_grnn_sigma=gesture_sigmas,
                          som=dict(rows=side, cols=side, seed=int(seed)))
        unseen = [k for k, o in enumerate(all_observations) if found_share(o) < MIN_FOUND_SHARE]
        if unseen:  # recorded only when there are any: the default dataset's model manifest stays as it was
            model.info["classifier_left_out"] = dict(
                reason=f"the tracker found the hand on fewer than {MIN_FOUND_SHARE:.0%} of the take's frames",
                takes=len(unseen), labels=[int(all_labels[k]) for k in unseen])
        off_hand = [k for k, o in enumerate(all_observations) if k not in unseen and not trains_classifier(o)]
        if off_hand:  # likewise
            model.info["classifier_left_out_off_hand"] = dict(
                reason=f"the track was within one hand size of the rendered hand on fewer than "
                       f"{MIN_TRACK_ON_HAND:.0%} of the frames where a hand was found",
                takes=len(off_hand), labels=[int(all_labels[k]) for k in off_hand])
        if preset.som_committee > 1:
            model.info["som"]["committee"] = int(preset.som_committee)
        return model

    def fit_classifier(self, observations: list[dict], labels: list[int], seed: int = 0,
                       clip_observations: list[dict] = (), clip_labels: list[int] = ()) -> SOMClassifier:
        """The SOM classifier fitted on the take features of ``observations`` (gestures ``labels``) and of
        a user's clips (labels 1-4, 0 for none of the four), with this model's SNN (see :meth:`fit`): a
        committee of the preset's som_committee SOMs of ``seed`` (one SOMClassifier of ``seed`` for 1); a
        take or clip whose hand was found on fewer than MIN_FOUND_SHARE of its frames, or whose track was
        mostly off the rendered hand (:func:`trains_classifier`), is left out."""
        if len(clip_observations) != len(clip_labels):
            raise InvalidArgument("clip_labels", "must give one label per clip observation")
        samples = list(observations) + list(clip_observations)
        take_labels = np.concatenate([np.asarray(labels, int), np.asarray(clip_labels, int)])
        kept = [k for k, o in enumerate(samples) if trains_classifier(o)]
        if not np.any(take_labels[kept] > 0):
            raise InvalidArgument("dataset", f"has no gesture take whose hand the tracker found on at least "
                                             f"{MIN_FOUND_SHARE:.0%} of its frames (and, where the dataset's truth "
                                             f"says, on the rendered hand on at least {MIN_TRACK_ON_HAND:.0%} of "
                                             "those): nothing to train the classifier on")
        F = np.stack([self.take_features(samples[k]) for k in kept])
        take_labels = take_labels[kept]
        side = som_side(len(F))
        som = dict(rows=side, cols=side, reject_factor=SOM_REJECT_FACTOR,
                   feature_weights=take_feature_weights(self.preset))
        if self.preset.som_committee > 1:
            return SOMCommittee(members=self.preset.som_committee, seed=seed, **som).fit(F, take_labels)
        return SOMClassifier(seed=seed, **som).fit(F, take_labels)

    def with_clips(self, observations: list[dict], labels: list[int], clip_observations: list[dict],
                   clip_labels: list[int], seed: int = 0) -> "GestureModel":
        """A copy whose classifier is trained again with a user's clips added (what ``train --videos``
        gives, the GRNN and the SNN being independent of the clips): ``observations`` and ``labels`` are
        the training takes this model was fitted on."""
        import dataclasses

        som = self.fit_classifier(observations, labels, seed, clip_observations, clip_labels)
        recogniser = GestureRecogniser(self.recogniser.preset, self.recogniser.snn, som)
        return dataclasses.replace(self, recogniser=recogniser, folder=None)

    # ---------------------------------------------------------------------------------------- files

    def save(self, folder: os.PathLike | str) -> Path:
        """Writes the model folder atomically (replacing an older model there as a whole)."""
        folder = Path(folder)
        with atomic_directory(folder, kind="model") as temp:
            save_npz_atomic(temp / "grnn.npz", **grnn_arrays(self.grnn))
            save_npz_atomic(temp / "snn.npz", weights=self.recogniser.snn.weights_)
            save_npz_atomic(temp / "som.npz", **som_arrays(self.recogniser.som))
            gestures = sorted(int(g) for g in self.gesture_grnns)
            for gesture in gestures:
                save_npz_atomic(temp / _gesture_grnn_file(gesture), **grnn_arrays(self.gesture_grnns[gesture]))
            write_json_atomic(temp / MANIFEST, dict(format=FORMAT, format_version=FORMAT_VERSION,
                                                    gest_drake=__version__, preset=self.preset.name, info=self.info,
                                                    gesture_grnns=gestures,
                                                    files=["grnn.npz", "snn.npz", "som.npz"]
                                                    + [_gesture_grnn_file(g) for g in gestures]))
        self.folder = folder
        return folder

    @classmethod
    def load(cls, folder: os.PathLike | str) -> "GestureModel":
        """Loads a model folder written by :meth:`save` (clear errors for anything else)."""
        folder = Path(folder)
        manifest = read_model_manifest(folder)
        preset = preset_of(manifest["preset"])
        try:
            grnn = grnn_from_arrays(load_npz(folder / "grnn.npz"))
            snn = SpikingGrid(clock_hz=preset.snn_clock_hz)
            snn.weights_ = _array(load_npz(folder / "snn.npz"), "weights", folder / "snn.npz", (25, 25))
            som = som_from_arrays(load_npz(folder / "som.npz"), folder / "som.npz")
            gesture_grnns = {int(g): grnn_from_arrays(load_npz(folder / _gesture_grnn_file(int(g))))
                             for g in _gesture_list(manifest, folder)}
        except (KeyError, ValueError, TypeError, InvalidArgument) as error:
            raise GestDrakeError(f"{folder} holds a damaged model ({error}); train it again") from None
        for gesture, g in gesture_grnns.items():
            if g.X_.shape[1] != grnn.X_.shape[1] or g.Y_.shape[1] != grnn.Y_.shape[1]:
                raise GestDrakeError(f"{folder / _gesture_grnn_file(gesture)} does not match grnn.npz "
                                     "(feature or joint count); train the model again")
        return cls(preset, grnn, GestureRecogniser(preset, snn, som), manifest.get("info", {}), folder, gesture_grnns)

    @property
    def knowledge_path(self) -> Path | None:
        return None if self.folder is None else self.folder / KNOWLEDGE_FILE


def _gesture_grnn_file(gesture: int) -> str:
    return f"grnn_gesture_{int(gesture)}.npz"


def _gesture_list(manifest: dict, folder: Path) -> list[int]:
    gestures = manifest.get("gesture_grnns", [])
    if not (isinstance(gestures, list) and all(isinstance(g, int) and g in GESTURES for g in gestures)):
        raise GestDrakeError(f"{folder / MANIFEST}: gesture_grnns must list gesture ids of {GESTURES.ids}, not "
                             f"{gestures!r}")
    return gestures


def read_model_manifest(folder: Path) -> dict:
    path = folder / MANIFEST
    if not folder.is_dir():
        raise GestDrakeError(f"{folder} is not a model folder (it does not exist); train one with "
                             "`gest-drake train DATASET --out MODEL_DIR`")
    if not path.is_file():
        raise GestDrakeError(f"{folder} is not a gest-drake model folder ({MANIFEST} is missing)")
    manifest = read_json_object(path, FORMAT, "gest-drake model manifest", "; train the model again")
    version = manifest.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise GestDrakeError(f"{folder} is a model of format version {version!r}, written by gest-drake "
                             f"{manifest.get('gest_drake', '?')}; this gest-drake ({__version__}) reads up to "
                             f"{FORMAT_VERSION}: upgrade gest-drake or train the model again")
    if version < OLDEST_READABLE_VERSION:
        raise GestDrakeError(f"{folder} is a model of the older format version {version}; train it again")
    if version < 2 and manifest.get("gesture_grnns"):
        raise GestDrakeError(f"{path}: a format version {version} model lists gesture_grnns; train the model again")
    if manifest.get("preset") not in PRESET_NAMES:
        raise GestDrakeError(f"{path} names no known preset ({manifest.get('preset')!r})")
    if not preset_of(manifest["preset"]).paper_features and version < OLDEST_READABLE_DEFAULT_VERSION:
        raise GestDrakeError(f"{folder} is a default-preset model of the older format version {version}, whose "
                             "classifier was trained on other take features; train it again")
    return manifest


def _array(arrays: dict, name: str, path: Path, shape: tuple | None = None) -> np.ndarray:
    if name not in arrays:
        raise GestDrakeError(f"{path} has no array {name!r}; train the model again")
    value = arrays[name]
    if shape is not None and value.shape != shape:
        raise GestDrakeError(f"{path}: {name} has shape {value.shape}, not {shape}; train the model again")
    if value.dtype.kind == "f" and not np.all(np.isfinite(value)):
        raise GestDrakeError(f"{path}: {name} holds NaN or infinite values; train the model again")
    return value


def grnn_arrays(grnn: GRNN) -> dict:
    return dict(X=grnn.X_, Y=grnn.Y_, mean=grnn.mean_, scale=grnn.scale_, sigma=np.float64(grnn.sigma),
                standardize=np.bool_(grnn.standardize), cutoff=np.float64(grnn.cutoff))


def grnn_from_arrays(arrays: dict) -> GRNN:
    """A fitted GRNN restored from :func:`grnn_arrays`: the stored rows and scaling themselves, so it
    predicts bit for bit what the saved one did."""
    grnn = GRNN(sigma=float(arrays["sigma"]), standardize=bool(arrays["standardize"]), cutoff=float(arrays["cutoff"]))
    return grnn.restore(arrays["X"], arrays["Y"], arrays["mean"], arrays["scale"])


# A committee's other members, stored beside member 0's map in som.npz (same standardisation and classes).
_MEMBER_ARRAYS = ("weights", "node_labels", "node_labelled", "node_counts", "threshold")


def som_arrays(som: SOMClassifier | SOMCommittee) -> dict:
    """The arrays of som.npz: one SOMClassifier's map; for a committee, member 0's map under the same names
    and the other members' stacked as ``member_<name>`` (``member_seeds``: every member's seed)."""
    if isinstance(som, SOMCommittee):
        arrays = _one_som_arrays(som.members_[0])
        others = [_one_som_arrays(member) for member in som.members_[1:]]
        arrays["member_seeds"] = np.array(som.member_seeds(), dtype=np.int64)
        arrays["committee_seed"] = np.int64(som.seed)
        for name in _MEMBER_ARRAYS:
            arrays[f"member_{name}"] = np.stack([other[name] for other in others])
        return arrays
    return _one_som_arrays(som)


def _one_som_arrays(som: SOMClassifier) -> dict:
    return dict(weights=som.som_.weights_, mean=som.mean_, scale=som.scale_, classes=som.classes_,
                node_labels=som.node_labels_, node_labelled=som.node_labelled_, node_counts=som.node_counts_,
                threshold=np.float64(som.threshold_),
                hyper=np.array([som.rows, som.cols, som.sigma, som.learning_rate, som.num_iteration,
                                som.reject_quantile, som.reject_factor, som.seed], dtype=float))


def som_from_arrays(arrays: dict, path: Path) -> SOMClassifier | SOMCommittee:
    """A fitted SOMClassifier (or SOMCommittee, when som.npz holds members) rebuilt from :func:`som_arrays`
    (no refitting: the stored maps themselves)."""
    first = _one_som_from_arrays(arrays, path)
    if "member_seeds" not in arrays:
        return first
    seeds = _array(arrays, "member_seeds", path)
    if seeds.ndim != 1 or len(seeds) < 2 or int(seeds[0]) != first.seed:
        raise GestDrakeError(f"{path}: member_seeds {seeds.tolist()} do not start with the map's seed {first.seed}")
    stacked = {name: _array(arrays, f"member_{name}", path) for name in _MEMBER_ARRAYS}
    if any(len(value) != len(seeds) - 1 for value in stacked.values()):
        raise GestDrakeError(f"{path}: the committee's member arrays do not hold {len(seeds) - 1} members")
    members = [first]
    first_hyper = _array(arrays, "hyper", path, (8,))
    for m, seed in enumerate(seeds[1:].tolist()):
        hyper = first_hyper.copy()
        hyper[7] = seed
        members.append(_one_som_from_arrays(dict(arrays, hyper=hyper, **{name: value[m] for name, value in
                                                                           stacked.items()}), path))
    committee = SOMCommittee(members=len(seeds), seed=int(_array(arrays, "committee_seed", path, ())))
    if committee.member_seeds() != seeds.tolist():
        raise GestDrakeError(f"{path}: member_seeds {seeds.tolist()} are not those of committee seed {committee.seed}")
    committee.som_kwargs = dict(rows=first.rows, cols=first.cols, sigma=first.sigma, learning_rate=first.learning_rate,
                                num_iteration=first.num_iteration, reject_quantile=first.reject_quantile,
                                reject_factor=first.reject_factor)
    committee.members_ = members
    return committee


def _one_som_from_arrays(arrays: dict, path: Path) -> SOMClassifier:
    """A fitted SOMClassifier rebuilt from :func:`som_arrays` (no refitting: the stored map itself)."""
    from gest_drake.core.som import SOM

    hyper = _array(arrays, "hyper", path, (8,))
    rows, cols, sigma, rate, iterations, quantile, factor, seed = hyper
    weights = _array(arrays, "weights", path)
    if weights.ndim != 3 or weights.shape[:2] != (int(rows), int(cols)):
        raise GestDrakeError(f"{path}: the SOM weights have shape {weights.shape}, not ({int(rows)}, {int(cols)}, d)")
    dim = weights.shape[2]
    som = SOMClassifier(rows=int(rows), cols=int(cols), sigma=float(sigma), learning_rate=float(rate),
                        num_iteration=int(iterations), reject_quantile=float(quantile), reject_factor=float(factor),
                        seed=int(seed))
    som.som_ = SOM(int(rows), int(cols), dim, sigma=float(sigma), learning_rate=float(rate), seed=int(seed))
    som.som_.weights_ = weights
    som.mean_ = _array(arrays, "mean", path, (dim,))
    som.scale_ = _array(arrays, "scale", path, (dim,))
    som.n_features_in_ = dim
    som.classes_ = _array(arrays, "classes", path)
    nodes = int(rows) * int(cols)
    som.node_labels_ = _array(arrays, "node_labels", path, (nodes,))
    som.node_labelled_ = _array(arrays, "node_labelled", path, (nodes,)).astype(bool)
    som.node_counts_ = _array(arrays, "node_counts", path)
    som.threshold_ = float(_array(arrays, "threshold", path, ()))
    return som
