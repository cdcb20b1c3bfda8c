"""`hybridnest solve-many`: solve a folder of kits through one of joblib's backends.

loky (default) runs kits in parallel processes on this machine; `dask` sends them to a Dask
cluster (`--scheduler tcp://host:8786`, or a local cluster started for the run), for pipelines
that outgrow a machine. Each kit is one task (`--workers-per-kit` search workers inside it). The run resumes:
a kit whose solution file already verifies is skipped. A bad kit is reported in the summary and
does not stop the others.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

from .bench import kit_files
from .errors import InputError
from .instance import load_instance
from .solution import check_solution_file

BACKENDS = ("loky", "dask")


def solve_kit(kit: str, budget: float, seed: int, workers: int, out_dir: str) -> dict:
    """One task: solve, write <out_dir>/<kit stem>.solution.json (+ .svg), verify the file."""
    from .api import solve

    out = Path(out_dir) / f"{Path(kit).stem}.solution.json"
    t0 = time.perf_counter()
    try:
        inst = load_instance(kit)
        solve(inst, budget=budget, seed=seed, workers=workers, out=out)
        sol, problems = check_solution_file(inst, out)
    except InputError as e:
        return {"kit": kit, "status": f"input error: {e}", "wall_s": round(time.perf_counter() - t0, 1)}
    return _row(kit, sol, problems, "solved", time.perf_counter() - t0)


def _row(kit: str, sol, problems: list[str], status: str, wall: float) -> dict:
    if problems:
        return {"kit": kit, "status": f"invalid: {problems[0]}", "wall_s": round(wall, 1)}
    pw, ph = sol.panel
    return {"kit": kit, "status": status, "occupancy": sol.occupancy, "width": sol.width, "height": sol.height,
            "panel": f"{pw:.6g} x {ph:.6g}", "wall_s": round(wall, 1)}


@contextlib.contextmanager
def _backend(name: str, jobs: int, scheduler: str | None):
    """joblib's parallel_config for the backend, with the cluster client it needs."""
    from joblib import parallel_config

    if name == "loky":
        with parallel_config(backend="loky", n_jobs=jobs):
            yield
    elif name == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise InputError("--backend dask needs dask[distributed] (pip install 'hybridnest[cluster]')") from None
        cluster = None if scheduler else LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                                      dashboard_address=None)
        try:
            with Client(scheduler or cluster), parallel_config(backend="dask", n_jobs=jobs):
                yield
        finally:
            if cluster is not None:
                cluster.close()
    else:
        raise InputError(f"--backend: {name!r} is not one of {', '.join(BACKENDS)}")


def solve_many(paths: list[str], budget: float, out_dir: Path, backend: str = "loky", jobs: int = 1,
               workers_per_kit: int = 1, seed: int = 0, scheduler: str | None = None) -> list[dict]:
    from joblib import Parallel, delayed

    if backend not in BACKENDS:
        raise InputError(f"--backend: {backend!r} is not one of {', '.join(BACKENDS)}")
    kits = kit_files(paths)
    stems = [k.stem for k in kits]
    dup = next((s for s in stems if stems.count(s) > 1), None)
    if dup is not None:
        raise InputError(f"two kits are named {dup!r}; their solutions would collide in {out_dir}")
    out_dir.mkdir(parents=True, exist_ok=True)
    rows, todo = {}, []
    for kit in kits:
        done = out_dir / f"{kit.stem}.solution.json"
        if done.exists():
            try:
                sol, problems = check_solution_file(load_instance(kit), done)
            except InputError:
                sol, problems = None, ["unreadable"]
            if not problems:
                rows[str(kit)] = _row(str(kit), sol, [], "kept (verified earlier)", 0.0)
                continue
        todo.append(str(kit))
    if todo:
        with _backend(backend, jobs, scheduler):
            for row in Parallel()(delayed(solve_kit)(k, budget, seed, workers_per_kit, str(out_dir)) for k in todo):
                rows[row["kit"]] = row
    return [rows[str(k)] for k in kits]


def summary(rows: list[dict]) -> str:
    out = ["| kit | status | occupancy | width x height | panel | wall s |", "|---|---|---:|---|---|---:|"]
    for r in rows:
        occ = f"{r['occupancy']:.2%}" if "occupancy" in r else ""
        size = f"{r['width']:.6g} x {r['height']:.6g}" if "width" in r else ""
        out.append(f"| {Path(r['kit']).stem} | {r['status']} | {occ} | {size} | {r.get('panel', '')} | {r['wall_s']} |")
    return "\n".join(out)
