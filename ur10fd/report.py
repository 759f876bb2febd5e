"""``python -m ur10fd.report RUNS_DIR [--out experiments]``: the reproduction's tables and figures
from saved run outputs (:mod:`ur10fd.jobs.report`)."""

import sys

from ur10fd.jobs.report import main

if __name__ == "__main__":
    sys.exit(main())
