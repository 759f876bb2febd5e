"""``python -m ur10fd.bench``."""

import sys

from ur10fd.bench import main

sys.exit(main())
