"""Convert a directory of recorded reaches (original JSON-lines format) into the compact shipped archive.

    python scripts/convert_human_reaches.py ../shared/data/human_reaches \
        prosthetic_grasp/env/assets/human_reaches/reaches.npz

Every recording is validated on the way in and the archive is read back and compared before the script
reports success.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from prosthetic_grasp.env.human_reaches import ReachDataError, read_reach_directory, read_reaches_npz, save_reaches_npz


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", help="directory of SS_ST_NN.json files with meta/")
    parser.add_argument("out", help="the .npz to write")
    args = parser.parse_args()
    try:
        reaches = read_reach_directory(args.source)
        save_reaches_npz(reaches, args.out)
        back = read_reaches_npz(args.out)
    except ReachDataError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    worst = max(float(np.abs(a.x - b.x).max()) for a, b in zip(reaches, back))
    assert [r.name for r in back] == [r.name for r in reaches]
    assert all(np.array_equal(a.t, b.t) and a.phases == b.phases for a, b in zip(reaches, back))
    print(f"wrote {len(back)} recordings to {args.out}; largest position change from float32 storage {worst:.2e} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
