"""Sec. 6.4 as a benchmark: carry the table with a person who walks a path, on every path family × several seeds.

Each episode runs ``vkc_gym/TableCarry-v0`` for a fixed time with the person's path family chosen by the reset
option and the path (and walking speed) drawn from the seed. An episode succeeds when it runs the full duration
without terminating (grasp broken, table tipped, force over the safety limit, unstable simulation).

Per episode: mean and max interaction force [N], max table tilt [rad], max grasp drift [m], mean dual-arm
manipulability. With ``--policy RUN_DIR`` the trained residual runs on the same seeds and every metric's
difference (policy − analytic) is reported with a bootstrap and a t confidence interval over the paired episodes.

Outputs in ``<out>/table-carry/``: ``metrics.json``, ``episodes/<controller>_<family>_s<seed>.npz``,
``table_carry_summary.png`` (per-family bars) and ``table_carry_force.png`` (force over time, one seed per family).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from evaluation import metrics as M
from evaluation.experiments import common
from evaluation.experiments.common import RunSpec, Trace, failures, header, run_many
from evaluation.io import EvaluationError, atomic_write_npz, write_metrics

EXPERIMENT = "table-carry"
ENV_ID = "vkc_gym/TableCarry-v0"
#: The person's path families (the environment's reset option ``family``).
FAMILIES = ("straight", "turn", "s_curve", "sidestep", "stop_and_go")
#: Default episodes per family, simulated time per episode [s], and the first benchmark seed. Training never sees
#: these: its episodes use seeds ≥ 1 000 000 and its held-out validation 500 000 + i (``training.envs``).
DEFAULT_EPISODES = 3
DEFAULT_DURATION_S = 20.0
HELD_OUT_SEED = 10_000
#: The ``info`` entries saved per episode: the four scored ones, then the person's hands and the base velocity.
SIGNALS = (
    "interaction_force",
    "table_tilt_rad",
    "grasp_drift_m",
    "dual_arm_manipulability",
    "p_person",
    "base_velocity",
)
#: Per-episode metrics compared between controllers: (key, lower is better).
EPISODE_METRICS = (
    ("interaction_force_mean_n", True),
    ("interaction_force_max_n", True),
    ("table_tilt_max_rad", True),
    ("grasp_drift_max_m", True),
    ("dual_arm_mean", False),
    ("success", False),
)


def episode_file(controller: str, family: str, seed: int) -> str:
    return f"episodes/{controller}_{family}_s{seed}.npz"


def seeds_for(first_seed: int, episodes: int) -> list[int]:
    return [int(first_seed) + i for i in range(episodes)]


def specs(
    duration_s: float,
    seeds,
    families=FAMILIES,
    policy_dir: str | None = None,
    speed: float | None = None,
    env_kwargs: dict | None = None,
) -> list[RunSpec]:
    out = []
    for family in families:
        for s in seeds:
            options = {"family": family}
            if speed is not None:
                options["speed"] = float(speed)
            out.append(
                RunSpec(
                    ENV_ID,
                    duration_s,
                    seed=s,
                    reset_options=options,
                    make_kwargs=dict(env_kwargs or {}),
                    policy_dir=str(policy_dir) if policy_dir else None,
                    label=f"{'policy' if policy_dir else 'analytic'} {family} s{s}",
                )
            )
    return out


def timeseries(trace: Trace) -> dict[str, np.ndarray]:
    return {"t": trace.t, **{k: trace.get(k) for k in SIGNALS}}


def score(series: dict[str, np.ndarray], success: bool) -> dict:
    f = np.nan_to_num(series["interaction_force"], nan=0.0)
    return {
        "success": bool(success),
        "duration_s": float(series["t"][-1] - series["t"][0]),
        "interaction_force_mean_n": float(np.mean(f)),
        "interaction_force_max_n": float(np.max(f)),
        "table_tilt_max_rad": float(np.nanmax(series["table_tilt_rad"])),
        "grasp_drift_max_m": float(np.nanmax(series["grasp_drift_m"])),
        "dual_arm_mean": float(np.nanmean(series["dual_arm_manipulability"])),
    }


def summarize(episodes: list[dict], controller: str) -> dict:
    """Mean and std over episodes of each metric, overall and per family, and the success rate."""
    eps = [e for e in episodes if e["controller"] == controller]

    def stats(rows):
        out = {"episodes": len(rows), "success_rate": float(np.mean([r["success"] for r in rows]))}
        for key, _ in EPISODE_METRICS:
            if key == "success":
                continue
            v = np.array([r[key] for r in rows], dtype=float)
            out[f"{key}_mean"] = float(v.mean())
            out[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
        return out

    families = sorted({e["family"] for e in eps}, key=lambda f: FAMILIES.index(f) if f in FAMILIES else 99)
    return {"all": stats(eps), "per_family": {f: stats([e for e in eps if e["family"] == f]) for f in families}}


def compare(episodes: list[dict], seed: int = 0) -> dict:
    """Policy − analytic on each metric, paired by (family, seed), with bootstrap and t 95 % intervals."""
    key = lambda e: (e["family"], e["seed"])  # noqa: E731
    base = {key(e): e for e in episodes if e["controller"] == "analytic"}
    pol = {key(e): e for e in episodes if e["controller"] == "policy"}
    pairs = sorted(set(base) & set(pol))
    if not pairs:
        raise EvaluationError("no paired episodes between the policy and the analytic controller")
    out = {"pairs": len(pairs)}
    for name, lower_better in EPISODE_METRICS:
        a = np.array([float(pol[p][name]) for p in pairs])
        b = np.array([float(base[p][name]) for p in pairs])
        boot = M.paired_difference(a, b, method="bootstrap", seed=seed)
        tint = M.paired_difference(a, b, method="t")
        better = (boot["ci_high"] < 0) if lower_better else (boot["ci_low"] > 0)
        worse = (boot["ci_low"] > 0) if lower_better else (boot["ci_high"] < 0)
        out[name] = {
            "policy_mean": float(a.mean()),
            "analytic_mean": float(b.mean()),
            "mean_diff": boot["mean_diff"],
            "bootstrap_ci": [boot["ci_low"], boot["ci_high"]],
            "t_ci": [tint["ci_low"], tint["ci_high"]],
            "lower_is_better": lower_better,
            "verdict": "policy better" if better else ("policy worse" if worse else "no significant difference"),
        }
    return out


def run(
    out: Path,
    duration_s: float = DEFAULT_DURATION_S,
    seed: int = HELD_OUT_SEED,
    episodes: int = DEFAULT_EPISODES,
    families=FAMILIES,
    policy_dir: str | None = None,
    speed: float | None = None,
    jobs: int = 1,
    progress=True,
) -> dict:
    start = time.perf_counter()
    folder = Path(out) / EXPERIMENT
    seeds = seeds_for(seed, episodes)
    env_kwargs: dict = {}
    if policy_dir:
        # both controllers run the environment exactly as the policy was trained on it (timing, weight groups…)
        config = getattr(common.load_policy(policy_dir), "config", None)
        trained_on = getattr(config, "env_id", ENV_ID)
        if trained_on != ENV_ID:
            raise EvaluationError(f"the policy in {str(policy_dir)!r} was trained on {trained_on}, not {ENV_ID}")
        env_kwargs = dict(getattr(config, "env_kwargs", None) or {})
    all_specs = specs(duration_s, seeds, families, None, speed, env_kwargs)
    if policy_dir:
        all_specs += specs(duration_s, seeds, families, policy_dir, speed, env_kwargs)
    traces = run_many(all_specs, jobs=jobs, progress=progress, desc="table-carry")
    rows = []
    for trace in traces:
        controller = "policy" if trace.spec.policy_dir else "analytic"
        family, s = trace.spec.reset_options["family"], trace.spec.seed
        series = timeseries(trace)
        atomic_write_npz(folder / episode_file(controller, family, s), **series)
        entry = {"family": family, "seed": s, "controller": controller}
        entry.update(score(series, success=not trace.terminated and trace.steps > 0))
        # the path's speed is fixed per episode; the first sample is finite even when the simulation blew up
        entry["speed_mps"] = float(trace.get("path_speed")[0])
        entry["termination_reason"] = trace.termination_reason
        entry["controller_failures"] = failures(trace)
        entry["timeseries"] = episode_file(controller, family, s)
        rows.append(entry)
    metrics = header(EXPERIMENT, seed, time.perf_counter() - start)
    metrics.update(
        {
            "duration_s": float(duration_s),
            "families": list(families),
            "seeds": seeds,
            "speed_mps": speed,
            "env_kwargs": env_kwargs,
            "episodes": rows,
            "summary": {"analytic": summarize(rows, "analytic")},
        }
    )
    if policy_dir:
        metrics["policy_dir"] = str(policy_dir)
        metrics["summary"]["policy"] = summarize(rows, "policy")
        metrics["policy_vs_analytic"] = compare(rows, seed)
    write_metrics(out, EXPERIMENT, metrics)
    return metrics
