"""The hand tracker against the render's truth on the takes of a rendered dataset (realistic ones above all:
``gest-drake dataset DIR --realism ...``): per take and in total, the frames with the hand visible, the share
found, within one hand size of the rendered hand, the frames on the face, and the share of frames on which
the tracker knows the face (gest_drake.demonstrator.tracking_check). ~1-2 s per take.

    python examples/track_rendered.py DATASET [--takes g1_000,none_003,...] [--json OUT.json]

`gest-drake bench tracker-rendered` renders 12 realistic takes and prints the totals."""

from __future__ import annotations

import argparse
import json

from gest_drake.demonstrator.tracking_check import measure_dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--takes", help="comma-separated take ids (default: all)")
    parser.add_argument("--json", help="write the per-take and total figures here")
    args = parser.parse_args()
    total, per_take = measure_dataset(args.dataset, args.takes.split(",") if args.takes else None)
    for take_id, f in per_take.items():
        print(f"{take_id:10s} visible {f.frames:4d}  found {100 * f.found:5.1f}%  within one hand size "
              f"{100 * f.within_one:5.1f}%  on the face {f.on_face:3d}  face known {100 * f.face_known:5.1f}%")
    print(f"{total.takes} takes, {total.frames} frames with the hand visible: found {100 * total.found:.1f}%, "
          f"within one hand size {100 * total.within_one:.1f}%, on the face {total.on_face} frames, "
          f"face known on {100 * total.face_known:.1f}% of frames")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(dict(total=total.to_json(), takes={k: f.to_json() for k, f in per_take.items()}), handle,
                      indent=1)


if __name__ == "__main__":
    main()
