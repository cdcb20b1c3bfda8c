"""`hybridnest solve-many`: loky and a local Dask cluster, resume, bad kits in the summary."""

import importlib.util
import json
import shutil
import subprocess
import sys

import pytest

from conftest import EXAMPLES
from hybridnest.batch import solve_many


@pytest.fixture
def kits(tmp_path):
    d = tmp_path / "kits"
    d.mkdir()
    for name in ("pcb4", "rot90"):
        shutil.copy(EXAMPLES / f"{name}.json", d)
    return d


def test_loky_resume_and_bad_kits(kits, tmp_path):
    (kits / "broken.json").write_text('{"items": []}')
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "hybridnest", "solve-many", str(kits), "--budget", "2s",
                        "--out", str(out), "--jobs", "2"], capture_output=True, text=True)
    assert p.returncode == 1, p.stderr          # one kit failed
    assert "| broken | input error:" in p.stdout and "| pcb4 | solved |" in p.stdout
    for name in ("pcb4", "rot90"):
        assert json.loads((out / f"{name}.solution.json").read_text())["placements"]
    (kits / "broken.json").unlink()
    rows = solve_many([str(kits)], 2.0, out, jobs=2)
    assert [r["status"] for r in rows] == ["kept (verified earlier)"] * 2


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="dask[distributed] not installed")
def test_local_dask_cluster(kits, tmp_path):
    rows = solve_many([str(kits)], 2.0, tmp_path / "out", backend="dask", jobs=2)
    assert [r["status"] for r in rows] == ["solved", "solved"]
    assert all(0.5 < r["occupancy"] <= 1 for r in rows)
