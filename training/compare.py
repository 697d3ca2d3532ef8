"""``python -m training.search compare``: learning formulations side by side on validation seeds (issue 23, item 1).

    python -m training.search compare [--runs-root runs/compare] [--timesteps 51200] [--seed 1] [--episodes 40]
                                      [--candidates mlp lstm history bandit ramp] [--workers 2] [--address ADDR]
                                      [--out results/compare/formulations.json]

Every candidate (:data:`CANDIDATES`) is a ``vkc-train`` run on ``vkc_gym/TableCarryJ-v0`` (the J-aligned reward,
target mode) with the same seed and the same budget of simulated agent steps, in ``<runs-root>/<name>``; a folder
whose run has reached its target is reused, one that stopped short is resumed, a missing one is trained (as Ray
tasks, ``--workers`` at a time). Then, in ``--workers`` local processes, each candidate's final policy (the ``last``
snapshot: no selection on the seeds it is scored on) and the best constant (the zero residual: ``TableCarryJ-v0``'s
defaults are the best constant of the search) run the same :data:`COMPARE_SEED_BASE` + i episodes of ``duration`` s,
and the JSON holds, per candidate: validation J (mean), J − best_constant with its paired 95 % bootstrap interval
(:func:`evaluation.metrics.paired_difference`), the success rate with its Wilson interval, the training wall time
and rate, and the learning curve (the run's held-out evaluations: mean J on ``validation_seeds(5)`` against the
simulated agent steps). :func:`plot_curves` draws the curves beside it (``.png``).

**Seeds.** The comparison's episodes are validation seeds, ``COMPARE_SEED_BASE + i`` in
``[VALIDATION_SEED_BASE, TUNING_SEED_BASE)``: disjoint from every training episode (≥ 1 000 000, the tuning block
excluded), from the tuning seeds (``vkc_gym.baselines.TUNING_SEED_BASE`` + i) and from the held-out benchmark
(``vkc_gym.baselines.HELD_OUT_SEED`` + i, below 500 000), and from the 5 curve seeds (``validation_seeds(5)``).

**The budget** is counted in simulated agent steps (50 ms each) for every candidate. The per-episode decision
(``bandit``) takes one agent decision per episode: its ``--timesteps`` are episodes, ``budget / max_episode_steps``
rounded up to whole rollouts of 16, and its curve's steps are decisions × ``max_episode_steps`` (its episodes run
to the time limit unless they fail, so this is the simulated steps up to the failures' shortfall).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

ENV_ID = "vkc_gym/TableCarryJ-v0"
#: the comparison's first validation seed (``training.envs.VALIDATION_SEED_BASE`` + 1000: clear of the curve seeds)
COMPARE_SEED_BASE = 501_000
DEFAULT_EPISODES = 40
DEFAULT_DURATION_S = 12.0
DEFAULT_TIMESTEPS = 51_200
DEFAULT_OUT = Path("results") / "compare" / "formulations.json"
#: the training episodes' length [agent steps] (ppo.yml's TableCarryJ-v0 block: 15 s)
TRAIN_EPISODE_STEPS = 300
#: the per-episode decision's rollout [decisions]
BANDIT_ROLLOUT = 16


@dataclass(frozen=True)
class Candidate:
    """One learning formulation: a ``vkc-train`` algorithm and its overrides of the TableCarryJ-v0 recipe."""

    name: str
    label: str
    algo: str
    hp: tuple[str, ...] = ()
    #: one agent decision per episode (:class:`vkc_gym.wrappers.SensingDecision`): timesteps are episodes
    per_episode: bool = False

    def timesteps(self, budget: int) -> int:
        """The ``--timesteps`` that spend ``budget`` simulated agent steps."""
        if not self.per_episode:
            return budget
        decisions = -(-budget // TRAIN_EPISODE_STEPS)
        return -(-decisions // BANDIT_ROLLOUT) * BANDIT_ROLLOUT

    def steps_per_timestep(self) -> int:
        """Simulated agent steps per ``num_timesteps`` unit (the curve's x axis)."""
        return TRAIN_EPISODE_STEPS if self.per_episode else 1

    def train_argv(self, budget: int, seed: int, run_dir: Path) -> list[str]:
        argv = ["--algo", self.algo, "--env", ENV_ID, "--seed", str(seed), "--timesteps", str(self.timesteps(budget))]
        for h in self.hp:
            argv += ["--hp", h]
        return [*argv, "--run-dir", str(run_dir), "--no-progress-bar"]


#: The formulations of issue 23, item 1 (docs/residual.md, "Learning formulations side by side").
CANDIDATES: dict[str, Candidate] = {
    c.name: c
    for c in (
        Candidate("mlp", "(a) MLP PPO (reference)", "ppo"),
        Candidate("lstm", "(b) RecurrentPPO (LSTM 64)", "ppo_lstm"),
        Candidate(
            "history",
            "(c) observation history k = 8",
            "ppo",
            ("env_wrapper=[{vkc_gym.wrappers.ObservationHistory: {k: 8}}]",),
        ),
        Candidate(
            "bandit",
            "(d) per-episode (D, M) after 1.5 s sensing",
            "ppo",
            (
                "env_wrapper=[{vkc_gym.wrappers.SensingDecision: {sensing_s: 1.5}}]",
                f"n_steps={BANDIT_ROLLOUT}",
                f"batch_size={BANDIT_ROLLOUT}",
                "learning_rate=1e-3",
                "n_epochs=20",
                "eval_freq=32",
                "checkpoint_freq=32",
            ),
            per_episode=True,
        ),
        Candidate("ramp", "(e) within-step ramp of D and M", "ppo", ("env_wrapper=[vkc_gym.wrappers.ResidualRamp]",)),
    )
}


def compare_seeds(n: int) -> list[int]:
    """The comparison's validation seeds (module docstring)."""
    return [COMPARE_SEED_BASE + i for i in range(n)]


def _run_state(run_dir: Path, target: int) -> str:
    """``"done"`` (the last snapshot reached ``target``), ``"partial"`` (a run folder short of it) or ``"new"``."""
    from training.run_dir import RunDir

    if not run_dir.exists():
        return "new"
    last = RunDir.open(run_dir).snapshot("last", verify=False)
    if last is not None and last.num_timesteps >= target:
        return "done"
    return "partial"


def train_candidates(
    names: Sequence[str], budget: int, seed: int, runs_root: Path, address: str | None, workers: int
) -> dict[str, str]:
    """Train (or resume) every candidate whose run folder has not reached its target, as Ray tasks."""
    from training.__main__ import build_parser, resolve_new
    from training.errors import TrainingError
    from training.search import _ray, _train_one

    argvs = {}
    states = {}
    for name in names:
        c = CANDIDATES[name]
        run_dir = Path(runs_root) / name
        argv = c.train_argv(budget, seed, run_dir)
        try:
            parsed = build_parser().parse_args(argv)
        except SystemExit:
            raise TrainingError(f"vkc-train refused the arguments of candidate {name!r}: {' '.join(argv)}") from None
        config = resolve_new(parsed)  # refuses bad overrides before anything starts
        states[name] = _run_state(run_dir, config.total_timesteps)
        if states[name] != "new":
            from training.run_dir import RunDir

            conflicts = RunDir.open(run_dir).read_config().differences(config)
            if conflicts:
                raise TrainingError(
                    f"run folder {str(run_dir)!r} holds another configuration than candidate {name!r}: "
                    f"{'; '.join(conflicts)} (use another --runs-root)"
                )
        if states[name] == "partial":
            argv = ["--resume", "--run-dir", str(run_dir), "--timesteps", str(c.timesteps(budget)), "--no-progress-bar"]
        if states[name] != "done":
            argvs[name] = argv
    if argvs:
        ray = _ray(address, workers)
        task = ray.remote(num_cpus=1)(_train_one)
        refs = {task.remote(argv): name for name, argv in argvs.items()}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            name = refs[done[0]]
            code = int(ray.get(done[0]))
            print(f"compare: trained {name}: exit {code}", flush=True)
            if code != 0:
                raise TrainingError(f"training candidate {name!r} failed (exit {code}); see its run folder")
    return states


class _PolicyPredictor:
    """``predict(obs)`` of a loaded policy (deterministic), carrying a recurrent policy's state through an episode."""

    def __init__(self, policy):
        self.policy = policy
        self.reset()

    def reset(self) -> None:
        self._state, self._start = None, True

    def __call__(self, obs):
        action, self._state = self.policy.predict(obs, state=self._state, episode_start=np.array([self._start]))
        self._start = False
        return action


def _zero_predictor(env):
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    return lambda obs: zero


def score_controller(run_dir: str | None, seeds: Sequence[int], duration_s: float) -> list[dict]:
    """Per-episode rows (``training.callbacks.score_episodes``) of the ``last`` policy of ``run_dir`` on its own
    env (wrappers included), or of the best constant (the zero residual on ``TableCarryJ-v0``) when ``None``."""
    import dataclasses
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    from training.callbacks import score_episodes
    from training.config import TrainConfig
    from training.envs import make_env
    from training.load import load_policy

    torch.set_num_threads(1)
    steps = round(duration_s / 0.05)
    if run_dir is None:
        config = TrainConfig(algo="ppo", env_id=ENV_ID, max_episode_steps=steps)
        env = make_env(config)
        predict = _zero_predictor(env)
    else:
        policy = load_policy(run_dir, "last")
        config = dataclasses.replace(policy.config, max_episode_steps=steps)
        env = make_env(config)
        predict = _PolicyPredictor(policy)
    try:
        if abs(env.unwrapped.dt * steps - duration_s) > 1e-9:
            raise ValueError(f"duration {duration_s} s is not a whole number of {env.unwrapped.dt} s agent steps")
        return score_episodes(predict, env, seeds)
    finally:
        env.close()


def _scores_path(runs_root: Path, key: str, run_dir: str | None, seeds: Sequence[int], duration_s: float) -> Path:
    """``<runs-root>/scores/<key>-<snapshot step>-<first seed>x<n>-<duration>s.json``: one controller's episodes."""
    step = "const"
    if run_dir is not None:
        from training.run_dir import RunDir

        last = RunDir.open(run_dir).snapshot("last", verify=False)
        step = "none" if last is None else str(last.num_timesteps)
    return Path(runs_root) / "scores" / f"{key}-{step}-{seeds[0]}x{len(seeds)}-{duration_s:g}s.json"


def _read_scores(runs_root, key, run_dir, seeds, duration_s) -> list[dict] | None:
    path = _scores_path(runs_root, key, run_dir, seeds, duration_s)
    if not path.is_file():
        return None
    rows = json.loads(path.read_text())
    return rows if [r["seed"] for r in rows] == list(seeds) else None


def _write_scores(runs_root, key, run_dir, seeds, duration_s, rows) -> None:
    from training.search import write_json

    write_json(_scores_path(runs_root, key, run_dir, seeds, duration_s), rows)  # type: ignore[arg-type]


def _curve(run_dir: Path, c: Candidate) -> list[dict]:
    from training.run_dir import RunDir

    rows = RunDir.open(run_dir).read_evaluations()
    return [
        {
            "num_timesteps": int(r["num_timesteps"]),
            "agent_steps": int(r["num_timesteps"]) * c.steps_per_timestep(),
            "mean_objective": float(r["mean_objective"]),
        }
        for r in rows
        if "mean_objective" in r
    ]


def summarise(name: str, rows: list[dict], baseline: list[dict]) -> dict:
    """The candidate's validation J, J − best_constant [paired bootstrap 95 %] and success [Wilson 95 %]."""
    from evaluation.metrics import paired_difference, wilson_interval

    if [r["seed"] for r in rows] != [r["seed"] for r in baseline]:
        raise ValueError(f"candidate {name!r} ran other episodes than the best constant")
    j = [r["objective"] for r in rows]
    diff = paired_difference(j, [r["objective"] for r in baseline])
    ok = sum(not r["terminated"] for r in rows)
    return {
        "objective_mean": float(np.mean(j)),
        "diff_vs_best_constant": {"mean": diff["mean_diff"], "ci95": [diff["ci_low"], diff["ci_high"]]},
        "success_rate": ok / len(rows),
        "success_ci95": list(wilson_interval(ok, len(rows))),
        "failures": [f"seed {r['seed']}: {r['termination_reason']}" for r in rows if r["terminated"]],
        "episodes": len(rows),
        "per_episode_objective": j,
    }


def compare(
    names: Sequence[str],
    budget: int = DEFAULT_TIMESTEPS,
    seed: int = 1,
    episodes: int = DEFAULT_EPISODES,
    duration_s: float = DEFAULT_DURATION_S,
    runs_root: Path = Path("runs") / "compare",
    address: str | None = None,
    workers: int = 2,
) -> dict:
    """Train what is missing, score every candidate and the best constant on the comparison seeds (module doc)."""
    from training.run_dir import RunDir

    states = train_candidates(names, budget, seed, runs_root, address, workers)
    seeds = compare_seeds(episodes)
    jobs = {"best_constant": None, **{n: str(Path(runs_root) / n) for n in names}}
    scored: dict[str, list[dict]] = {}
    for key, run_dir in jobs.items():  # scores of the same episodes of the same snapshot are reused
        cached = _read_scores(runs_root, key, run_dir, seeds, duration_s)
        if cached is not None:
            scored[key] = cached
    todo = [key for key in jobs if key not in scored]
    start = time.perf_counter()
    # local processes, not Ray tasks: Ray's workers ran at niceness 19 here (measured), starved on a loaded machine
    with ProcessPoolExecutor(max_workers=max(1, min(workers, len(todo) or 1)), mp_context=get_context("spawn")) as pool:
        futures = {pool.submit(score_controller, jobs[key], seeds, duration_s): key for key in todo}
        for future in as_completed(futures):
            key = futures[future]
            scored[key] = future.result()
            _write_scores(runs_root, key, jobs[key], seeds, duration_s, scored[key])
            j = np.mean([r["objective"] for r in scored[key]])
            print(f"compare: scored {key} on {len(seeds)} episodes: J {j:.2f}  [{time.perf_counter() - start:.0f} s]")
    baseline = scored["best_constant"]
    out = {
        "env_id": ENV_ID,
        "budget_agent_steps": budget,
        "training_seed": seed,
        "first_seed": COMPARE_SEED_BASE,
        "episodes": episodes,
        "duration_s": duration_s,
        "snapshot": "last",
        "best_constant": {
            "objective_mean": float(np.mean([r["objective"] for r in baseline])),
            "success_rate": sum(not r["terminated"] for r in baseline) / len(baseline),
            "per_episode_objective": [r["objective"] for r in baseline],
        },
        "candidates": {},
    }
    for name in names:
        c = CANDIDATES[name]
        run_dir = Path(runs_root) / name
        run = RunDir.open(run_dir)
        config = run.read_config()
        wall = float(run.read_info().get("wall_time_s", float("nan")))
        simulated = config.total_timesteps * c.steps_per_timestep()
        out["candidates"][name] = {
            "label": c.label,
            "algo": c.algo,
            "hp": list(c.hp),
            "run_dir": str(run_dir),
            "run_state_before": states[name],
            "timesteps": config.total_timesteps,
            "agent_steps": simulated,
            "train_wall_time_s": wall,
            "agent_steps_per_s": simulated / wall if wall > 0 else float("nan"),
            "curve": _curve(run_dir, c),
            **summarise(name, scored[name], baseline),
        }
    return out


def plot_curves(data: dict, path: Path) -> Path:
    """Validation J (5 curve seeds) against simulated agent steps, one line per candidate, the step-0 J dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=110)
    zero = None
    for c in data["candidates"].values():
        pts = c["curve"]
        if not pts:
            continue
        ax.plot([p["agent_steps"] for p in pts], [p["mean_objective"] for p in pts], marker="o", ms=3, label=c["label"])
        zero = pts[0]["mean_objective"] if pts[0]["agent_steps"] == 0 else zero
    if zero is not None:
        ax.axhline(zero, color="k", ls="--", lw=0.8, label="step 0 = best constant")
    ax.set_xlabel("simulated agent steps (50 ms)")
    ax.set_ylabel("validation J [N] (5 seeds, lower is better)")
    ax.set_title(f"TableCarryJ-v0, seed {data['training_seed']}, {data['budget_agent_steps']} steps each")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def format_table(data: dict) -> str:
    """The comparison as Markdown: J, J − best_constant [CI], success [CI], wall time, rate."""
    b = data["best_constant"]
    lines = [
        "| formulation | validation J [N] | J − best_constant [N] (95 % CI) | success | training wall [s] | steps/s |",
        "|---|---|---|---|---|---|",
        f"| best constant | {b['objective_mean']:.2f} | — | {b['success_rate']:.0%} | — | — |",
    ]
    for c in data["candidates"].values():
        d = c["diff_vs_best_constant"]
        lo, hi = c["success_ci95"]
        diff = f"{d['mean']:+.2f} [{d['ci95'][0]:+.2f}, {d['ci95'][1]:+.2f}]"
        lines.append(
            f"| {c['label']} | {c['objective_mean']:.2f} | {diff} | {c['success_rate']:.0%} [{lo:.0%}, {hi:.0%}] | "
            f"{c['train_wall_time_s']:.0f} | {c['agent_steps_per_s']:.0f} |"
        )
    return "\n".join(lines)


def winners(data: dict) -> list[str]:
    """The candidates that beat the best constant on validation: the upper bound of J − best_constant's CI < 0."""
    return [n for n, c in data["candidates"].items() if c["diff_vs_best_constant"]["ci95"][1] < 0]


def main(argv: Sequence[str]) -> int:
    """``python -m training.search compare ...`` (module docstring). Exit 0 done, 2 refused input."""
    from training.errors import MissingExtraError, TrainingError, require_extra
    from training.search import _positive_float, _positive_int, write_json

    p = argparse.ArgumentParser(prog="python -m training.search compare", description=__doc__.split("\n\n")[0])
    p.add_argument("--candidates", nargs="+", default=list(CANDIDATES), choices=list(CANDIDATES))
    p.add_argument("--runs-root", type=Path, default=Path("runs") / "compare", help="run folders: ROOT/<name>")
    p.add_argument("--timesteps", type=_positive_int, default=DEFAULT_TIMESTEPS, help="simulated agent steps each")
    p.add_argument("--seed", type=int, default=1, help="the training seed of every candidate")
    p.add_argument("--episodes", type=_positive_int, default=DEFAULT_EPISODES, help="validation episodes")
    p.add_argument("--duration", type=_positive_float, default=DEFAULT_DURATION_S, help="episode length [s]")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the JSON (the curves: the same name, .png)")
    p.add_argument("--address", default=None, help="a running Ray cluster (default: a local Ray)")
    p.add_argument("--workers", type=_positive_int, default=2, help="local Ray CPUs (default 2)")
    args = p.parse_args(list(argv))
    if len(set(args.candidates)) != len(args.candidates):
        p.error(f"--candidates names one twice: {args.candidates}")
    try:
        require_extra("search", "the comparison (Ray tasks)")
    except MissingExtraError as err:
        print(f"python -m training.search compare: error: {err}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        data = compare(
            args.candidates, args.timesteps, args.seed, args.episodes, args.duration, args.runs_root, args.address,
            args.workers,
        )  # fmt: skip
    except TrainingError as err:
        print(f"python -m training.search compare: error: {err}", file=sys.stderr)
        return 2
    data["wall_time_s"] = time.perf_counter() - start
    data["winners"] = winners(data)
    out = write_json(args.out, data)
    png = plot_curves(data, out.with_suffix(".png"))
    print(format_table(data))
    print(f"winners (CI upper bound < 0): {', '.join(data['winners']) or 'none'}")
    print(f"wrote {out} and {png} in {data['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
