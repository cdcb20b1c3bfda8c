"""PPO for the learning-to-improve nesting MDP, in one file (CleanRL's ppo.py is the model;
seed appendix A and DESIGN §5 give every number).

A fresh run may first clone a teacher (`imitation_samples` drawn from `train`'s `teacher`, e.g. the search
heuristic of hybridnest/search/teacher.py; hybridnest/policy/imitation.py).
One update:
  1. rollout: `num_envs` episodes of `episode_steps` steps from random constructive layouts of
     freshly drawn kits; the first `warmup_steps` are played by the current policy without being
     stored (curriculum, as in DACT), the rest are stored with log π, V and the max-reward;
  2. GAE(γ, λ) over each episode (the last step is terminal);
  3. `update_epochs` passes of shuffled minibatches: clipped surrogate (clip 0.05), clipped value
     loss, per-head entropy bonuses (item / rotation / placement), advantage normalization and
     filtering (samples whose normalized |A| < η carry no signal and are skipped), global grad
     norm clip, early stop when the approximate KL passes `target_kl`; optionally (ours, not the
     seed's) the imitation cross-entropy on a minibatch of the teacher's samples, weighted by
     `imitation_coef`, so the cloned prior anchors the policy while the sparse reward is found;
  4. one CSV log row, then an atomic checkpoint.
Everything random in an update is seeded by (seed, update), so a run resumed from a checkpoint
repeats exactly what the uninterrupted run would have done.

Data-parallel: under `torchrun --nproc_per_node G`, each rank rolls out its own envs, gradients
are averaged by DDP, rank 0 logs and checkpoints. Without torchrun: one process, CPU or one GPU.
"""

from __future__ import annotations

import csv
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
from torch import nn

from hybridnest.env import KitSource, VecEnv

from .actor_critic import ActorCritic, boundary_batch, observation_batch, save_policy
from .imitation import forward, imitate, imitation_batch, imitation_loss, stored_samples
from .pot import ModelConfig

# (kits, count, seed, improving_only=...) -> samples of hybridnest/policy/imitation.py's form
Teacher = Callable[..., list[dict]]


@dataclass
class Args:
    seed: int = 0
    total_steps: int = 1_000_000    # environment steps (warm-up steps included)
    num_envs: int = 16              # seed: 128 (8 GPUs)
    env_workers: int = 2            # processes stepping the environments' geometry
    episode_steps: int = 80
    warmup_steps: int = 20          # played without gradient at each episode's start
    learning_rate: float = 1e-4
    anneal_lr: bool = True
    adam_eps: float = 1e-5
    gamma: float = 0.98
    gae_lambda: float = 0.95
    minibatch_size: int = 240       # seed: 5000 of 23,040 samples; here ~4 minibatches a rollout
    update_epochs: int = 5
    norm_adv: bool = True
    adv_filter: float = 0.02        # η: skip samples with |normalized advantage| < η
    clip_coef: float = 0.05
    clip_vloss: bool = True
    ent_coef_item: float = 0.05
    ent_coef_rot: float = 0.001
    ent_coef_place: float = 0.01
    vf_coef: float = 0.2
    max_grad_norm: float = 0.5
    target_kl: float = 0.02
    bf16: str = "auto"              # auto: on CUDA with bf16 support; "on" / "off" to force
    reward_scale: float = 100.0     # occupancy in percentage points: the max-reward is ~1e-3 per step
    imitation_samples: int = 0      # a fresh run first clones the teacher on this many states
    imitation_epochs: int = 4       # (hybridnest/policy/imitation.py; 0 samples: PPO from scratch, as the seed)
    imitation_lr: float = 3e-4
    imitation_coef: float = 0.0     # weight of that cross-entropy kept in PPO's loss (0: pure PPO)
    imitation_improving_only: bool = False   # clone only the teacher's moves that lowered the cost
    imitation_teacher: str = "heuristic"     # which teacher (the caller's; hybridnest/search/teacher.py's TEACHERS)
    imitation_data: str = ""        # a folder of samples `hybridnest teach` stored (read instead of the teacher)

    @property
    def steps_per_update(self) -> int:
        return self.num_envs * self.episode_steps

    @property
    def num_updates(self) -> int:
        return max(1, math.ceil(self.total_steps / self.steps_per_update))


LOG_FIELDS = ["update", "env_steps", "wall_s", "lr", "episode_return", "start_occupancy", "peak_occupancy",
              "value_loss", "policy_loss", "approx_kl", "clip_fraction", "entropy_item", "entropy_rot",
              "entropy_place", "imitation_loss", "filtered_fraction", "epochs", "env_steps_per_s", "updates_per_s",
              "rollout_s", "geometry_s", "learn_s"]


def _device() -> torch.device:
    if torch.cuda.is_available():
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    return torch.device("cpu")


def _bf16(args: Args, device: torch.device) -> bool:
    if args.bf16 == "on":
        return True
    if args.bf16 == "off":
        return False
    return device.type == "cuda" and torch.cuda.is_bf16_supported()


def _sample(logits: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    probs = torch.softmax(logits.float(), dim=-1)
    return torch.multinomial(probs.cpu(), 1, generator=gen).squeeze(-1).to(logits.device)


def play(model: ActorCritic, envs: VecEnv, kits: list, seeds: list, episode_steps: int, gen: torch.Generator,
         device: torch.device, bf16: bool, store_from: int | None = None,
         reward_scale: float = 1.0) -> tuple[list[dict], dict]:
    """One episode in every env with actions sampled from the policy; steps from `store_from`
    on are returned with log π, V and the scaled reward (None: store nothing, e.g. evaluation).
    The stats also hold every env's peak (`peaks`) and start observation (`start_observations`)."""
    obs = start_obs = envs.reset(kits, seeds)
    start = np.array([o.occupancy for o in obs])
    steps, geometry_s = [], 0.0
    returns = np.zeros(envs.num_envs)
    model.eval()
    for t in range(episode_steps):
        store = store_from is not None and t >= store_from
        ob = observation_batch(obs, device)
        with torch.no_grad(), torch.autocast(device.type, torch.bfloat16, enabled=bf16):
            h = model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
            s1 = model.stage1(h, ob["mask"])
            item = _sample(s1.item_logits, gen)
            rot_logits = s1.rotation_logits[torch.arange(len(item)), item]
            rotation = _sample(rot_logits, gen)
        g0 = time.perf_counter()
        bounds = envs.boundary(list(zip(item.tolist(), rotation.tolist())))
        geometry_s += time.perf_counter() - g0
        bb = boundary_batch(bounds, device)
        with torch.no_grad(), torch.autocast(device.type, torch.bfloat16, enabled=bf16):
            place_logits = model.stage2(h, ob["mask"], item, rotation, **bb)
            place = _sample(place_logits, gen)
            value = model.value(h, ob["mask"], ob["scalars"]) if store else None
        g0 = time.perf_counter()
        results = envs.place(place.tolist())
        geometry_s += time.perf_counter() - g0
        reward = np.array([r for r, _, _ in results])
        returns += reward
        if store:
            lp = (torch.log_softmax(s1.item_logits.float(), -1)[torch.arange(len(item)), item]
                  + torch.log_softmax(rot_logits.float(), -1)[torch.arange(len(item)), rotation]
                  + torch.log_softmax(place_logits.float(), -1)[torch.arange(len(item)), place])
            steps.append({"obs": obs, "bounds": bounds, "item": item.cpu(), "rotation": rotation.cpu(),
                          "place": place.cpu(), "logp": lp.cpu(), "value": value.float().cpu(),
                          "reward": torch.as_tensor(reward * reward_scale, dtype=torch.float32),
                          "done": torch.full((envs.num_envs,), float(t == episode_steps - 1))})
        obs = [o for _, _, o in results]
    peak = np.array([o.scalars[1] for o in obs])
    return steps, {"episode_return": float(returns.mean()), "start_occupancy": float(start.mean()),
                   "peak_occupancy": float(peak.mean()), "peaks": peak, "start_observations": start_obs,
                   "geometry_s": geometry_s}


def rollout(model: ActorCritic, envs: VecEnv, kits: KitSource, args: Args, update: int, rank: int,
            device: torch.device, bf16: bool) -> tuple[list[dict], dict]:
    """One update's batch of episodes on freshly drawn kits; the warm-up steps are not stored."""
    rng = np.random.default_rng([args.seed, rank, update])
    gen = torch.Generator().manual_seed(int(rng.integers(2**62)))
    batch_kits = [kits.draw(rng) for _ in range(envs.num_envs)]
    seeds = [[args.seed, rank, update, e] for e in range(envs.num_envs)]
    steps, stats = play(model, envs, batch_kits, seeds, args.episode_steps, gen, device, bf16,
                        store_from=args.warmup_steps, reward_scale=args.reward_scale)
    del stats["peaks"], stats["start_observations"]
    return steps, stats


def advantages(steps: list[dict], args: Args) -> tuple[torch.Tensor, torch.Tensor]:
    """GAE over the stored steps (T, E); an episode's last step is terminal."""
    rewards = torch.stack([s["reward"] for s in steps])
    values = torch.stack([s["value"] for s in steps])
    dones = torch.stack([s["done"] for s in steps])
    adv = torch.zeros_like(rewards)
    last = torch.zeros(rewards.shape[1])
    for t in reversed(range(len(steps))):
        next_value = values[t + 1] if t + 1 < len(steps) else torch.zeros_like(last)
        nonterminal = 1.0 - dones[t]
        delta = rewards[t] + args.gamma * next_value * nonterminal - values[t]
        last = delta + args.gamma * args.gae_lambda * nonterminal * last
        adv[t] = last
    return adv, adv + values


def flatten(steps: list[dict], adv: torch.Tensor, ret: torch.Tensor) -> dict:
    obs = [o for s in steps for o in s["obs"]]
    bounds = [b for s in steps for b in s["bounds"]]
    flat = {**observation_batch(obs), **boundary_batch(bounds)}
    for key in ("item", "rotation", "place", "logp", "value"):
        flat[key] = torch.cat([s[key] for s in steps])
    flat["advantage"], flat["return"] = adv.flatten(), ret.flatten()
    return flat


def ppo_update(model: nn.Module, optimizer: torch.optim.Optimizer, data: dict, args: Args, update: int,
               device: torch.device, bf16: bool, imitation: dict | None = None) -> dict:
    adv = data["advantage"]
    if args.norm_adv:
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    keep = torch.nonzero(adv.abs() >= args.adv_filter).squeeze(-1)
    gen = torch.Generator().manual_seed(int(np.random.default_rng([args.seed, update, 7]).integers(2**62)))
    distributed = torch.distributed.is_available() and torch.distributed.is_initialized()
    if distributed:  # every rank must make the same number of optimizer steps
        count = torch.tensor(len(keep), device=device)
        torch.distributed.all_reduce(count, op=torch.distributed.ReduceOp.MIN)
        keep = keep[torch.randperm(len(keep), generator=gen)[:int(count)]]
    total = len(data["advantage"])
    data = {k: v[keep] for k, v in data.items()}
    adv = adv[keep]
    n = len(keep)
    stats = {"value_loss": 0.0, "policy_loss": 0.0, "approx_kl": 0.0, "clip_fraction": 0.0, "entropy_item": 0.0,
             "entropy_rot": 0.0, "entropy_place": 0.0, "imitation_loss": 0.0,
             "filtered_fraction": 1.0 - n / max(total, 1), "epochs": 0}
    model.train()
    batches = 0
    for epoch in range(args.update_epochs):
        order = torch.randperm(n, generator=gen)
        kls = []
        for start in range(0, n, args.minibatch_size):
            idx = order[start:start + args.minibatch_size]
            mb = {k: v[idx].to(device) for k, v in data.items()}
            with torch.autocast(device.type, torch.bfloat16, enabled=bf16):
                out = model(mb)
            logratio = out["logp"].float() - mb["logp"]
            ratio = logratio.exp()
            with torch.no_grad():
                approx_kl = ((ratio - 1) - logratio).mean()
                kls.append(float(approx_kl))
                stats["clip_fraction"] += float(((ratio - 1.0).abs() > args.clip_coef).float().mean())
            a = adv[idx].to(device)
            pg_loss = torch.max(-a * ratio, -a * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
            value = out["value"].float()
            if args.clip_vloss:
                clipped = mb["value"] + (value - mb["value"]).clamp(-args.clip_coef, args.clip_coef)
                v_loss = 0.5 * torch.max((value - mb["return"]) ** 2, (clipped - mb["return"]) ** 2).mean()
            else:
                v_loss = 0.5 * ((value - mb["return"]) ** 2).mean()
            ent = {k: out[f"entropy_{k}"].float().mean() for k in ("item", "rot", "place")}
            entropy_bonus = (args.ent_coef_item * ent["item"] + args.ent_coef_rot * ent["rot"]
                             + args.ent_coef_place * ent["place"])
            loss = pg_loss - entropy_bonus + args.vf_coef * v_loss
            optimizer.zero_grad()
            loss.backward()
            if imitation is not None:   # the teacher's loss, a second backward (DDP-safe)
                picks = torch.randint(len(imitation["mask"]), (len(idx),), generator=gen)
                im_batch = {k: v[picks].to(device) for k, v in imitation.items()}
                with torch.autocast(device.type, torch.bfloat16, enabled=bf16):
                    im = model(im_batch)
                im_loss = imitation_loss(im, im_batch)
                # 0 * V keeps the critic in the graph: DDP expects every parameter's gradient
                (args.imitation_coef * im_loss + 0.0 * im["value"].float().sum()).backward()
                stats["imitation_loss"] += im_loss.item()
            nn.utils.clip_grad_norm_(model.parameters(), args.max_grad_norm)
            optimizer.step()
            batches += 1
            stats["value_loss"] += v_loss.item()
            stats["policy_loss"] += pg_loss.item()
            for k in ent:
                stats[f"entropy_{k}"] += ent[k].item()
        stats["epochs"] = epoch + 1
        kl = torch.tensor(float(np.mean(kls)) if kls else 0.0, device=device)
        if distributed:
            torch.distributed.all_reduce(kl)
            kl /= torch.distributed.get_world_size()
        stats["approx_kl"] = float(kl)
        if stats["approx_kl"] > args.target_kl:   # the policy moved far enough for this rollout
            break
    for k in ("value_loss", "policy_loss", "clip_fraction", "entropy_item", "entropy_rot", "entropy_place",
              "imitation_loss"):
        stats[k] /= max(batches, 1)
    return stats


class _Evaluate(nn.Module):
    """forward(batch) = ActorCritic.evaluate(batch) (or candidate_scores / option_scores /
    slice_scores for a ranking / elites / slices teacher's batch: imitation.forward), so DDP can
    wrap it."""

    def __init__(self, core: ActorCritic):
        super().__init__()
        self.core = core

    def forward(self, batch: dict) -> dict:
        return forward(self.core, batch)


def save_checkpoint(path: Path, core: ActorCritic, optimizer, args: Args, update: int, wall_s: float,
                    kits: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"model_config": core.cfg.to_dict(), "model": core.state_dict(), "optimizer": optimizer.state_dict(),
                "args": asdict(args), "update": update, "wall_s": wall_s, "kits": kits,
                "torch": torch.__version__}, tmp)
    os.replace(tmp, path)


def snapshot_path(out: Path, update: int) -> Path:
    return out.with_name(f"{out.stem}.u{update:05d}.pt")


def train(args: Args, kits: KitSource, out: Path, resume: Path | None = None, log=print,
          kit_info: dict | None = None, stop_after_updates: int | None = None,
          time_limit_s: float | None = None, snapshot_every: int = 0, teacher: Teacher | None = None) -> Path:
    """Train (or resume) and write checkpoints to `out`, the CSV log to `out` + .csv. This call
    stops early after `stop_after_updates` updates or once `time_limit_s` has passed (at an
    update's end); resuming the checkpoint then continues the same run exactly. Every
    `snapshot_every` updates a policy-only snapshot `<out stem>.uNNNNN.pt` is kept (the
    checkpoint-vs-inference study, seed §5.3). With `imitation_samples`, `teacher(kits, count, seed,
    improving_only=...)` supplies the states and choices to clone (hybridnest/search/teacher.py's
    `heuristic_samples`); it must be deterministic in its seed for a resume to repeat the run."""
    distributed = "WORLD_SIZE" in os.environ and int(os.environ["WORLD_SIZE"]) > 1
    if distributed:
        torch.distributed.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    rank = torch.distributed.get_rank() if distributed else 0
    device = _device()
    bf16 = _bf16(args, device)
    torch.manual_seed(args.seed)
    core = ActorCritic(ModelConfig()).to(device)
    optimizer = torch.optim.Adam(core.parameters(), lr=args.learning_rate, eps=args.adam_eps)
    start_update, wall0 = 0, 0.0
    if resume is not None:
        ckpt = torch.load(resume, map_location=device, weights_only=False)
        saved = Args(**{k: v for k, v in ckpt["args"].items() if k in {f.name for f in fields(Args)}})
        if asdict(saved) | {"total_steps": 0} != asdict(args) | {"total_steps": 0}:
            raise ValueError(f"{resume}: trained with other arguments; resume with the same ones (only --steps may grow)")
        core.load_state_dict(ckpt["model"])
        optimizer.load_state_dict(ckpt["optimizer"])
        start_update, wall0 = ckpt["update"], ckpt["wall_s"]
    imitation = None
    if args.imitation_samples > 0 and (resume is None or args.imitation_coef > 0):
        if args.imitation_data:
            samples = stored_samples(args.imitation_data, args.imitation_samples)
        elif teacher is None:
            raise ValueError("imitation_samples > 0 needs a teacher or stored samples to draw them from")
        else:   # the samples are seeded, so a resumed run rebuilds the same ones for its auxiliary loss
            samples = teacher(kits, args.imitation_samples, args.seed + 1000 * rank,
                              improving_only=args.imitation_improving_only)
        imitation = imitation_batch(samples)
    if resume is None and imitation is not None and rank == 0:
        # only rank 0 imitates: DDP (below) starts every rank from rank 0's weights
        imitate(core, imitation, args.imitation_epochs, args.imitation_lr, args.minibatch_size, args.seed, log=log)
        if snapshot_every:   # the imitated prior, before any PPO update
            out.parent.mkdir(parents=True, exist_ok=True)
            save_policy(core, snapshot_path(out, 0), {"update": 0, "env_steps": 0, "wall_s": 0.0,
                                                      "kits": kit_info or {}})
    if args.imitation_coef == 0:
        imitation = None   # past the warm start only the auxiliary loss needs the samples
    model: nn.Module = _Evaluate(core)
    if distributed:
        # PPO's loss leaves the slice head out of its graph, a ranking teacher's stage 2, an elites
        # teacher's both stages
        model = nn.parallel.DistributedDataParallel(model, device_ids=[device.index] if device.type == "cuda" else None,
                                                    find_unused_parameters=core.slice_head is not None or
                                                    imitation is not None and "target" in imitation)
    log_path = out.with_suffix(out.suffix + ".csv")
    if rank == 0:
        out.parent.mkdir(parents=True, exist_ok=True)
        rows = []
        if resume is not None and log_path.exists():
            rows = [r for r in csv.DictReader(log_path.open()) if int(r["update"]) < start_update]
        with log_path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=LOG_FIELDS)
            w.writeheader()
            w.writerows(rows)
    envs = VecEnv(args.num_envs, args.env_workers, args.episode_steps)
    t_start = time.perf_counter()
    try:
        for update in range(start_update, args.num_updates):
            t0 = time.perf_counter()
            lr = args.learning_rate * (1.0 - update / args.num_updates if args.anneal_lr else 1.0)
            for group in optimizer.param_groups:
                group["lr"] = lr
            steps, roll = rollout(core, envs, kits, args, update, rank, device, bf16)
            t1 = time.perf_counter()
            adv, ret = advantages(steps, args)
            stats = ppo_update(model, optimizer, flatten(steps, adv, ret), args, update, device, bf16, imitation)
            t2 = time.perf_counter()
            if rank == 0:
                wall = wall0 + time.perf_counter() - t_start
                row = {"update": update, "env_steps": (update + 1) * args.steps_per_update, "wall_s": round(wall, 2),
                       "lr": lr, **roll, **stats, "env_steps_per_s": args.steps_per_update / (t1 - t0),
                       "updates_per_s": 1.0 / (t2 - t0), "rollout_s": t1 - t0, "learn_s": t2 - t1}
                with log_path.open("a", newline="") as f:
                    csv.DictWriter(f, fieldnames=LOG_FIELDS).writerow(
                        {k: (round(v, 6) if isinstance(v, float) else v) for k, v in row.items()})
                save_checkpoint(out, core, optimizer, args, update + 1, wall, kit_info or {})
                if snapshot_every and (update + 1) % snapshot_every == 0:
                    save_policy(core, snapshot_path(out, update + 1),
                                {"update": update + 1, "env_steps": row["env_steps"], "wall_s": wall, "kits": kit_info or {}})
                log(f"update {update + 1}/{args.num_updates}: return {roll['episode_return']:.4f}, peak "
                    f"{roll['peak_occupancy']:.2%} (start {roll['start_occupancy']:.2%}), kl {stats['approx_kl']:.4f}, "
                    f"{row['env_steps_per_s']:.0f} env steps/s")
            stop = (stop_after_updates is not None and update + 1 - start_update >= stop_after_updates) or \
                (time_limit_s is not None and time.perf_counter() - t_start >= time_limit_s)
            if distributed:  # every rank must leave the loop at the same update
                flag = torch.tensor(float(stop), device=device)
                torch.distributed.all_reduce(flag)
                stop = flag.item() > 0
            if stop and update + 1 < args.num_updates:
                if rank == 0:
                    log(f"stopped after update {update + 1}; continue with --resume {out}")
                break
    finally:
        envs.close()
        if distributed:
            torch.distributed.destroy_process_group()
    return out
