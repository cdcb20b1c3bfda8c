"""Budget studies (`hybridnest study`): optuna tunes how a search spends its budget.

A trial is a `SearchConfig` (episode length, elite buffer size and resampling rate, the move mix,
rotation proposals, and with a policy: episodes per worker, temperature, policy/heuristic mix,
stage 2); its objective is the mean occupancy over the given kits, each solved by the caller's
`occupancy` with the same budget, seed and workers. The running mean is reported after every kit so the median pruner can
stop hopeless trials early. Storage: SQLite by default; an RDB URL (PostgreSQL) shared by several
machines running the same command turns the study into a distributed one (optuna coordinates
the trials through the database).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import optuna

from hybridnest.instance import Instance

from .config import SearchConfig


def suggest(trial: optuna.Trial, base: SearchConfig) -> SearchConfig:
    """The search space around `base` (its policy, if any, stays)."""
    cfg = replace(
        base,
        episode_patience=trial.suggest_int("episode_patience", 40, 400, log=True),
        elite_min=trial.suggest_int("elite_min", 2, 32, log=True),
        elite_fraction=trial.suggest_float("elite_fraction", 1e-4, 1e-2, log=True),
        elite_rate=trial.suggest_float("elite_rate", 0.0, 0.9),
        final_share=trial.suggest_float("final_share", 0.0, 0.5),
        aspect_starts=trial.suggest_float("aspect_starts", 0.0, 1.0),
        aspect_max=trial.suggest_float("aspect_max", 1.0, 4.0),
        greedy_aspect=trial.suggest_float("greedy_aspect", 1.0, 8.0, log=True),
        greedy_copies=trial.suggest_int("greedy_copies", 4, 64, log=True),
        lattice_starts=trial.suggest_float("lattice_starts", 0.0, 0.6),
        lattice_copies=trial.suggest_int("lattice_copies", 1, 8),
        boundary_pick=trial.suggest_float("boundary_pick", 0.0, 1.0),
        ruin_rate=trial.suggest_float("ruin_rate", 0.0, 0.5),
        side_ruin=trial.suggest_float("side_ruin", 0.0, 1.0),
        ruin_draws=trial.suggest_int("ruin_draws", 1, 4),
        compress_share=trial.suggest_float("compress_share", 0.0, 0.9),
        compress_ratio=trial.suggest_float("compress_ratio", 5e-4, 0.05, log=True),
        compress_swap=trial.suggest_float("compress_swap", 0.0, 0.5),
        compress_moves=trial.suggest_categorical("compress_moves", [0.0, 1.0, 2.0, 5.0, 10.0]),
        compress_gate=trial.suggest_float("compress_gate", 0.0, 0.5),
        separator_rotations=trial.suggest_int("separator_rotations", 1, 8, log=True),
        reshape_share=trial.suggest_float("reshape_share", 0.0, 1.0),
        reshape_max=trial.suggest_float("reshape_max", 1.2, 4.0, log=True),
        keep_rotation=trial.suggest_float("keep_rotation", 0.1, 0.6),
        nudge_rotation=trial.suggest_float("nudge_rotation", 0.0, 0.4),
        aligned_rotation=trial.suggest_float("aligned_rotation", 0.0, 0.3),
        nfp_time_share=trial.suggest_float("nfp_time_share", 0.05, 0.9),
    )
    if base.policy:
        cfg = replace(
            cfg,
            policy_episodes=trial.suggest_int("policy_episodes", 1, 64, log=True),
            policy_mix=trial.suggest_float("policy_mix", 0.0, 1.0),
            policy_temperature=trial.suggest_float("policy_temperature", 0.3, 2.0, log=True),
            policy_stage2=trial.suggest_categorical("policy_stage2", ["exact", "policy"]),
        )
    return cfg


def run_study(kits: list[Instance], occupancy: Callable[[Instance, SearchConfig], float], trials: int,
              storage: str, name: str, base: SearchConfig, seed: int = 0, log=print) -> optuna.Study:
    """Run `trials` trials; `occupancy(kit, config)` solves one kit at the study's budget (the caller
    sits above the search: hybridnest/cli.py passes api.solve)."""

    def objective(trial: optuna.Trial) -> float:
        cfg = suggest(trial, base)
        scores = []
        for k, inst in enumerate(kits):
            scores.append(occupancy(inst, cfg))
            trial.report(sum(scores) / len(scores), k)
            if trial.should_prune():
                raise optuna.TrialPruned()
        mean = sum(scores) / len(scores)
        log(f"trial {trial.number}: mean occupancy {mean:.4%}")
        return mean

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = open_study(storage, name, seed)
    study.optimize(objective, n_trials=trials)
    return study


def open_study(storage: str, name: str, seed: int, retries: int = 4) -> optuna.Study:
    """Create or join the study. Processes starting together on an empty database race to create
    optuna's tables; the losers retry and join."""

    def create() -> optuna.Study:
        return optuna.create_study(study_name=name, storage=storage, direction="maximize", load_if_exists=True,
                                   sampler=optuna.samplers.TPESampler(seed=seed),
                                   pruner=optuna.pruners.MedianPruner(n_startup_trials=3))

    if storage.startswith(("postgresql", "mysql")):
        for attempt in range(retries):
            try:
                return create()
            except ImportError:
                raise
            except Exception:  # noqa: BLE001 - the schema race surfaces as a driver-specific error
                time.sleep(1.0 + attempt)
    return create()


def best_config(study: optuna.Study, base: SearchConfig) -> SearchConfig:
    """The best trial's configuration, as a complete `SearchConfig`."""
    return replace(base, **study.best_trial.params)


def write_config(cfg: SearchConfig, path: str | Path) -> None:
    Path(path).write_text(json.dumps(cfg.to_dict(), indent=1) + "\n")
