import importlib.util
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# every accepted layout is verified during tests (subprocesses inherit this)
os.environ["HYBRIDNEST_CHECKS"] = "1"

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def script_module(name: str):
    """A script of scripts/ as a module, to test its functions."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def star(n: int, seed: int, scale: float = 10.0) -> np.ndarray:
    """A random simple, usually non-convex polygon (vertices by angle about the origin), CCW."""
    rng = np.random.default_rng(seed)
    # angular gaps stay below pi, so the origin is in the kernel and the polygon is simple
    angles = (np.arange(n) + rng.uniform(0, 0.4, n)) * (2 * math.pi / n)
    radii = rng.uniform(0.35, 1.0, n) * scale
    from hybridnest.geometry import oriented

    return oriented(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]), ccw=True)


@pytest.fixture
def small_kit(tmp_path) -> Path:
    d = {"name": "small", "units": "mm", "items": [
        {"id": "a", "outline": [[0, 0], [40, 0], [40, 25], [0, 25]]},
        {"id": "l", "outline": [[0, 0], [30, 0], [30, 10], [10, 10], [10, 30], [0, 30]], "quantity": 2},
        {"id": "t", "outline": [[0, 0], [35, 0], [0, 20]]}]}
    p = tmp_path / "small.json"
    p.write_text(json.dumps(d))
    return p


# Property tests draw new examples on every run where a developer runs them; in CI they draw
# the same ones each run (derandomize), so a red CI is a change's doing, never the dice's.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
if os.environ.get("CI") == "true":
    settings.load_profile("ci")
