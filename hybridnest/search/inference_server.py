"""One process that owns the policy and serves the stage-1 passes of every search worker.

Each worker advances its episodes in lock-step and needs one forward pass per step (issue 5).
Served locally, that is one small batch per worker; served here, the requests that arrive
within GATHER_S of each other become one batch on the best device (a GPU when there is one),
and the workers keep their cores for geometry. On CPU it does not pay (measured by
`scripts/bench_inference.py`, part (c): x0.66 moves/s on 2 cores, benchmarks/README.md at 936b4ce):
layouts/s peak near batch 16, so SearchConfig.policy_server "auto" turns it on only where a GPU
exists. Stage 2, when the policy places too, stays in the worker: its NFP tokens are built there.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import signal
import time
from dataclasses import dataclass
from multiprocessing.managers import SyncManager

GATHER_S = 0.004   # how long a batch waits for the other workers' requests
REPLY_TIMEOUT_S = 120.0  # a worker gives up on a server that stopped answering


@dataclass
class Endpoint:
    """A worker's line to the server (picklable: it travels to the worker process)."""
    requests: object
    reply: object
    worker: int

    def stage1(self, contours, mask, scalars):
        """(h, item logits, rotation logits) for one worker's batch, computed in the server."""
        self.requests.put((self.worker, contours.numpy(), mask.numpy(), scalars.numpy()))
        try:
            return self.reply.get(timeout=REPLY_TIMEOUT_S)
        except queue.Empty:
            raise RuntimeError(f"the policy inference server did not answer in {REPLY_TIMEOUT_S:.0f}s") from None


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group: the solve's workers finish their move and stop,
    # and need the server and its queues until then; the parent ends both afterwards.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def serve(checkpoint: str, device: str, threads: int, workers: int, requests, replies, ready) -> None:
    import numpy as np
    import torch

    from hybridnest.policy.actor_critic import load_policy

    _ignore_sigint()
    torch.set_num_threads(threads)
    model = load_policy(checkpoint, map_location=device)[0].to(device).eval()
    ready.put(True)
    while True:
        first = requests.get()
        if first is None:
            return
        batch = [first]
        deadline = time.monotonic() + GATHER_S
        while len(batch) < workers:   # lock-step: at most one request per worker is pending
            try:
                batch.append(requests.get(timeout=max(0.0, deadline - time.monotonic())))
            except queue.Empty:
                break
        sizes = [len(b[1]) for b in batch]
        contours, mask, scalars = (torch.from_numpy(np.concatenate([b[k] for b in batch])).to(device)
                                   for k in (1, 2, 3))
        with torch.no_grad():
            h = model.represent_polygons(contours, mask, scalars)
            s1 = model.stage1(h, mask)
        parts = [t.float().cpu().split(sizes) for t in (h, s1.item_logits, s1.rotation_logits)]
        for k, b in enumerate(batch):
            replies[b[0]].put(tuple(p[k] for p in parts))


class InferenceServer:
    """Start with `with InferenceServer(checkpoint, workers) as server:`; hand
    `server.endpoint(w)` to worker w."""

    def __init__(self, checkpoint: str, workers: int, device: str | None = None):
        import torch

        self.device = device or ("cuda" if torch.cuda.is_available() else "cpu")
        ctx = mp.get_context("spawn")
        self._manager = SyncManager(ctx=ctx)   # its queue proxies pickle, so loky workers can hold them
        self._manager.start(_ignore_sigint)
        self._requests = self._manager.Queue()
        self._replies = [self._manager.Queue() for _ in range(workers)]
        self._ready = self._manager.Queue()
        # one thread: on CPU the server shares the cores with the workers' geometry
        self._process = ctx.Process(target=serve, daemon=True, args=(
            checkpoint, self.device, 1, workers, self._requests, self._replies, self._ready))

    def endpoint(self, worker: int) -> Endpoint:
        return Endpoint(self._requests, self._replies[worker], worker)

    def wait_ready(self, stop) -> bool:
        """Block until the model is loaded (seconds: torch starts in a fresh process), so no
        worker waits on a server that is still starting; False when `stop` was set meanwhile."""
        t0 = time.monotonic()
        while not stop.is_set():
            try:
                return self._ready.get(timeout=0.1)
            except queue.Empty:
                if not self._process.is_alive() or time.monotonic() - t0 > REPLY_TIMEOUT_S:
                    raise RuntimeError("the policy inference server did not start") from None
        return False

    def __enter__(self) -> "InferenceServer":
        self._process.start()
        return self

    def __exit__(self, *exc) -> None:
        self._requests.put(None)
        self._process.join(timeout=0.5)   # it holds nothing worth waiting for (torch's teardown takes seconds)
        if self._process.is_alive():
            self._process.kill()
        self._manager.shutdown()
