"""Budgets as users write them: `--budget 1h`, `10m`, `90s`, `1h30m` or plain seconds."""

from __future__ import annotations

import os
import re
import time

from .errors import InputError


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


def process_started() -> float:
    """The `time.monotonic()` value at which this process started, so that a command's budget
    includes the interpreter's start and the imports (Linux's /proc; elsewhere: now)."""
    try:
        with open("/proc/self/stat") as f:   # field 22, after the parenthesised command name
            ticks = float(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
    except (OSError, IndexError, ValueError):
        return time.monotonic()
    age = uptime - ticks / os.sysconf("SC_CLK_TCK")
    return time.monotonic() - max(0.0, age)
