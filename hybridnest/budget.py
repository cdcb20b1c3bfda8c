"""Budgets as users write them: `--budget 1h`, `10m`, `90s`, `1h30m` or plain seconds."""

from __future__ import annotations

import re
import time

from .errors import InputError

IMPORTED_AT = time.monotonic()


def parse_budget(text: str) -> float:
    """'1h', '10m', '90s', '1h30m' or plain seconds."""
    t = text.strip().lower()
    if re.fullmatch(r"\d+(\.\d+)?", t):
        value = float(t)
    else:
        parts = re.fullmatch(r"(?:(\d+(?:\.\d+)?)h)?(?:(\d+(?:\.\d+)?)m)?(?:(\d+(?:\.\d+)?)s)?", t)
        if not parts or not any(parts.groups()):
            raise InputError(f"--budget: cannot read {text!r} (use e.g. 90s, 10m, 1h)")
        h, m, s = (float(g) if g else 0.0 for g in parts.groups())
        value = 3600 * h + 60 * m + s
    if value <= 0:
        raise InputError(f"--budget: must be positive, got {text!r}")
    return value


def command_started() -> float:
    """The `time.monotonic()` value at which this package was first imported: where a command's
    budget starts (the interpreter's own start, a few hundredths of a second, comes before it).
    Not the process's start time from /proc: a shell that execs the command (`bash -c "pip
    install ... && hybridnest solve ..."`) hands over its own, older one."""
    return IMPORTED_AT
