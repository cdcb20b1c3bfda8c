"""The one error type bad input raises; the CLI turns it into `hybridnest: error: ...`, exit 2.
Also the reading of an input file (text, JSON), whose every failure is one."""

import json
from pathlib import Path
from typing import Any


class InputError(ValueError):
    """Bad input: the message says what and where (file, item, ring, vertex)."""


class SolutionMismatch(InputError):
    """A well-formed solution that does not fit its instance (unknown item, wrong number of
    copies): `verify` reports it as an invalid solution (exit 1), not as bad input."""


def read_text(path: str | Path) -> str:
    """The text of the input file at `path`; one that cannot be read or is no UTF-8 text is an
    InputError naming it."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None


def read_json(path: str | Path) -> Any:
    """The JSON document in the input file at `path` (read_text); one that is no JSON is an
    InputError naming it."""
    text = read_text(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
