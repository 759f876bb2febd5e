"""Write urdf/ur10.urdf from the DH table in ur10fd.sim.kinematics (its single source).

    python scripts/make_ur10_urdf.py            # rewrite urdf/ur10.urdf
    python scripts/make_ur10_urdf.py --check    # exit 1 if the committed file is stale
"""

import argparse
import sys
from pathlib import Path

from ur10fd.sim.kinematics import DEFAULT_URDF, UR10_DH, dh_to_urdf


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare with the committed file")
    ap.add_argument("--out", type=Path, default=DEFAULT_URDF)
    args = ap.parse_args()
    text = dh_to_urdf(UR10_DH, "ur10")
    if args.check:
        same = args.out.is_file() and args.out.read_text() == text
        print(f"{args.out}: {'up to date' if same else 'STALE: run scripts/make_ur10_urdf.py'}")
        return 0 if same else 1
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
