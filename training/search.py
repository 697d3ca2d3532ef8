"""``python -m training.search``: the best constant admittance for TableCarry, its per-episode oracle, the
variable-admittance gain and the stability observer's gains, the best constant under a success constraint, and the
conditions-aware rule, searched on Ray.

    python -m training.search tune   [--out vkc_gym/data/table_carry_search.json] [--address ADDR] [--workers 2]
                                     [--episodes-per-family 2] [--duration 12]
    python -m training.search va     [--search vkc_gym/data/table_carry_search.json] [--gains 0.1 0.25 0.5]
    python -m training.search oracle [--out vkc_gym/data/table_carry_oracle.json] [--address ADDR] [--workers 2]
                                     [--episodes-per-family 3] [--duration 12] [--damping 0.4 0.16 0.064]
    python -m training.search so     [--search vkc_gym/data/table_carry_search.json] [--episodes-per-family 5]
    python -m training.search safe   [--out vkc_gym/data/table_carry_safe_search.json] [--episodes-per-family 20]
                                     [--long-episodes-per-family 10] [--long-duration 24] [--min-success 0.99]
    python -m training.search adopt  [--safe vkc_gym/data/table_carry_safe_search.json] [--search ...]
    python -m training.search conditions [--out vkc_gym/data/table_carry_conditions.json] [--episodes-per-family 6]
                                     [--reuse vkc_gym/data/table_carry_safe_search.json]
    python -m training.search train  --seeds 1 2 3 [--runs-root runs/seeds] [--address ADDR] [--workers 2]
                                     VKC-TRAIN-ARGS (e.g. --algo ppo --timesteps 102400)
    python -m training.search compare [--runs-root runs/compare] [--timesteps 51200] [--episodes 40]
                                     [--candidates mlp lstm history bandit ramp] (:mod:`training.compare`)

**What is searched.** A grid over the two weight groups that move the interaction force (issue 13: the four QP
weight groups barely do, so they stay at 1): the admittance damping ``D`` and the virtual mass ``M``, as
multipliers on the reference values ``D_ref`` = (40 N·s/m ×3, 10 N·m·s/rad ×3) (the controller's default) and
``M_ref`` = (20 kg ×3, 5 kg·m² ×3) (TableCarry's former default), :data:`DAMPING_GRID` × :data:`MASS_GRID`.
Every grid point runs the same episodes: ``episodes-per-family`` seeds from
:data:`vkc_gym.baselines.TUNING_SEED_BASE` per path family, in TableCarry's randomised default conditions, for
``duration`` simulated seconds. The score is the objective ``J`` of :mod:`vkc_gym.baselines` (mean force
+ 2 × oscillation + 100 N × termination), averaged over the episodes; the best constant is the grid point with the
lowest mean ``J``. ``tune`` then tunes the variable-admittance gain α (:data:`VA_GAINS`) around that constant on
the same tuning episodes (``va`` repeats only that step, on the best constant of an existing search file), and the
stability observer's gains (:data:`SO_CANDIDATES`) around it on :data:`SO_EPISODES_PER_FAMILY` tuning seeds per
family (``so`` repeats only that step).

``safe`` re-chooses the best constant under a success constraint, on a tuning set large enough to see a 2 %
failure rate: every cell of :data:`SAFE_DAMPING_GRID` × :data:`SAFE_MASS_GRID` on 150 tuning episodes (20 seeds per
family of 12 s and 10 further ones of 24 s: failures grow with the episode's length); the chosen cell has the lowest
mean J among those succeeding on ≥ :data:`MIN_SUCCESS` of them (:func:`choose_constrained`). It becomes the
default only if it also fails no more often than the previous defaults on the held-out set (README).

``conditions`` fits the conditions-aware upper reference: every cell of :data:`RULE_DAMPING_GRID` ×
:data:`RULE_MASS_GRID` on the same tuning episodes, then per drawn delay (0–3 ticks) the cell of lowest mean J over
that delay's episodes (:func:`fit_conditions_rule`); the evaluation runs it on the held-out set
(``headroom_conditions_aware``).

``oracle`` runs the same grid on the *held-out* episodes of ``vkc-eval table-carry`` (seeds from
:data:`vkc_gym.baselines.HELD_OUT_SEED`): per episode, the oracle is the grid point that scores best on that very
episode, an upper bound on what choosing constant weights per condition could gain (the headroom). Nothing is
tuned on it; the evaluation only reads its file. The shipped oracle ran the grid without its lowest damping row
(``--damping 0.4 0.16 0.064``: D × 0.0256 was never the best on average and fails one episode in ten), at the
evaluation's 12 s: a smaller grid can only make the measured headroom smaller (conservative).

``train`` runs ``vkc-train`` once per seed, each run one Ray task of one CPU and an ordinary run folder
``<runs-root>/seed_<S>`` (:func:`train_seeds`); every seed's arguments are checked before anything starts.

**Distributed.** Each (grid point, episode) is one plain Ray task (``@ray.remote``): local by default, with
``--workers`` CPUs (this machine: 2), or on a running cluster with ``--address`` (``ray://host:10001`` or
``auto``). Workers keep one environment per configuration. Ray is a dependency of the ``train`` extra only;
``vkc_gym`` and ``evaluation`` never import it (they read the JSON files).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from training.errors import MissingExtraError, require_extra
from vkc_gym.baselines import (
    HELD_OUT_SEED,
    PATH_FAMILIES,
    REFERENCE_DAMPING,
    REFERENCE_MASS,
    TUNING_SEED_BASE,
    episodes,
)

#: The grid of multipliers on ``D_ref`` and ``M_ref`` (log-spaced; the old default D is 1, M is 1).
DAMPING_GRID = (0.4, 0.16, 0.064, 0.0256)
MASS_GRID = (0.25, 0.5, 1.0, 2.0)
#: The variable-admittance gains α [s²/m] tried around the best constant.
VA_GAINS = (0.1, 0.25, 0.5)
ENV_ID = "vkc_gym/TableCarry-v0"
#: ``safe``: the best constant under a success constraint, on a tuning set large enough to see a 2 % failure
#: rate: 150 episodes (20 seeds × 5 families of 12 s and 10 × 5 further ones of 24 s), the cells around the
#: unconstrained best (D × 0.16, M × 1) towards the safer, more damped side (D × 0.253 is the log-midpoint).
SAFE_DAMPING_GRID = (0.4, 0.253, 0.16)
SAFE_MASS_GRID = (1.0,)
SAFE_EPISODES_PER_FAMILY = 20
SAFE_LONG_EPISODES_PER_FAMILY = 10
SAFE_LONG_DURATION_S = 24.0
#: the success a constant must reach on the ``safe`` tuning episodes to be chosen
MIN_SUCCESS = 0.99
#: ``so``: the stability observer's candidate gains (fields of vkc_gym.baselines.StabilityObserverParams; the
#: rest at their defaults): where the index starts and completes the raise [1 N RMS above 2 Hz; on the tuning
#: episodes the best constant's index has a median of 0.1 and a 99th percentile of 0.27, an oscillating M × 0.25
#: a median of 0.5], and how far D and M rise [×] (D at most × 3: the action's range above the best constant).
SO_CANDIDATES = (
    {"index_on": 0.3, "index_full": 0.6, "damping_raise": 2.0, "mass_raise": 1.0},
    {"index_on": 0.3, "index_full": 0.6, "damping_raise": 2.0, "mass_raise": 2.0},
    {"index_on": 0.3, "index_full": 0.6, "damping_raise": 3.0, "mass_raise": 1.5},
    {"index_on": 0.5, "index_full": 1.0, "damping_raise": 2.0, "mass_raise": 1.0},
    {"index_on": 0.5, "index_full": 1.0, "damping_raise": 2.0, "mass_raise": 2.0},
    {"index_on": 0.5, "index_full": 1.0, "damping_raise": 3.0, "mass_raise": 1.5},
)
SO_EPISODES_PER_FAMILY = 5
#: ``conditions``: the grid the conditions-aware rule chooses from (the cells the action can reach around the
#: defaults, D × 0.0256 and M × 0.25 left out: they fail or lose in every delay of the search's table), the
#: tuning seeds per family, and the fewest episodes of a delay for it to get its own cell. (M × 2 left out too: on
#: the search's tuning episodes it loses to M × 1 at every D.)
RULE_DAMPING_GRID = (0.4, 0.16, 0.064)
RULE_MASS_GRID = (0.5, 1.0)
RULE_EPISODES_PER_FAMILY = 6
RULE_MIN_EPISODES = 3
RULE_MAX_DELAY_TICKS = 3
DATA_DIR = Path(__file__).resolve().parent.parent / "vkc_gym" / "data"
SEARCH_FILE = DATA_DIR / "table_carry_search.json"
ORACLE_FILE = DATA_DIR / "table_carry_oracle.json"
SAFE_FILE = DATA_DIR / "table_carry_safe_search.json"
CONDITIONS_FILE = DATA_DIR / "table_carry_conditions.json"

_ENVS: dict = {}


def env_kwargs(damping_multiplier: float, mass_multiplier: float) -> dict:
    """TableCarry's arguments for one grid point: the reference ``D``, ``M`` scaled (the action then stays zero)."""
    from controller import ControllerConfig
    from vkc_gym.envs.table_carry import TABLE_CARRY_POSTURE_GAIN

    config = ControllerConfig(
        vkc_posture_gain=TABLE_CARRY_POSTURE_GAIN,
        admittance_damping=tuple(d * damping_multiplier for d in REFERENCE_DAMPING),
    )
    return {
        "controller_config": config,
        "admittance_mass": tuple(m * mass_multiplier for m in REFERENCE_MASS),
        "action_rate_limit": None,  # the baselines' actions are the residual itself, not a rate
    }


def run_point(
    damping: float,
    mass: float,
    family: str,
    seed: int,
    duration_s: float,
    va_gain: float | None = None,
    baseline: tuple | None = None,
):
    """One episode at a grid point (``va_gain``: the variable admittance around it instead of the constant;
    ``baseline``: any :func:`vkc_gym.baselines.make_policy` description, run around it)."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401
    from vkc_gym.baselines import (
        ConstantWeights,
        VariableAdmittance,
        VariableAdmittanceParams,
        make_policy,
        run_episode,
    )

    key = (damping, mass)
    if key not in _ENVS:
        _ENVS[key] = gym.make(ENV_ID, max_episode_steps=10**9, **env_kwargs(damping, mass))
    env = _ENVS[key]
    if baseline is not None:
        policy = make_policy(env.unwrapped, baseline)
    elif va_gain is None:
        policy = ConstantWeights(np.zeros(env.action_space.shape))
    else:
        policy = VariableAdmittance(env, VariableAdmittanceParams(gain=va_gain))
    out = run_episode(env, policy, seed, duration_s, {"family": family})
    out.update(family=family, seed=int(seed), damping_multiplier=damping, mass_multiplier=mass, va_gain=va_gain)
    out["duration_s"] = float(duration_s)
    if baseline is not None:
        out["baseline"] = list(baseline)
    return out


def _summary(rows: list[dict]) -> dict:
    J = np.array([r["objective"] for r in rows])
    return {
        "objective_mean": float(J.mean()),
        "objective_std": float(J.std(ddof=1)) if len(J) > 1 else 0.0,
        "interaction_force_mean_n": float(np.mean([r["interaction_force_mean_n"] for r in rows])),
        "interaction_force_max_n": float(np.mean([r["interaction_force_max_n"] for r in rows])),
        "oscillation": float(np.mean([r["oscillation"] for r in rows])),
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "episodes": len(rows),
    }


def _ray(address: str | None, workers: int):
    """Ray, initialised on ``address`` or locally with ``workers`` CPUs (once per process)."""
    require_extra("search", "the search (Ray tasks)")
    import ray

    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            # the driver's PYTHONPATH reaches the local workers (a worktree's packages over the installed ones)
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    return ray


def _train_one(argv: list[str]) -> int:
    """One ``vkc-train`` run (a Ray task): its exit status."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from training.__main__ import main as train_main

    return train_main(argv)


def train_seeds(
    seeds: Sequence[int], train_argv: Sequence[str], runs_root: Path, address: str | None = None, workers: int = 2
) -> list[dict]:
    """``vkc-train TRAIN_ARGV --seed S --run-dir RUNS_ROOT/seed_S`` for every seed, each one Ray task of one CPU
    (local by default, ``address`` for a cluster): ordinary run folders, trained in parallel. Every seed's
    configuration is resolved first, so bad arguments or hyperparameters (or a run folder already there) are refused
    before anything is written or started (:class:`training.errors.TrainingError`)."""
    from training.__main__ import build_parser, resolve_new
    from training.errors import TrainingError

    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise TrainingError(f"--seeds must name distinct seeds, got {seeds}")
    for flag in ("--seed", "--run-dir", "--resume"):
        if any(a == flag or a.startswith(flag + "=") for a in train_argv):
            raise TrainingError(f"{flag} is set per seed by `training.search train`; leave it out")
    argvs = []
    for s in seeds:
        run_dir = Path(runs_root) / f"seed_{s}"
        argv = [*train_argv, "--seed", str(s), "--run-dir", str(run_dir), "--no-progress-bar"]
        try:
            parsed = build_parser().parse_args(argv)
        except SystemExit:  # vkc-train's parser printed its one-line message
            raise TrainingError(f"vkc-train refused the arguments {' '.join(train_argv)!r}") from None
        resolve_new(parsed)
        if run_dir.exists():
            raise TrainingError(f"run folder {str(run_dir)!r} already exists (pick another --runs-root)")
        argvs.append(argv)
    ray = _ray(address, workers)
    task = ray.remote(num_cpus=1)(_train_one)
    refs = {task.remote(argv): s for s, argv in zip(seeds, argvs)}
    out = {}
    pending = list(refs)
    start = time.perf_counter()
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        s = refs[done[0]]
        code = int(ray.get(done[0]))
        out[s] = {"seed": s, "run_dir": str(Path(runs_root) / f"seed_{s}"), "exit_status": code}
        print(f"train seed {s}: exit {code} → {out[s]['run_dir']}  [{time.perf_counter() - start:.0f} s]", flush=True)
    return [out[s] for s in seeds]


def _ray_map(calls: Sequence[tuple], address: str | None, workers: int, label: str) -> list[dict]:
    """Run ``run_point(*args)`` for every ``args`` as Ray tasks; one line per finished task."""
    ray = _ray(address, workers)
    task = ray.remote(num_cpus=1)(run_point)
    refs = {task.remote(*args): i for i, args in enumerate(calls)}
    out: list[dict | None] = [None] * len(calls)
    pending = list(refs)
    start = time.perf_counter()
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        r = ray.get(done[0])
        out[refs[done[0]]] = r
        n = len(calls) - len(pending)
        va = "" if r["va_gain"] is None else f" α {r['va_gain']:g}"
        va += f" {r['baseline'][0]}" if "baseline" in r else ""
        va += f" {r['duration_s']:g} s"
        print(
            f"{label} {n}/{len(calls)} D×{r['damping_multiplier']:g} M×{r['mass_multiplier']:g}{va}"
            f" {r['family']} s{r['seed']}: J {r['objective']:.2f}  [{time.perf_counter() - start:.0f} s]",
            flush=True,
        )
    return out  # type: ignore[return-value]


def grid_points(damping_grid=DAMPING_GRID, mass_grid=MASS_GRID) -> list[tuple[float, float]]:
    return [(float(d), float(m)) for d in damping_grid for m in mass_grid]


def tune(
    per_family: int = 2,
    duration_s: float = 12.0,
    address: str | None = None,
    workers: int = 2,
    damping_grid=DAMPING_GRID,
    mass_grid=MASS_GRID,
    va_gains=VA_GAINS,
    families=PATH_FAMILIES,
    so_candidates=SO_CANDIDATES,
    so_per_family: int = SO_EPISODES_PER_FAMILY,
) -> dict:
    """The grid search on the tuning seeds, then the variable-admittance gain and the stability observer's gains at
    the best point (module docstring)."""
    eps = episodes(TUNING_SEED_BASE, per_family, families)
    points = grid_points(damping_grid, mass_grid)
    rows = _ray_map([(d, m, f, s, duration_s) for d, m in points for f, s in eps], address, workers, "grid")
    table = []
    for d, m in points:
        sel = [r for r in rows if r["damping_multiplier"] == d and r["mass_multiplier"] == m]
        table.append({"damping_multiplier": d, "mass_multiplier": m, **_summary(sel)})
    best = min(table, key=lambda r: r["objective_mean"])
    d, m = best["damping_multiplier"], best["mass_multiplier"]
    va, va_rows = tune_variable_admittance(d, m, eps, duration_s, address, workers, va_gains)
    so, so_rows = tune_stability_observer(d, m, so_per_family, duration_s, address, workers, so_candidates, families)
    return {
        "kind": "table-carry constant-weight search",
        **_grid_header("tuning", TUNING_SEED_BASE, per_family, families, duration_s, damping_grid, mass_grid),
        "reference_damping": list(REFERENCE_DAMPING),
        "reference_mass": list(REFERENCE_MASS),
        "grid": table,
        "best": {
            "damping_multiplier": d,
            "mass_multiplier": m,
            "admittance_damping": [x * d for x in REFERENCE_DAMPING],
            "admittance_mass": [x * m for x in REFERENCE_MASS],
            "objective_mean": best["objective_mean"],
        },
        "variable_admittance": va,
        "stability_observer": so,
        "episodes": [_strip(r) for r in rows + va_rows],
        "stability_observer_episodes": [_strip(r) for r in so_rows],
    }


def tune_variable_admittance(d, m, eps, duration_s, address, workers, va_gains=VA_GAINS):
    """The variable-admittance gain α around the constant (D × d, M × m) on the episodes ``eps``."""
    va_rows = _ray_map([(d, m, f, s, duration_s, g) for g in va_gains for f, s in eps], address, workers, "va")
    va_table = [{"gain": g, **_summary([r for r in va_rows if r["va_gain"] == g])} for g in va_gains]
    va_best = min(va_table, key=lambda r: r["objective_mean"])
    return {"gains": va_table, "best_gain": va_best["gain"]}, va_rows


def adopt_constrained(search_data: dict, safe_data: dict) -> dict:
    """The search file with its ``best`` replaced by ``safe``'s constrained choice (the grid's own winner kept as
    ``unconstrained_best``); the constraint must have been met."""
    c = safe_data["chosen"]
    if not c["constraint_met"]:
        raise ValueError(f"no cell of the safe search met its success constraint ({safe_data['min_success']:g})")
    d, m = float(c["damping_multiplier"]), float(c["mass_multiplier"])
    out = dict(search_data)
    out.setdefault("unconstrained_best", search_data["best"])
    out["best"] = {
        "damping_multiplier": d,
        "mass_multiplier": m,
        "admittance_damping": [x * d for x in search_data["reference_damping"]],
        "admittance_mass": [x * m for x in search_data["reference_mass"]],
        "objective_mean": c["objective_mean"],
        "success_rate": c["success_rate"],
        "chosen_by": (
            f"safe: the lowest mean J among the cells succeeding on ≥ {safe_data['min_success']:.0%} of "
            f"{len(safe_data['episodes']) // len(safe_data['grid'])} tuning episodes"
        ),
    }
    return out


def choose_constrained(table: list[dict], min_success: float) -> tuple[dict, bool]:
    """The row of lowest ``objective_mean`` among those with ``success_rate ≥ min_success``, and True; if none
    meets it, the most successful row (then the lowest J), and False."""
    ok = [r for r in table if r["success_rate"] >= min_success]
    if ok:
        return min(ok, key=lambda r: r["objective_mean"]), True
    return min(table, key=lambda r: (-r["success_rate"], r["objective_mean"])), False


def constrained(
    per_family: int = SAFE_EPISODES_PER_FAMILY,
    duration_s: float = 12.0,
    long_per_family: int = SAFE_LONG_EPISODES_PER_FAMILY,
    long_duration_s: float = SAFE_LONG_DURATION_S,
    min_success: float = MIN_SUCCESS,
    address: str | None = None,
    workers: int = 2,
    damping_grid=SAFE_DAMPING_GRID,
    mass_grid=SAFE_MASS_GRID,
    families=PATH_FAMILIES,
) -> dict:
    """The best constant under a success constraint (module docstring, ``safe``): every cell on ``per_family``
    tuning seeds per family of ``duration_s`` and ``long_per_family`` further ones of ``long_duration_s``; the
    cell of lowest mean J among those that succeed on at least ``min_success`` of them (none: the most successful,
    then the lowest J, flagged ``constraint_met: false``)."""
    if not 0.0 < min_success <= 1.0:
        raise ValueError(f"min_success must be in (0, 1], got {min_success!r}")
    short = episodes(TUNING_SEED_BASE, per_family, families)
    long = episodes(TUNING_SEED_BASE + per_family, long_per_family, families)
    eps = [(f, s, float(duration_s)) for f, s in short] + [(f, s, float(long_duration_s)) for f, s in long]
    points = grid_points(damping_grid, mass_grid)
    rows = _ray_map([(d, m, f, s, dur) for d, m in points for f, s, dur in eps], address, workers, "safe")
    table = []
    for d, m in points:
        sel = [r for r in rows if r["damping_multiplier"] == d and r["mass_multiplier"] == m]
        failed = [
            f"{r['family']} s{r['seed']} {r['duration_s']:g} s: {r['termination_reason']}"
            for r in sel
            if not r["success"]
        ]
        table.append({"damping_multiplier": d, "mass_multiplier": m, **_summary(sel), "failures": failed})
    chosen, met = choose_constrained(table, min_success)
    return {
        "kind": "table-carry constant-weight search under a success constraint",
        "seeds": "tuning",
        "first_seed": TUNING_SEED_BASE,
        "episodes_per_family": per_family,
        "duration_s": float(duration_s),
        "long_episodes_per_family": long_per_family,
        "long_first_seed": TUNING_SEED_BASE + per_family,
        "long_duration_s": float(long_duration_s),
        "families": list(families),
        "min_success": float(min_success),
        "damping_grid": [float(x) for x in damping_grid],
        "mass_grid": [float(x) for x in mass_grid],
        "grid": table,
        "chosen": {
            "damping_multiplier": chosen["damping_multiplier"],
            "mass_multiplier": chosen["mass_multiplier"],
            "objective_mean": chosen["objective_mean"],
            "success_rate": chosen["success_rate"],
            "constraint_met": met,
        },
        "episodes": [_strip(r) for r in rows],
    }


def fit_conditions_rule(rows: list[dict], fallback: tuple[float, float], min_episodes: int = RULE_MIN_EPISODES) -> list:
    """The conditions-aware rule from grid episodes (``rows``: every cell on the same tuning episodes): per drawn
    delay [ticks], the cell of lowest mean J over that delay's episodes; a delay with fewer than ``min_episodes``
    episodes (or none) keeps ``fallback`` (the best constant's (D ×, M ×))."""
    rule = []
    for delay in range(RULE_MAX_DELAY_TICKS + 1):
        sel = [r for r in rows if int(r["conditions"]["delay_ticks"]) == delay]
        cells = sorted({(r["damping_multiplier"], r["mass_multiplier"]) for r in sel})
        n = len({(r["family"], r["seed"]) for r in sel})
        entry = {"delay_ticks": delay, "episodes": n}
        if n < min_episodes:
            d, m = fallback
            entry.update(damping_multiplier=float(d), mass_multiplier=float(m), objective_mean=None, fallback=True)
        else:
            means = {
                c: float(np.mean([r["objective"] for r in sel if (r["damping_multiplier"], r["mass_multiplier"]) == c]))
                for c in cells
            }
            d, m = min(means, key=means.get)
            entry.update(damping_multiplier=d, mass_multiplier=m, objective_mean=means[(d, m)], fallback=False)
            entry["cell_objective_means"] = {f"{c[0]:g},{c[1]:g}": v for c, v in means.items()}
        rule.append(entry)
    return rule


def conditions(
    per_family: int = RULE_EPISODES_PER_FAMILY,
    duration_s: float = 12.0,
    address: str | None = None,
    workers: int = 2,
    damping_grid=RULE_DAMPING_GRID,
    mass_grid=RULE_MASS_GRID,
    families=PATH_FAMILIES,
    fallback: tuple[float, float] = (0.16, 1.0),
    known: Sequence[dict] = (),
) -> dict:
    """The conditions-aware rule's grid on tuning episodes and the rule fitted on it (:func:`fit_conditions_rule`).
    ``known``: episodes already run (e.g. ``safe``'s, the same seeds), taken instead of running them again."""
    eps = episodes(TUNING_SEED_BASE, per_family, families)
    points = grid_points(damping_grid, mass_grid)
    have = {
        (r["damping_multiplier"], r["mass_multiplier"], r["family"], r["seed"], r["duration_s"]): r
        for r in known
        if r.get("baseline") is None and r.get("va_gain") is None and "duration_s" in r
    }
    calls = [(d, m, f, s, float(duration_s)) for d, m in points for f, s in eps]
    ran = iter(_ray_map([c for c in calls if c not in have], address, workers, "conditions"))
    rows = [have[c] if c in have else next(ran) for c in calls]
    return {
        "kind": "table-carry conditions-aware rule (delay → constant cell)",
        **_grid_header("tuning", TUNING_SEED_BASE, per_family, families, duration_s, damping_grid, mass_grid),
        "reference_damping": list(REFERENCE_DAMPING),
        "reference_mass": list(REFERENCE_MASS),
        "fallback": {"damping_multiplier": float(fallback[0]), "mass_multiplier": float(fallback[1])},
        "rule": fit_conditions_rule(rows, fallback),
        "reused_episodes": sum(c in have for c in calls),
        "episodes": [_strip(r) for r in rows],
    }


def tune_stability_observer(
    d: float,
    m: float,
    per_family: int = SO_EPISODES_PER_FAMILY,
    duration_s: float = 12.0,
    address: str | None = None,
    workers: int = 2,
    candidates=SO_CANDIDATES,
    families=PATH_FAMILIES,
) -> tuple[dict, list[dict]]:
    """The stability observer's gains around the constant (D × d, M × m): every candidate of
    :data:`SO_CANDIDATES` (fields of :class:`vkc_gym.baselines.StabilityObserverParams`) on ``per_family`` tuning
    seeds per family; the best is the lowest mean J, ties (within 1e-9) to the earlier candidate."""
    eps = episodes(TUNING_SEED_BASE, per_family, families)
    calls = [
        (d, m, f, s, duration_s, None, ("stability_observer", tuple(sorted(c.items())), None))
        for c in candidates
        for f, s in eps
    ]
    rows = _ray_map(calls, address, workers, "so")
    table = []
    for i, c in enumerate(candidates):
        sel = rows[i * len(eps) : (i + 1) * len(eps)]
        table.append({"params": dict(c), **_summary(sel)})
    best = min(range(len(table)), key=lambda i: table[i]["objective_mean"])
    return {
        "around": {"damping_multiplier": float(d), "mass_multiplier": float(m)},
        "first_seed": TUNING_SEED_BASE,
        "episodes_per_family": per_family,
        "duration_s": float(duration_s),
        "candidates": table,
        "best_params": dict(candidates[best]),
    }, rows


def oracle(
    per_family: int = 3,
    duration_s: float = 12.0,
    address: str | None = None,
    workers: int = 2,
    damping_grid=DAMPING_GRID,
    mass_grid=MASS_GRID,
    families=PATH_FAMILIES,
    first_seed: int = HELD_OUT_SEED,
) -> dict:
    """The grid on the held-out episodes: per episode, the best grid point's ``J`` (module docstring)."""
    eps = episodes(first_seed, per_family, families)
    points = grid_points(damping_grid, mass_grid)
    rows = _ray_map([(d, m, f, s, duration_s) for d, m in points for f, s in eps], address, workers, "oracle")
    per_episode = []
    for f, s in eps:
        sel = [r for r in rows if r["family"] == f and r["seed"] == s]
        b = min(sel, key=lambda r: r["objective"])
        per_episode.append(
            {
                "family": f,
                "seed": s,
                "objective": b["objective"],
                "damping_multiplier": b["damping_multiplier"],
                "mass_multiplier": b["mass_multiplier"],
                "conditions": b["conditions"],
                "path_speed": b["path_speed"],
                "grid_objectives": {
                    f"{r['damping_multiplier']:g},{r['mass_multiplier']:g}": r["objective"] for r in sel
                },
            }
        )
    return {
        "kind": "table-carry per-episode oracle",
        **_grid_header("held-out", int(first_seed), per_family, families, duration_s, damping_grid, mass_grid),
        "per_episode": per_episode,
    }


def _grid_header(seeds: str, first_seed: int, per_family: int, families, duration_s, damping_grid, mass_grid) -> dict:
    """What every grid search's file says of its episodes and its grid (``seeds``: "tuning" or "held-out")."""
    return {
        "seeds": seeds,
        "first_seed": first_seed,
        "episodes_per_family": per_family,
        "families": list(families),
        "duration_s": float(duration_s),
        "damping_grid": [float(x) for x in damping_grid],
        "mass_grid": [float(x) for x in mass_grid],
    }


def _strip(r: dict) -> dict:
    return {k: v for k, v in r.items() if k != "series"}


def write_json(path: Path, data: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    os.replace(tmp, path)
    return path


def format_grid(search: dict) -> str:
    """The search's table of mean J per (D, M) multiplier, as Markdown (rows D, columns M; the best in bold)."""
    ms, ds = search["mass_grid"], search["damping_grid"]
    cells = {(r["damping_multiplier"], r["mass_multiplier"]): r for r in search["grid"]}
    b = search["best"]
    lines = ["| D × \\ M × | " + " | ".join(f"{m:g}" for m in ms) + " |", "|---|" + "---|" * len(ms)]
    for d in ds:
        row = []
        for m in ms:
            r = cells[(d, m)]
            txt = f"{r['objective_mean']:.1f} ({r['success_rate']:.0%})"
            row.append(f"**{txt}**" if (d, m) == (b["damping_multiplier"], b["mass_multiplier"]) else txt)
        lines.append(f"| {d:g} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def _positive_int(text: str) -> int:
    v = int(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive integer")
    return v


def _positive_float(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


def _fraction(text: str) -> float:
    v = float(text)
    if not 0.0 < v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be in (0, 1]")
    return v


def train_main(argv: Sequence[str]) -> int:
    """``python -m training.search train --seeds 1 2 3 [--runs-root runs/seeds] [--address A] [--workers 2]
    VKC-TRAIN-ARGS...``: one vkc-train run per seed as Ray tasks (:func:`train_seeds`). Exit 0 when every run
    finished, 1 if one failed, 2 on refused input (nothing written)."""
    from training.errors import TrainingError

    p = argparse.ArgumentParser(prog="python -m training.search train", description=train_main.__doc__)
    p.add_argument("--seeds", type=int, nargs="+", required=True, help="one training run per seed")
    p.add_argument("--runs-root", type=Path, default=Path("runs") / "seeds", help="run folders: ROOT/seed_<S>")
    p.add_argument("--address", default=None, help="a running Ray cluster (default: a local Ray)")
    p.add_argument("--workers", type=_positive_int, default=2, help="local Ray CPUs (default 2: two runs at once)")
    args, rest = p.parse_known_args(list(argv))
    try:
        results = train_seeds(args.seeds, rest, args.runs_root, args.address, args.workers)
    except TrainingError as err:
        print(f"python -m training.search train: error: {err}", file=sys.stderr)
        return 2
    return 0 if all(r["exit_status"] == 0 for r in results) else 1


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["train"]:
        return train_main(argv[1:])
    if argv[:1] == ["compare"]:
        from training.compare import main as compare_main

        return compare_main(argv[1:])
    p = argparse.ArgumentParser(prog="python -m training.search", description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=("tune", "va", "oracle", "safe", "adopt", "conditions", "so", "train", "compare"))
    p.add_argument("--search", type=Path, default=SEARCH_FILE, help="va: the search file to update")
    p.add_argument("--gains", type=_positive_float, nargs="+", default=list(VA_GAINS), help="va / tune: gains α")
    p.add_argument("--out", type=Path, default=None, help="output JSON (default: the shipped file it replaces)")
    p.add_argument("--address", default=None, help="a running Ray cluster (default: a local Ray)")
    p.add_argument("--workers", type=_positive_int, default=2, help="local Ray CPUs (default 2)")
    p.add_argument(
        "--episodes-per-family", type=_positive_int, default=None, help="seeds per family (tune 2, oracle 3)"
    )
    p.add_argument("--duration", type=_positive_float, default=None, help="simulated s (tune 12, oracle 12)")
    p.add_argument("--damping", type=_positive_float, nargs="+", default=None, help="D multipliers (per command)")
    p.add_argument("--mass", type=_positive_float, nargs="+", default=None, help="M multipliers (per command)")
    p.add_argument("--long-episodes-per-family", type=_positive_int, default=SAFE_LONG_EPISODES_PER_FAMILY)
    p.add_argument(
        "--long-duration", type=_positive_float, default=SAFE_LONG_DURATION_S, help="safe: long episodes [s]"
    )
    p.add_argument("--min-success", type=_fraction, default=MIN_SUCCESS, help="safe: the success constraint")
    p.add_argument("--safe", type=Path, default=SAFE_FILE, help="adopt: the safe search's file")
    p.add_argument("--reuse", type=Path, default=None, help="conditions: take the episodes of this file (safe's)")
    p.add_argument("--families", nargs="+", default=list(PATH_FAMILIES), choices=PATH_FAMILIES)
    args = p.parse_args(argv)
    try:
        if args.command != "adopt":  # adopt only reads the safe search's file
            require_extra("search", "the search (Ray tasks)")
    except MissingExtraError as err:
        print(f"python -m training.search: error: {err}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    common = dict(
        address=args.address,
        workers=args.workers,
        damping_grid=tuple(args.damping or DAMPING_GRID),
        mass_grid=tuple(args.mass or MASS_GRID),
        families=tuple(args.families),
    )
    if args.command == "va":
        data = json.loads(Path(args.search).read_text())
        eps = episodes(data["first_seed"], data["episodes_per_family"], data["families"])
        b = data["best"]
        va, va_rows = tune_variable_admittance(
            b["damping_multiplier"],
            b["mass_multiplier"],
            eps,
            data["duration_s"],
            args.address,
            args.workers,
            tuple(args.gains),
        )
        data["variable_admittance"] = va
        data["episodes"] = [e for e in data["episodes"] if e.get("va_gain") is None] + [_strip(r) for r in va_rows]
        out = write_json(args.out or args.search, data)
        print(
            f"variable admittance α = {va['best_gain']:g}: "
            + ", ".join(f"α {g['gain']:g} J {g['objective_mean']:.2f} ({g['success_rate']:.0%})" for g in va["gains"])
        )
    elif args.command == "tune":
        data = tune(
            per_family=args.episodes_per_family or 2,
            duration_s=args.duration or 12.0,
            va_gains=tuple(args.gains),
            **common,
        )
        out = write_json(args.out or SEARCH_FILE, data)
        print(format_grid(data))
        b = data["best"]
        print(
            f"best constant: D × {b['damping_multiplier']:g}, M × {b['mass_multiplier']:g} "
            f"(J {b['objective_mean']:.2f}); variable admittance α = {data['variable_admittance']['best_gain']:g}"
        )
    elif args.command == "safe":
        common.update(
            damping_grid=tuple(args.damping or SAFE_DAMPING_GRID), mass_grid=tuple(args.mass or SAFE_MASS_GRID)
        )
        data = constrained(
            per_family=args.episodes_per_family or SAFE_EPISODES_PER_FAMILY,
            duration_s=args.duration or 12.0,
            long_per_family=args.long_episodes_per_family,
            long_duration_s=args.long_duration,
            min_success=args.min_success,
            **common,
        )
        out = write_json(args.out or SAFE_FILE, data)
        for r in data["grid"]:
            print(
                f"D × {r['damping_multiplier']:g}, M × {r['mass_multiplier']:g}: J {r['objective_mean']:.2f}, "
                f"success {r['success_rate']:.1%} of {r['episodes']}"
                + (f" ({'; '.join(r['failures'])})" if r["failures"] else "")
            )
        c = data["chosen"]
        print(
            f"chosen: D × {c['damping_multiplier']:g}, M × {c['mass_multiplier']:g} "
            f"(constraint met: {c['constraint_met']})"
        )
    elif args.command == "adopt":
        data = adopt_constrained(json.loads(Path(args.search).read_text()), json.loads(Path(args.safe).read_text()))
        out = write_json(args.out or args.search, data)
        b = data["best"]
        print(f"best constant: D × {b['damping_multiplier']:g}, M × {b['mass_multiplier']:g} ({b['chosen_by']})")
        return 0
    elif args.command == "so":
        data = json.loads(Path(args.search).read_text())
        b = data["best"]
        so, so_rows = tune_stability_observer(
            b["damping_multiplier"],
            b["mass_multiplier"],
            per_family=args.episodes_per_family or SO_EPISODES_PER_FAMILY,
            duration_s=args.duration or 12.0,
            address=args.address,
            workers=args.workers,
            families=tuple(args.families),
        )
        data["stability_observer"] = so
        data["stability_observer_episodes"] = [_strip(r) for r in so_rows]
        out = write_json(args.out or args.search, data)
        for c in so["candidates"]:
            print(f"{c['params']}: J {c['objective_mean']:.2f} ({c['success_rate']:.0%})")
        print(f"stability observer: {so['best_params']}")
    elif args.command == "conditions":
        common.update(
            damping_grid=tuple(args.damping or RULE_DAMPING_GRID), mass_grid=tuple(args.mass or RULE_MASS_GRID)
        )
        known = json.loads(Path(args.reuse).read_text())["episodes"] if args.reuse else ()
        fallback = json.loads(Path(args.search).read_text())["best"]
        data = conditions(
            per_family=args.episodes_per_family or RULE_EPISODES_PER_FAMILY,
            duration_s=args.duration or 12.0,
            fallback=(fallback["damping_multiplier"], fallback["mass_multiplier"]),
            known=known,
            **common,
        )
        out = write_json(args.out or CONDITIONS_FILE, data)
        for e in data["rule"]:
            print(
                f"delay {e['delay_ticks']}: D × {e['damping_multiplier']:g}, M × {e['mass_multiplier']:g} "
                f"({e['episodes']} episodes{', fallback' if e['fallback'] else ''})"
            )
    else:
        data = oracle(per_family=args.episodes_per_family or 3, duration_s=args.duration or 12.0, **common)
        out = write_json(args.out or ORACLE_FILE, data)
    data["wall_time_s"] = time.perf_counter() - start
    write_json(out, data)
    print(f"wrote {out} in {data['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
