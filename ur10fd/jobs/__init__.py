"""Jobs: what an entry point runs, from a composed config to files in an output directory."""

from ur10fd.jobs.evaluation import evaluate
from ur10fd.jobs.exporting import run_export
from ur10fd.jobs.monitoring import closing_line, run_monitor
from ur10fd.jobs.training import train

__all__ = ["train", "evaluate", "run_monitor", "closing_line", "run_export"]
