"""``python -m training.search``: the best constant admittance for TableCarry, its per-episode oracle, and the
variable-admittance gain, searched on Ray::

    python -m training.search tune   [--out vkc_gym/data/table_carry_search.json] [--address ADDR] [--workers 2]
                                     [--episodes-per-family 2] [--duration 12]
    python -m training.search va     [--search vkc_gym/data/table_carry_search.json] [--gains 0.1 0.25 0.5]
    python -m training.search oracle [--out vkc_gym/data/table_carry_oracle.json] [--address ADDR] [--workers 2]
                                     [--episodes-per-family 3] [--duration 12] [--damping 0.4 0.16 0.064]

**What is searched.** A grid over the two weight groups that move the interaction force (issue 13: the four QP
weight groups barely do, so they stay at 1): the admittance damping ``D`` and the virtual mass ``M``, as
multipliers on the reference values ``D_ref`` = (40 N·s/m ×3, 10 N·m·s/rad ×3) (the controller's default) and
``M_ref`` = (20 kg ×3, 5 kg·m² ×3) (TableCarry's former default), :data:`DAMPING_GRID` × :data:`MASS_GRID`.
Every grid point runs the same episodes: ``episodes-per-family`` seeds from
:data:`vkc_gym.baselines.TUNING_SEED_BASE` per path family, in TableCarry's randomised default conditions, for
``duration`` simulated seconds. The score is the objective ``J`` of :mod:`vkc_gym.baselines` (mean force
+ 2 × oscillation + 100 N × termination), averaged over the episodes; the best constant is the grid point with the
lowest mean ``J``. ``tune`` then tunes the variable-admittance gain α (:data:`VA_GAINS`) around that constant on
the same tuning episodes (``va`` repeats only that step, on the best constant of an existing search file).

``oracle`` runs the same grid on the *held-out* episodes of ``vkc-eval table-carry`` (seeds from
:data:`vkc_gym.baselines.HELD_OUT_SEED`): per episode, the oracle is the grid point that scores best on that very
episode, an upper bound on what choosing constant weights per condition could gain (the headroom). Nothing is
tuned on it; the evaluation only reads its file. The shipped oracle ran the grid without its lowest damping row
(``--damping 0.4 0.16 0.064``: D × 0.0256 was never the best on average and fails one episode in ten), at the
evaluation's 12 s: a smaller grid can only make the measured headroom smaller (conservative).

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
DATA_DIR = Path(__file__).resolve().parent.parent / "vkc_gym" / "data"
SEARCH_FILE = DATA_DIR / "table_carry_search.json"
ORACLE_FILE = DATA_DIR / "table_carry_oracle.json"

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


def run_point(damping: float, mass: float, family: str, seed: int, duration_s: float, va_gain: float | None = None):
    """One episode at a grid point (``va_gain``: the variable admittance around it instead of the constant)."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401
    from vkc_gym.baselines import ConstantWeights, VariableAdmittance, VariableAdmittanceParams, run_episode

    key = (damping, mass)
    if key not in _ENVS:
        _ENVS[key] = gym.make(ENV_ID, max_episode_steps=10**9, **env_kwargs(damping, mass))
    env = _ENVS[key]
    if va_gain is None:
        policy = ConstantWeights(np.zeros(env.action_space.shape))
    else:
        policy = VariableAdmittance(env, VariableAdmittanceParams(gain=va_gain))
    out = run_episode(env, policy, seed, duration_s, {"family": family})
    out.update(family=family, seed=int(seed), damping_multiplier=damping, mass_multiplier=mass, va_gain=va_gain)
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


def _ray_map(calls: Sequence[tuple], address: str | None, workers: int, label: str) -> list[dict]:
    """Run ``run_point(*args)`` for every ``args`` as Ray tasks; one line per finished task."""
    require_extra("search", "the search (Ray tasks)")
    import ray

    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            # the driver's PYTHONPATH reaches the local workers (a worktree's packages over the installed ones)
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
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
) -> dict:
    """The grid search on the tuning seeds, then the variable-admittance gain at the best point (module docstring)."""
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
    return {
        "kind": "table-carry constant-weight search",
        "seeds": "tuning",
        "first_seed": TUNING_SEED_BASE,
        "episodes_per_family": per_family,
        "families": list(families),
        "duration_s": float(duration_s),
        "reference_damping": list(REFERENCE_DAMPING),
        "reference_mass": list(REFERENCE_MASS),
        "damping_grid": [float(x) for x in damping_grid],
        "mass_grid": [float(x) for x in mass_grid],
        "grid": table,
        "best": {
            "damping_multiplier": d,
            "mass_multiplier": m,
            "admittance_damping": [x * d for x in REFERENCE_DAMPING],
            "admittance_mass": [x * m for x in REFERENCE_MASS],
            "objective_mean": best["objective_mean"],
        },
        "variable_admittance": va,
        "episodes": [_strip(r) for r in rows + va_rows],
    }


def tune_variable_admittance(d, m, eps, duration_s, address, workers, va_gains=VA_GAINS):
    """The variable-admittance gain α around the constant (D × d, M × m) on the episodes ``eps``."""
    va_rows = _ray_map([(d, m, f, s, duration_s, g) for g in va_gains for f, s in eps], address, workers, "va")
    va_table = [{"gain": g, **_summary([r for r in va_rows if r["va_gain"] == g])} for g in va_gains]
    va_best = min(va_table, key=lambda r: r["objective_mean"])
    return {"gains": va_table, "best_gain": va_best["gain"]}, va_rows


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
        "seeds": "held-out",
        "first_seed": int(first_seed),
        "episodes_per_family": per_family,
        "families": list(families),
        "duration_s": float(duration_s),
        "damping_grid": [float(x) for x in damping_grid],
        "mass_grid": [float(x) for x in mass_grid],
        "per_episode": per_episode,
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
        raise argparse.ArgumentTypeError(f"{text!r} must be positive")
    return v


def _positive_float(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be positive")
    return v


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.search", description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=("tune", "va", "oracle"))
    p.add_argument("--search", type=Path, default=SEARCH_FILE, help="va: the search file to update")
    p.add_argument("--gains", type=_positive_float, nargs="+", default=list(VA_GAINS), help="va / tune: gains α")
    p.add_argument("--out", type=Path, default=None, help="output JSON (default: the shipped file it replaces)")
    p.add_argument("--address", default=None, help="a running Ray cluster (default: a local Ray)")
    p.add_argument("--workers", type=_positive_int, default=2, help="local Ray CPUs (default 2)")
    p.add_argument(
        "--episodes-per-family", type=_positive_int, default=None, help="seeds per family (tune 2, oracle 3)"
    )
    p.add_argument("--duration", type=_positive_float, default=None, help="simulated s (tune 12, oracle 12)")
    p.add_argument("--damping", type=_positive_float, nargs="+", default=list(DAMPING_GRID))
    p.add_argument("--mass", type=_positive_float, nargs="+", default=list(MASS_GRID))
    p.add_argument("--families", nargs="+", default=list(PATH_FAMILIES), choices=PATH_FAMILIES)
    args = p.parse_args(argv)
    try:
        require_extra("search", "the search (Ray tasks)")
    except MissingExtraError as err:
        print(f"python -m training.search: error: {err}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    common = dict(
        address=args.address,
        workers=args.workers,
        damping_grid=tuple(args.damping),
        mass_grid=tuple(args.mass),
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
    else:
        data = oracle(per_family=args.episodes_per_family or 3, duration_s=args.duration or 12.0, **common)
        out = write_json(args.out or ORACLE_FILE, data)
    data["wall_time_s"] = time.perf_counter() - start
    write_json(out, data)
    print(f"wrote {out} in {data['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
