"""Write every shipped URDF (urdf/<name>.urdf) from its DH table in ur10fd.sim.kinematics.DH_TABLES
(their single source): ur10, ur5, ur3, iiwa14.

    python scripts/make_ur10_urdf.py            # rewrite the URDFs
    python scripts/make_ur10_urdf.py --check    # exit 1 if a committed file is stale
"""

import argparse
import sys
from pathlib import Path

from ur10fd.resources import urdf_dir
from ur10fd.sim.kinematics import DH_TABLES, dh_to_urdf


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare with the committed files")
    ap.add_argument("--dir", type=Path, default=urdf_dir(), help="where the URDFs are (default: urdf/)")
    args = ap.parse_args()
    stale = []
    for name, dh in DH_TABLES.items():
        out, text = args.dir / f"{name}.urdf", dh_to_urdf(dh, name)
        if args.check:
            same = out.is_file() and out.read_text() == text
            print(f"{out}: {'up to date' if same else 'STALE: run scripts/make_ur10_urdf.py'}")
            stale += [] if same else [out]
        else:
            out.write_text(text)
            print(f"wrote {out}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
