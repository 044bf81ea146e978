"""Sweeps (``chatter-gym sweep SPEC.yml``): a grid or list of points x what to compute, run on any
:mod:`chatter_gym.execution` backend into a resumable results table, with heatmaps (docs/scale-out.md).
A spec is checked (every value's type, its size, its names) before any work: :class:`SpecError`."""

from .heatmap import heatmap, heatmap_from_spec, heatmaps_from_spec
from .runner import run_sweep, sweep_task
from .schema import MAX_POINTS, SpecError
from .spec import COMPUTE, PARAMETERS, SweepSpec, SweepTask, count_points, load_spec, parse_spec, read_spec_data
from .store import ResultLog, read_log, table_rows, write_table
from .tasks import build_point, compute_point

__all__ = ["COMPUTE", "MAX_POINTS", "PARAMETERS", "ResultLog", "SpecError", "SweepSpec", "SweepTask", "build_point",
           "compute_point", "count_points", "heatmap", "heatmap_from_spec", "heatmaps_from_spec", "load_spec",
           "parse_spec", "read_log", "read_spec_data", "run_sweep", "sweep_task", "table_rows", "write_table"]
