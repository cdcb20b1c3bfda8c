"""Parallel search: independent seeds in worker processes (forked on Linux, else joblib's loky)
that share elites and write the anytime best through a shared folder (DESIGN §6).

Each worker periodically (SearchConfig.share_every_s) writes its best elites and status to the
folder and reads the others' elites into its own buffer; whenever it holds the best layout any
worker has found, it writes the output files under a file lock, verified and atomic. A stop file
(or SIGINT in the worker) ends every worker within a move. Runs with a fixed move count share
nothing, so they are deterministic for a seed and a worker count.
"""

from __future__ import annotations

import fcntl
import importlib.util
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import sys
import threading
from contextlib import ExitStack, suppress
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from hybridnest.instance import Instance
from hybridnest.layout import Layout, best_whole_rotation
from hybridnest.solution import Solution, make_solution, write_atomic

from .config import SearchConfig
from .driver import Hooks, WorkerResult, run_worker

STOP_POLL_S = 0.2
WATCH_S = 0.25   # how often the parent reports progress and passes a stop on, while it waits
FINISH_RESERVE_S = 0.3   # of the budget, kept for the parent: collect the results, write, exit
HANDOUT_S_PER_VERTEX = 5e-6   # what a hand-out takes before one is timed, per vertex of the copies (the turn,
                              # the verification, the files): 0.7 s on 120,000 (benchmarks/README.md, "Dense outlines")


@dataclass
class Shared:
    folder: Path
    out_json: Path | None       # anytime file (and its .svg) or None
    share: bool                 # exchange elites (off for deterministic runs)

    @property
    def stop_file(self) -> Path:
        return self.folder / "stop"

    def status_files(self):
        return sorted(self.folder.glob("status_*.pkl"))

    def handed_out(self) -> tuple[float, float]:
        """(occupancy, seconds it took) of the best layout handed out so far; (-1, 0) before any."""
        try:
            occupancy, took = map(float, (self.folder / "anytime.best").read_text().split())
        except (OSError, ValueError):
            return -1.0, 0.0
        return occupancy, took


def finished_solution(inst: Instance, layout: Layout, stats: dict) -> Solution:
    """The layout turned to its best whole rotation and moved to the origin."""
    return make_solution(inst, best_whole_rotation(inst, layout), stats)


def offer_anytime(shared: Shared, inst: Instance, res: WorkerResult, stats: dict) -> float:
    """Hand `res` out if it beats the best so far: turned, verified and, with an anytime file,
    written (atomic, locked). Returns what a hand-out takes: timed here when this one went out,
    else as the last one was timed, so that a worker whose offers lose knows it too."""
    started = time.monotonic()
    sol = finished_solution(inst, res.layout, stats)
    with open(shared.folder / "anytime.lock", "a+") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        have, took = shared.handed_out()
        if sol.occupancy <= have or sol.problems():
            return max(took, time.monotonic() - started)
        if shared.out_json is not None:
            write_atomic(shared.out_json, sol.to_json())
            write_atomic(shared.out_json.with_suffix(".svg"), sol.to_svg())
        took = time.monotonic() - started
        write_atomic(shared.folder / "anytime.best", f"{sol.occupancy!r} {took!r}")
        return took


def handout_estimate_s(inst: Instance) -> float:
    """What handing out a layout of the kit takes, before one is timed: in proportion to the
    copies' vertices (milliseconds on most kits, a second on dense ones)."""
    return HANDOUT_S_PER_VERTEX * sum(it.vertices * it.quantity for it in inst.items)


def _read_pickle(path: Path):
    try:
        return pickle.loads(path.read_bytes())
    except (OSError, EOFError, pickle.UnpicklingError):
        return None


def worker_main(inst: Instance, seed: int, worker: int, ends_at: float | None, moves: int | None,
                cfg: SearchConfig, warm: Layout | None, shared: Shared, stats: dict, inference=None,
                stop: threading.Event | None = None) -> WorkerResult:
    """One worker, searching until the wall-clock time `ends_at` (time.time(); None: `moves`
    decides), so the time it took to start counts against the budget. It stops early by what
    handing out a best layout takes (turned, verified and written: timed on the workers'
    offers), so that the parent's last steps fit the budget too. In a child process (no `stop`
    given) SIGINT or SIGTERM, or the parent's death, ends it gracefully; in the calling process
    the caller owns the signals and sets `stop`."""
    budget_s = None if ends_at is None else max(0.0, ends_at - time.time())
    parent = None   # in a child process: the parent's pid, to stop should it die
    if stop is None:
        stop = threading.Event()
        for signum in (signal.SIGINT, signal.SIGTERM):   # a forked worker holds the CLI's handlers until here
            signal.signal(signum, lambda *_: stop.set())
        parent = os.getppid()
    last_poll = [0.0]
    written = [0.0]
    finish_s = [handout_estimate_s(inst)]   # until a hand-out is timed

    def should_stop() -> bool:
        now = time.monotonic()
        if now - last_poll[0] > STOP_POLL_S:
            last_poll[0] = now
            if shared.stop_file.exists() or parent is not None and os.getppid() != parent:
                stop.set()
            finish_s[0] = max(finish_s[0], shared.handed_out()[1])   # another worker's hand-out
        return stop.is_set()

    def on_tick(res: WorkerResult) -> list:
        write_atomic(shared.folder / f"status_{worker}.pkl",
                           pickle.dumps({"occupancy": res.occupancy, "moves": res.moves,
                                         "wall_s": res.wall_s, "elites": res.elites if shared.share else []}))
        if res.occupancy > written[0] and (shared.out_json is not None or not finish_s[0]):
            took = offer_anytime(shared, inst, res, {**stats, "moves": res.moves, "wall_s": res.wall_s})
            finish_s[0] = max(finish_s[0], took)
            written[0] = res.occupancy
        if not shared.share:
            return []
        incoming = []
        for f in shared.status_files():
            if f.name != f"status_{worker}.pkl":
                d = _read_pickle(f)
                incoming += d["elites"] if d else []
        return incoming

    # two hand-outs: an offer may start just before the worker stops, and the parent's own
    # hand-out of the best layout follows
    return run_worker(inst, seed, worker, budget_s, moves, cfg, warm,
                      Hooks(should_stop, on_tick, inference, reserve_s=lambda: 2 * finish_s[0]))


def progress_of(shared: Shared) -> tuple[float, int]:
    """Best occupancy and total moves reported so far by all workers."""
    best, moves = 0.0, 0
    for f in shared.status_files():
        d = _read_pickle(f)
        if d:
            best, moves = max(best, d["occupancy"]), moves + d["moves"]
    return best, moves


def run_parallel(inst: Instance, seed: int, workers: int, budget_s: float | None, moves: int | None,
                 cfg: SearchConfig, warm: Layout | None, shared: Shared, stats: dict,
                 on_progress: Callable[[float, int], None] | None = None,
                 stop: threading.Event | None = None) -> list[WorkerResult]:
    """All workers to completion; the calling thread reports progress meanwhile and turns
    `stop` into the stop file the workers poll. With `SearchConfig.policy_server` one inference
    process serves every worker's policy passes. The workers stop FINISH_RESERVE_S before the
    budget ends, however long they took to start."""
    ends_at = None if budget_s is None else time.time() + max(0.0, budget_s - FINISH_RESERVE_S)
    stop = stop or threading.Event()
    with ExitStack() as stack:
        endpoints: list = [None] * workers
        serving = _wants_server(cfg)
        if serving:
            from .inference_server import InferenceServer

            server = stack.enter_context(InferenceServer(cfg.policy, workers))
            if not server.wait_ready(stop):   # stopped while it started: the workers stop at once
                shared.stop_file.touch()
            endpoints = [server.endpoint(w) for w in range(workers)]
        return _run_workers([(inst, seed, w, ends_at, moves, cfg, warm, shared, stats, endpoints[w])
                             for w in range(workers)], on_progress, stop, shared, forkable=not serving)


def _wants_server(cfg: SearchConfig) -> bool:
    if not cfg.policy or cfg.policy_server == "off":
        return False
    if cfg.policy_server == "on":
        return True
    if not _torch_has_gpu_build():
        return False
    import torch

    return torch.cuda.is_available()


def _torch_has_gpu_build() -> bool:
    """Whether the installed torch was built for a GPU (CUDA or ROCm), told from its library
    folder: importing torch in the parent only to learn that it has no GPU held every worker's
    start back by 2 s on 2 cores (10 % of a 20 s budget)."""
    spec = importlib.util.find_spec("torch")
    if spec is None or not spec.submodule_search_locations:
        return False
    lib = Path(next(iter(spec.submodule_search_locations))) / "lib"
    return any(lib.glob("libtorch_cuda*")) or any(lib.glob("libtorch_hip*"))


def _run_workers(args: list[tuple], on_progress, stop: threading.Event, shared: Shared,
                 forkable: bool = True) -> list[WorkerResult]:
    """The workers of `args` to completion; forked where `forkable` (not with an inference
    server's queues) and `can_fork`."""
    workers = len(args)
    if workers == 1:
        done = threading.Event()
        ticker = threading.Thread(target=_watch, args=(shared, stop, on_progress, done.wait), daemon=True)
        ticker.start()
        try:
            return [worker_main(*args[0], stop=stop)]
        finally:
            done.set()
            ticker.join()
    if forkable and can_fork():   # the workers start in milliseconds, with the parent's modules and kernels loaded
        return _run_forked(args, on_progress, stop, shared)
    from joblib import Parallel, delayed

    results: list = []
    failure: list = []

    def go():
        try:
            results.extend(Parallel(n_jobs=workers, backend="loky")(delayed(worker_main)(*a) for a in args))
        except BaseException as e:  # surfaced in the calling thread
            failure.append(e)

    t = threading.Thread(target=go, daemon=True)
    t.start()

    def joined(timeout: float) -> bool:
        t.join(timeout)
        return not t.is_alive()

    _watch(shared, stop, on_progress, joined)
    if failure:
        raise failure[0]
    return results


def _run_forked(args: list[tuple], on_progress, stop: threading.Event, shared: Shared) -> list[WorkerResult]:
    """The workers as forked processes, each sending its result back through a pipe and exiting
    (one whose parent died finds none to send to, and exits too)."""
    ctx = multiprocessing.get_context("fork")
    readers, processes = [], []
    for a in args:
        reader, writer = ctx.Pipe(duplex=False)
        process = ctx.Process(target=_forked_worker, args=(writer, a), daemon=True)
        process.start()
        writer.close()
        readers.append(reader)
        processes.append(process)
    pending = list(readers)

    def sent(timeout: float) -> bool:   # a result, or a worker's end, from every worker
        for reader in multiprocessing.connection.wait(pending, timeout):
            pending.remove(reader)
        return not pending

    _watch(shared, stop, on_progress, sent)
    results = []
    for reader, process in zip(readers, processes):
        try:
            results.append(reader.recv())
        except EOFError:
            process.join()
            results.append(RuntimeError(f"internal error: a search worker died (exit code {process.exitcode})"))
        process.join()
    for r in results:
        if isinstance(r, BaseException):   # as the worker raised it (an input error stays one)
            raise r
    return results


def _forked_worker(writer, args: tuple) -> None:
    try:
        result = worker_main(*args)
    except BaseException as e:
        result = e
    try:
        writer.send(result)
    except OSError:   # the parent is gone
        pass
    except Exception as e:   # a result or an exception that does not pickle: say what it was
        what = f"{type(result).__name__}: {result}" if isinstance(result, BaseException) else "its result"
        with suppress(OSError):   # unless the parent is gone meanwhile
            writer.send(RuntimeError(f"internal error: a search worker could not send {what} ({e})"))


def can_fork() -> bool:
    """Whether the workers may be forked from this process: on Linux, from a process of one
    thread that has not loaded torch (a fork copies no other thread, and a lock one of them
    held stays held). Else they start as fresh loky processes: each imports the package and
    loads the kernels again, 0.75 s on 2 cores before the first layout (a tenth of a 10 s
    budget; forked, 15 ms)."""
    return (sys.platform == "linux" and "fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1 and "torch" not in sys.modules)


def _watch(shared: Shared, stop: threading.Event, on_progress, done: Callable[[float], bool]) -> None:
    """Until `done(timeout)` (which waits up to `timeout` seconds and says whether the workers
    have finished; it returns as soon as they have), every WATCH_S: turn `stop` into the stop
    file and report progress."""
    while not done(WATCH_S):
        if stop.is_set() and not shared.stop_file.exists():
            shared.stop_file.touch()
        if on_progress is not None:
            on_progress(*progress_of(shared))
