"""Where a report was scored: the machine and the libraries, beside the code's fingerprint.

:func:`baselines.oracle.physics_fingerprint` names the code that scored a report. The same code gives
other last bits on another machine: numpy picks its float64 ``exp`` and ``log`` (the action map's) by
the CPU's SIMD level, and numba compiles the kernel for the host CPU. The episodes of irregular cells
amplify them (docs/agents.md, "Across machines": a rescore of the published reports on another
machine, with the same code and library versions). Each report
records :func:`platform_record`, and :func:`platform_status` says which were scored elsewhere.
"""

from __future__ import annotations

import platform
from collections.abc import Mapping, Sequence

__all__ = ["platform_record", "platform_status", "platform_note"]


def _simd(func: str) -> str:
    """The SIMD target numpy dispatches its float64 ``func`` to on this CPU ("" where numpy cannot say)."""
    try:
        from numpy.lib import introspect

        info = introspect.opt_func_info(func_name=f"^{func}$", signature="float64")
        return str(info[func]["dd"]["current"])
    except (ImportError, AttributeError, KeyError, TypeError):  # numpy < 2.0, or another layout
        return ""


def platform_record() -> dict[str, str]:
    """The CPU (as LLVM names it, the target numba compiles for), numpy's SIMD target of float64 exp and
    log, and the versions of Python and of the numerical libraries."""
    import llvmlite
    import llvmlite.binding as llvm
    import numba
    import numpy
    import scipy

    return {"cpu": str(llvm.get_host_cpu_name()), "numpy_exp": _simd("exp"), "numpy_log": _simd("log"),
            "python": platform.python_version(), "numpy": numpy.__version__, "scipy": scipy.__version__,
            "numba": numba.__version__, "llvmlite": llvmlite.__version__}


def recorded_status(reports: Sequence[Mapping], key: str, now) -> dict:
    """Which ``reports`` record another ``key`` than ``now`` (``other``) and which record none
    (``unrecorded``), by model."""
    return {"current": now, "other": sorted(str(r["model"]) for r in reports if r.get(key) not in (None, now)),
            "unrecorded": sorted(str(r["model"]) for r in reports if r.get(key) is None)}


def other_note(status: Mapping, scored: str, advice: str) -> str | None:
    """``note: N report(s) were scored <scored> (models): <advice>`` for a status's ``other`` reports, or None."""
    if not status.get("other"):
        return None
    return f"note: {len(status['other'])} report(s) were scored {scored} ({', '.join(status['other'])}): {advice}"


def platform_status(reports: Sequence[Mapping]) -> dict:
    """Which reports record another platform than this one (``other``) and which record none."""
    return recorded_status(reports, "platform", platform_record())


def platform_note(status: Mapping) -> str | None:
    """A line for :func:`platform_status`'s ``other`` reports, or None."""
    return other_note(status, "on another machine or library build",
                      "a rescore here can differ in the last bits, and by more in irregular cells (agents/provenance.py)")
