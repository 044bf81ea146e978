"""Sweeps (``chatter-gym sweep SPEC.yml``): a grid or list of points x what to compute, run on any
:mod:`chatter_gym.execution` backend into a resumable results table, with heatmaps (docs/scale-out.md)."""

from .heatmap import heatmap, heatmap_from_spec
from .runner import run_sweep, sweep_task
from .spec import COMPUTE, PARAMETERS, SweepSpec, SweepTask, load_spec, parse_spec
from .store import ResultLog, read_log, table_rows, write_table
from .tasks import build_point, compute_point

__all__ = ["COMPUTE", "PARAMETERS", "ResultLog", "SweepSpec", "SweepTask", "build_point", "compute_point", "heatmap",
           "heatmap_from_spec", "load_spec", "parse_spec", "read_log", "run_sweep", "sweep_task", "table_rows",
           "write_table"]
