"""The command's one boundary for expected failures: which exceptions are the user's, and their one line.

A bad input (a value out of range, a file that is missing, a directory, not YAML, not UTF-8; an
output that cannot be written; a loop without an orbit; a Ray that does not start) is the user's to
fix: :func:`chatter_gym.cli.main.main` prints ``chatter-gym COMMAND: error: MESSAGE`` on one line
and returns 2. Any other exception is a bug and stays a traceback.

This module imports only the standard library: the exception types of optional or heavy modules
(PyYAML, the orbits, the execution layer) are looked up in :data:`sys.modules` when an error is
caught. An exception of a module that was never imported cannot have been raised.
"""

from __future__ import annotations

import sys

__all__ = ["InputError", "EXPECTED", "expected_errors", "describe_error", "one_line"]


class InputError(ValueError):
    """A file or option value the command cannot use; the message names the file or the flag."""


#: ``(module, class name)`` of the expected failures defined outside the standard library. Looked
#: up lazily (:func:`expected_errors`), so that catching them imports nothing.
EXPECTED = (
    ("yaml", "YAMLError"),  # a YAML file or --hyperparams value not parsed where the CLI reads it
    ("chatter_gym.orbits._shooting", "NewtonFailed"),  # "no orbit": the search's answer, not a bug
    ("chatter_gym.execution", "BackendUnavailable"),  # Ray did not start, or nothing at --address
)


def expected_errors() -> tuple[type[BaseException], ...]:
    """The exception types that are the user's to fix (module docstring).

    ``ValueError`` (with its subclasses ``UnicodeDecodeError``, ``json.JSONDecodeError`` and the
    project's specific errors), ``OSError`` (a path the user gave: missing, a directory, not
    writable) and those of :data:`EXPECTED` whose module is loaded.

    >>> ValueError in expected_errors() and OSError in expected_errors()
    True
    """
    found: list[type[BaseException]] = [ValueError, OSError]
    for module, name in EXPECTED:
        t = getattr(sys.modules.get(module), name, None)
        if isinstance(t, type) and issubclass(t, BaseException):
            found.append(t)
    return tuple(found)


def one_line(text: str) -> str:
    """``text`` with its lines joined by ``"; "`` (an error is one line on stderr).

    >>> one_line("expected ','\\n  in line 2\\n")
    "expected ','; in line 2"
    """
    return "; ".join(s.strip() for s in str(text).splitlines() if s.strip())


def _yaml_text(e: BaseException) -> str:
    """A PyYAML error as ``line L, column C: problem`` (its marks are 0-based; editors count from 1)."""
    mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
    problem = getattr(e, "problem", None) or getattr(e, "context", None) or str(e)
    if mark is None:
        return one_line(problem)
    where = f"line {mark.line + 1}, column {mark.column + 1}"
    name = getattr(mark, "name", "") or ""
    if name and not name.startswith("<"):  # a file's name, not "<unicode string>"
        where = f"{name}: {where}"
    context = getattr(e, "context", None)
    return one_line(f"{where}: {problem}" + (f" ({context})" if context and context != problem else ""))


def describe_error(e: BaseException) -> str:
    """One line saying what went wrong, with the file or position when the exception knows it.

    >>> describe_error(FileNotFoundError(2, "No such file or directory", "spec.yml"))
    'spec.yml: No such file or directory'
    >>> describe_error(UnicodeDecodeError("utf-8", b"\\xea", 0, 1, "invalid continuation byte"))
    'not UTF-8 text (byte 0xea at position 0)'
    """
    yaml = sys.modules.get("yaml")
    if yaml is not None and isinstance(e, yaml.YAMLError):
        return _yaml_text(e)
    if isinstance(e, UnicodeDecodeError):
        return f"not {e.encoding.upper()} text (byte 0x{e.object[e.start]:02x} at position {e.start})"
    if type(e).__name__ == "JSONDecodeError" and hasattr(e, "lineno"):
        return f"not valid JSON: line {e.lineno}, column {e.colno}: {e.msg}"
    if isinstance(e, OSError) and e.strerror:
        names = [str(n) for n in (e.filename, e.filename2) if n is not None]
        return ": ".join([*names, e.strerror]) if names else e.strerror
    return one_line(str(e)) or type(e).__name__
