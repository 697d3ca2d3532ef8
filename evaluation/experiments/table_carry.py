"""Sec. 6.4 as a benchmark: carry the table with a person on every path family × held-out seeds, for every
non-learned baseline (and ``--policy`` runs), paired by seed, scored on one objective.

Controllers (``metrics["controllers"]``):

- ``analytic``: TableCarry's defaults, the zero action (retuned: the defaults are the search's best constant);
- ``best_constant``: the best constant multipliers of the search (``python -m training.search tune``, on tuning
  seeds only), read from ``--search`` (default: the shipped ``vkc_gym/data/table_carry_search.json``), as an action
  relative to the defaults. When that action is zero (the defaults are the best constant), its episodes *are* the
  analytic ones: they run once. For another robot than the PR2 (``--robot``) the search, run on the PR2, does not
  apply: that robot's own defaults are its best constant;
- ``variable_admittance``: the Lecours et al. (ICRA 2012) damping schedule around the best constant, its gain tuned
  by the same search (:class:`vkc_gym.baselines.VariableAdmittance`);
- ``stability_observer``: the Dimeas & Aspragathos (IEEE Trans. Haptics 2016) admittance that raises D and M
  while the instability index (the high-frequency content of the sensed force) is high, around the best constant,
  its gains tuned on the tuning seeds (``python -m training.search so``; :class:`vkc_gym.baselines.StabilityObserver`);
- ``previous_defaults``: the defaults before the retune (D = 40 N·s/m, M = 20 kg), which the issue measured;
- ``conditions_aware``: an upper reference, not a controller a robot could run: it knows each episode's drawn
  delay and holds the grid cell a lookup chose for that delay on the tuning seeds (``python -m training.search
  conditions``, read from ``--conditions``; :class:`vkc_gym.baselines.ConditionsAware`);
- with ``--policy RUN_DIR``: the trained residual, under the run folder's name.

Every episode: held-out seed :data:`vkc_gym.baselines.HELD_OUT_SEED` + i per path family, TableCarry's randomised
default conditions (drawn from the seed: never seen in tuning or training), ``--duration`` simulated seconds.
Scores (:func:`vkc_gym.baselines.episode_scores`): mean and max interaction force [N], ``oscillation`` (RMS of the
force above 2 Hz) [N], success, and the objective ``J`` = mean force + 2 × oscillation + 100 N × termination.

Every controller's ``success_rate`` comes with ``success_ci95``, the Wilson score interval
(:func:`evaluation.metrics.wilson_interval`: 50 of 50 gives [92.9 %, 100 %]).

``paired``: controller − ``best_constant`` per metric, paired by (family, seed), mean with a bootstrap 95 %
interval (``paired_vs_previous_defaults``: the same against the defaults before the retune;
``paired_vs_variable_admittance``, ``paired_vs_stability_observer`` and ``paired_vs_analytic``: the ``--policy``
row against those three); the verdict says
"better"/"worse" only when the interval excludes zero *and* the mean difference exceeds the metric's practical
threshold (:data:`PRACTICAL_THRESHOLDS`).

``headroom``: per episode, the oracle (the grid point of the same search that scores best on that very episode,
``python -m training.search oracle``, read from ``--oracle``) − ``best_constant``, on ``J``; mean with a bootstrap
95 % interval, and per condition (delay, arm stiffness, walking speed, family) with where the oracle's D and M lie.
The oracle file covers the first 3 seeds per family; on a longer evaluation the headroom pairs those episodes only.
``headroom_conditions_aware``: ``conditions_aware`` − ``best_constant`` on J over every held-out episode (the same
paired bootstrap as ``paired``), per delay too.

Outputs in ``<out>/table-carry/``: ``metrics.json``, ``episodes/<controller>_<family>_s<seed>.npz`` (written as each
finishes), ``table_carry_summary.png`` (per-family bars), ``table_carry_force.png`` (force over time, every
controller), ``table_carry_paths.png`` (top view of the person's and the base's paths), ``table_carry_search.png``
(the search's objective over D and M).
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path

import numpy as np

from evaluation import metrics as M
from evaluation.experiments import common
from evaluation.experiments.common import RunSpec, Trace, failures, header, run_many
from evaluation.io import EvaluationError, atomic_write_npz, write_metrics

EXPERIMENT = "table-carry"
ENV_ID = "vkc_gym/TableCarry-v0"
#: the ids a ``--policy`` may have been trained on: the same task (TableCarryJ-v0: the J-aligned reward and action
#: mode, vkc_gym's docstring); its episodes run on its own id, so its registered arguments hold
POLICY_ENV_IDS = (ENV_ID, "vkc_gym/TableCarryJ-v0")
FAMILIES = ("straight", "turn", "s_curve", "sidestep", "stop_and_go")
#: seeds per path family: 10 × 5 families = 50 held-out episodes per controller, enough to see a 4 % failure rate
#: (issue 23: 15 episodes hid it)
DEFAULT_EPISODES = 10
DEFAULT_DURATION_S = 12.0
HELD_OUT_SEED = 10_000
DATA_DIR = Path(__file__).resolve().parents[2] / "vkc_gym" / "data"
SEARCH_FILE = DATA_DIR / "table_carry_search.json"
ORACLE_FILE = DATA_DIR / "table_carry_oracle.json"
CONDITIONS_FILE = DATA_DIR / "table_carry_conditions.json"
#: The trained residual shipped in the repository (``python -m training.ship``; docs/residual.md):
#: ``vkc-eval table-carry --policy training/shipped/table_carry_residual``, and ``make eval`` runs it.
SHIPPED_POLICY = Path(__file__).resolve().parents[2] / "training" / "shipped" / "table_carry_residual"
#: The ``info`` entries saved per episode.
SIGNALS = (
    "interaction_force",
    "force_oscillation_n",
    "base_jerk",
    "table_tilt_rad",
    "grasp_drift_m",
    "dual_arm_manipulability",
    "p_person",
    "base_pose",
    "base_velocity",
    "weight_multipliers",
    "translation_error",
    "person_force_n",
)
#: Per-episode measures of what the base did and how far the person's arms stretched (:func:`base_scores`), summarised
#: per family for the analytic controller in ``metrics["base_motion"]``.
BASE_KEYS = (
    "base_yaw_range_rad",
    "base_yaw_rate_rms_rad_s",
    "base_lateral_speed_max_mps",
    "wheel_utilisation_max",
    "wheel_saturated_fraction",
    "person_stretch_mean_m",
    "person_stretch_max_m",
    "person_force_mean_n",
)
#: Per-episode metrics compared between controllers: (key, lower is better).
EPISODE_METRICS = (
    ("objective", True),
    ("interaction_force_mean_n", True),
    ("interaction_force_max_n", True),
    ("oscillation", True),
    ("table_tilt_max_rad", True),
    ("success", False),
)
#: The smallest difference that counts as "better"/"worse" (besides an interval excluding zero), per metric.
PRACTICAL_THRESHOLDS = {
    "objective": 1.0,  # N of J
    "interaction_force_mean_n": 1.0,  # N
    "interaction_force_max_n": 2.0,  # N
    "oscillation": 0.2,  # N RMS above 2 Hz
    "table_tilt_max_rad": 0.0035,  # 0.2°
    "success": 0.05,  # 5 % of episodes
}
BASELINES = ("analytic", "best_constant", "variable_admittance", "stability_observer", "previous_defaults")
#: upper references beside the baselines (not controllers a robot could run)
REFERENCES = ("conditions_aware",)


def episode_file(controller: str, family: str, seed: int) -> str:
    return f"episodes/{controller}_{family.replace(':', '-')}_s{seed}.npz"


def seeds_for(first_seed: int, episodes: int) -> list[int]:
    return [int(first_seed) + i for i in range(episodes)]


#: what a search file must hold for the rows of this benchmark (``python -m training.search``)
SEARCH_KEYS = ("best", "variable_admittance", "stability_observer")
#: the rule's cells are reached through the action's ranges, widened past the rule's farthest multiplier by this
#: factor, so that a multiplier at the edge is not clipped by rounding
RANGE_MARGIN = 1.001


def read_json(path: Path, what: str) -> dict:
    path = Path(path)
    if not path.is_file():
        raise EvaluationError(f"the {what} file {str(path)!r} does not exist (run `python -m training.search`)")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise EvaluationError(f"cannot read the {what} file {str(path)!r}: {exc}") from None


def policy_env_kwargs_for(saved: dict | None, robot: str, policy_dir="the policy") -> dict:
    """The env arguments of a policy's episodes: its saved ``env_kwargs`` with the run's ``robot`` (``"pr2"``: the
    envs' default, no argument), so its episodes pair with the baselines' on the same robot; saved arguments that
    name another robot are refused, naming both (saved arguments that name no robot take the run's)."""
    kwargs = dict(saved or {})
    saved_robot = kwargs.pop("robot", None)
    if saved_robot is not None and saved_robot != robot:
        raise EvaluationError(
            f"the policy in {str(policy_dir)!r} was made for robot {saved_robot!r}, but this run is on {robot!r}"
        )
    return kwargs if robot == "pr2" else {**kwargs, "robot": robot}


def controller_runs(search: dict, env_kwargs: dict, conditions: dict | None = None) -> dict[str, dict]:
    """Each baseline's ``make_kwargs`` and ``baseline`` policy (and ``same_as`` when it repeats another's runs);
    with ``conditions`` (the conditions-aware rule's file) the ``conditions_aware`` reference too."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401
    from vkc_gym.baselines import REFERENCE_DAMPING, REFERENCE_MASS
    from vkc_gym.residual import WEIGHT_GROUPS

    env = gym.make(ENV_ID, **env_kwargs).unwrapped
    try:
        best = search["best"]
        d_now = np.asarray(env.base_config.admittance_damping, dtype=float)
        m_now = np.asarray(env.admittance_mass, dtype=float)
        mult = {
            "admittance_damping": float(np.mean(np.asarray(best["admittance_damping"]) / d_now)),
            "admittance_mass": float(np.mean(np.asarray(best["admittance_mass"]) / m_now)),
        }
        groups = env.residual.groups
        mult = {g: v for g, v in mult.items() if g in groups or abs(v - 1.0) > 1e-9}
        if "robot" in env_kwargs:  # the search ran on the PR2: another robot's defaults stand for its best constant
            mult = {g: 1.0 for g in mult if g in groups}
        action = env.residual.action_for(mult)
        previous = dict(env_kwargs)
        previous["controller_config"] = env.base_config.replace(admittance_damping=tuple(REFERENCE_DAMPING))
        previous["admittance_mass"] = tuple(REFERENCE_MASS)
        aware = None
        if conditions is not None:
            rule = tuple(
                (int(e["delay_ticks"]), float(e["damping_multiplier"]), float(e["mass_multiplier"]))
                for e in conditions["rule"]
            )
            # the action's ranges widened (if needed) to reach every cell of the rule from the defaults
            d_ref = float(np.mean(np.asarray(REFERENCE_DAMPING) / d_now))
            m_ref = float(np.mean(np.asarray(REFERENCE_MASS) / m_now))
            reach = {
                "admittance_damping": max(
                    [WEIGHT_GROUPS["admittance_damping"].range]
                    + [max(d * d_ref, 1 / (d * d_ref)) * RANGE_MARGIN for _, d, _ in rule]
                ),
                "admittance_mass": max(
                    [WEIGHT_GROUPS["admittance_mass"].range]
                    + [max(m * m_ref, 1 / (m * m_ref)) * RANGE_MARGIN for _, _, m in rule]
                ),
            }
            aware = {
                "make_kwargs": {**env_kwargs, "weight_ranges": reach},
                "baseline": ("conditions_aware", rule),
                "rule": [list(r) for r in rule],
            }
    finally:
        env.close()
    zero = not np.any(np.abs(action) > 1e-12)
    gain = float(search["variable_admittance"]["best_gain"])
    so_params = dict(search["stability_observer"]["best_params"])
    out = {
        "analytic": {"make_kwargs": dict(env_kwargs), "baseline": None},
        "best_constant": {
            "make_kwargs": dict(env_kwargs),
            "baseline": None if zero else ("constant", tuple(float(a) for a in action)),
            "same_as": "analytic" if zero else None,
            "action": [float(a) for a in action],
        },
        "variable_admittance": {
            "make_kwargs": dict(env_kwargs),
            "baseline": ("variable_admittance", gain, None if zero else tuple(float(a) for a in action)),
            "gain": gain,
        },
        "stability_observer": {
            "make_kwargs": dict(env_kwargs),
            "baseline": (
                "stability_observer",
                tuple(sorted(so_params.items())),
                None if zero else tuple(float(a) for a in action),
            ),
            "params": so_params,
        },
        "previous_defaults": {"make_kwargs": previous, "baseline": None},
    }
    if aware is not None:
        out["conditions_aware"] = aware
    return out


def score(series: dict[str, np.ndarray], terminated: bool, reason: str) -> dict:
    from vkc_gym.baselines import episode_scores

    out = episode_scores(
        series["interaction_force"], series["force_oscillation_n"], series["base_jerk"], terminated, reason
    )
    out["table_tilt_max_rad"] = float(np.nanmax(series["table_tilt_rad"]))
    out["grasp_drift_max_m"] = float(np.nanmax(series["grasp_drift_m"]))
    out["dual_arm_mean"] = float(np.nanmean(series["dual_arm_manipulability"]))
    return out


def base_scores(series: dict[str, np.ndarray]) -> dict:
    """What the base did over the episode (:func:`common.base_motion`: turning, a differential drive's wheel use)
    and the person's side: the stretch of their arms (intended hands − handles, ``translation_error``) [m] and the
    force they feel [N]."""
    out = common.base_motion(series, float(series["t"][0]))
    stretch, force = series["translation_error"], series["person_force_n"]
    out["person_stretch_mean_m"] = float(np.nanmean(stretch))
    out["person_stretch_max_m"] = float(np.nanmax(stretch))
    out["person_force_mean_n"] = float(np.nanmean(force))
    return out


def base_summary(rows: list[dict], controller: str = "analytic") -> dict:
    """``metrics["base_motion"]``: per family (and ``all``), the mean of each :data:`BASE_KEYS` entry over the
    controller's episodes (the largest for ``*_max*`` keys)."""
    eps = [e for e in rows if e["controller"] == controller]
    out = {}
    for fam in ["all", *dict.fromkeys(e["family"] for e in eps)]:
        sel = [e for e in eps if fam == "all" or e["family"] == fam]
        out[fam] = {
            k: float((np.max if "_max" in k else np.mean)([e[k] for e in sel]))
            for k in BASE_KEYS
            if all(k in e for e in sel)
        }
    return out


def timeseries(trace: Trace) -> dict[str, np.ndarray]:
    return {"t": trace.t, **{k: trace.get(k) for k in SIGNALS}}


def _stats(rows: list[dict]) -> dict:
    out = {"episodes": len(rows), "success_rate": float(np.mean([r["success"] for r in rows]))}
    successes = sum(bool(r["success"]) for r in rows)
    out["failures"] = len(rows) - successes
    out["success_ci95"] = list(M.wilson_interval(successes, len(rows)))
    for key in (
        "objective",
        "interaction_force_mean_n",
        "interaction_force_max_n",
        "oscillation",
        "table_tilt_max_rad",
    ):
        v = np.array([r[key] for r in rows], dtype=float)
        out[key] = float(v.mean())
        out[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return out


def summarize(rows: list[dict], controller: str) -> dict:
    eps = [e for e in rows if e["controller"] == controller]
    fams = list(dict.fromkeys(e["family"] for e in eps))
    return {**_stats(eps), "per_family": {f: _stats([e for e in eps if e["family"] == f]) for f in fams}}


def build_controllers(rows: list[dict], names: list[str], runs: dict | None = None) -> dict:
    """``metrics["controllers"]``: per controller the contract's keys, J, and the per-family summary."""
    controllers = {}
    for name in names:
        summary = summarize(rows, name)
        controllers[name] = {
            **{k: summary[k] for k in ("interaction_force_mean_n", "interaction_force_max_n", "oscillation")},
            "objective": summary["objective"],
            "success_rate": summary["success_rate"],
            "success_ci95": summary["success_ci95"],
            "failures": summary["failures"],
            "episodes": summary["episodes"],
            "summary": summary,
            **{
                k: v
                for k, v in (runs or {}).get(name, {}).items()
                if k in ("same_as", "action", "gain", "params", "rule")
            },
        }
    return controllers


def verdict(mean: float, lo: float, hi: float, lower_better: bool, threshold: float) -> str:
    """ "better"/"worse" only when the interval excludes zero and ``|mean|`` exceeds the practical threshold."""
    if lo <= 0.0 <= hi:
        return "no significant difference"
    if abs(mean) <= threshold:
        return f"no practical difference (|Δ| ≤ {threshold:g})"
    good = (mean < 0) == lower_better
    return "better" if good else "worse"


def paired(rows: list[dict], controllers: list[str], seed: int = 0, against: str = "best_constant") -> list[dict]:
    """Controller − ``against`` (default: best_constant) per metric, paired by (family, seed)."""
    key = lambda e: (e["family"], e["seed"])  # noqa: E731
    base = {key(e): e for e in rows if e["controller"] == against}
    out = []
    for c in controllers:
        if c == against:
            continue
        mine = {key(e): e for e in rows if e["controller"] == c}
        pairs = sorted(set(base) & set(mine))
        if not pairs:
            raise EvaluationError(f"no paired episodes between {c} and {against}")
        for name, lower_better in EPISODE_METRICS:
            a = np.array([float(mine[p][name]) for p in pairs])
            b = np.array([float(base[p][name]) for p in pairs])
            boot = M.paired_difference(a, b, method="bootstrap", seed=seed)
            lo, hi = boot["ci_low"], boot["ci_high"]
            out.append(
                {
                    "controller": c,
                    "metric": name,
                    "mean": boot["mean_diff"],
                    "ci95": [lo, hi],
                    "n": len(pairs),
                    "controller_mean": float(a.mean()),
                    f"{against}_mean": float(b.mean()),
                    "lower_is_better": lower_better,
                    "practical_threshold": PRACTICAL_THRESHOLDS[name],
                    "verdict": verdict(boot["mean_diff"], lo, hi, lower_better, PRACTICAL_THRESHOLDS[name]),
                }
            )
    return out


def _bins(values, edges, fmt) -> list[tuple[str, np.ndarray]]:
    v = np.asarray(values, dtype=float)
    out = []
    for lo, hi in itertools.pairwise(edges):
        sel = (v >= lo) & (v < hi)
        out.append((fmt(lo, hi), sel))
    return out


def headroom(rows: list[dict], oracle: dict | None, duration_s: float, seed: int = 0) -> dict:
    """Oracle − best_constant on J per held-out episode (module docstring)."""
    if oracle is None:
        return {"mean": None, "ci95": None, "available": False, "reason": "no oracle file"}
    if abs(float(oracle["duration_s"]) - duration_s) > 1e-9:
        return {
            "mean": None,
            "ci95": None,
            "available": False,
            "reason": f"the oracle ran {oracle['duration_s']:g} s episodes, this evaluation {duration_s:g} s",
        }
    bc = {(e["family"], e["seed"]): e for e in rows if e["controller"] == "best_constant"}
    per = [(o, bc[(o["family"], o["seed"])]) for o in oracle["per_episode"] if (o["family"], o["seed"]) in bc]
    if not per:
        return {"mean": None, "ci95": None, "available": False, "reason": "the oracle has none of these episodes"}
    gap = np.array([o["objective"] - e["objective"] for o, e in per])
    boot = M.paired_difference(np.array([o["objective"] for o, _ in per]), np.array([e["objective"] for _, e in per]))
    conds = [e["conditions"] for _, e in per]

    def table(label, groups):
        out = []
        for name, sel in groups:
            if not np.any(sel):
                continue
            idx = np.flatnonzero(sel)
            out.append(
                {
                    label: name,
                    "episodes": len(idx),
                    "headroom_mean": float(gap[idx].mean()),
                    "oracle_damping_multiplier_median": float(
                        np.median([per[i][0]["damping_multiplier"] for i in idx])
                    ),
                    "oracle_mass_multiplier_median": float(np.median([per[i][0]["mass_multiplier"] for i in idx])),
                }
            )
        return out

    delays = np.array([c["delay_ticks"] for c in conds])
    stiff = np.array([c["arm_stiffness_n_per_m"] for c in conds])
    speed = np.array([e.get("path_speed", np.nan) for _, e in per])
    fams = np.array([o["family"] for o, _ in per])
    return {
        "available": True,
        "mean": boot["mean_diff"],
        "ci95": [boot["ci_low"], boot["ci_high"]],
        "episodes": len(per),
        "excludes_zero": bool(boot["ci_high"] < 0 or boot["ci_low"] > 0),
        "per_condition": {
            "delay": table("delay_ticks", [(str(k), delays == k) for k in range(4)]),
            "arm_impedance": table(
                "arm_stiffness_n_per_m",
                _bins(
                    stiff,
                    [0, 600, 1000, 1e9],
                    lambda lo, hi: f"< {hi:g}" if lo == 0 else (f"≥ {lo:g}" if hi > 1e8 else f"{lo:g}–{hi:g}"),
                ),
            ),
            "speed": table(
                "speed_mps",
                _bins(
                    speed,
                    [0, 0.5, 0.8, 10],
                    lambda lo, hi: f"< {hi:g}" if lo == 0 else (f"≥ {lo:g}" if hi > 5 else f"{lo:g}–{hi:g}"),
                ),
            ),
            "family": table("family", [(f, fams == f) for f in FAMILIES]),
        },
        "oracle_file_first_seed": oracle["first_seed"],
    }


def headroom_conditions_aware(rows: list[dict], seed: int = 0) -> dict:
    """``conditions_aware`` − ``best_constant`` on J over every held-out episode both ran (:func:`paired`'s
    bootstrap), and per drawn delay."""
    if not any(e["controller"] == "conditions_aware" for e in rows):
        return {"mean": None, "ci95": None, "available": False, "reason": "no conditions-aware rule file"}
    d = next(r for r in paired(rows, ["conditions_aware"], seed) if r["metric"] == "objective")
    key = lambda e: (e["family"], e["seed"])  # noqa: E731
    base = {key(e): e for e in rows if e["controller"] == "best_constant"}
    mine = [e for e in rows if e["controller"] == "conditions_aware" and key(e) in base]
    per_delay = []
    for delay in sorted({int(e["conditions"]["delay_ticks"]) for e in mine}):
        sel = [e for e in mine if int(e["conditions"]["delay_ticks"]) == delay]
        per_delay.append(
            {
                "delay_ticks": delay,
                "episodes": len(sel),
                "headroom_mean": float(np.mean([e["objective"] - base[key(e)]["objective"] for e in sel])),
            }
        )
    return {
        "available": True,
        "mean": d["mean"],
        "ci95": d["ci95"],
        "episodes": d["n"],
        "excludes_zero": bool(d["ci95"][1] < 0 or d["ci95"][0] > 0),
        "per_delay": per_delay,
    }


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
    search_file: Path = SEARCH_FILE,
    oracle_file: Path | None = ORACLE_FILE,
    paths=(),
    conditions_file: Path | None = CONDITIONS_FILE,
) -> dict:
    """``paths``: CSV files of recorded walks (``(t, x, y, yaw)``; e.g. the shipped ``vkc_gym/data/paths/*.csv``),
    each run on every seed as the family ``path:<file stem>``."""
    start = time.perf_counter()
    cases = [(f, {"family": f} | ({"speed": float(speed)} if speed is not None else {})) for f in families]
    for p in paths:
        p = Path(p)
        if not p.is_file():
            raise EvaluationError(f"person path file {str(p)!r} does not exist")
        cases.append((f"path:{p.stem}", {"path": str(p)}))
    folder = Path(out) / EXPERIMENT
    seeds = seeds_for(seed, episodes)
    search = read_json(search_file, "search")
    missing = [k for k in SEARCH_KEYS if not isinstance(search.get(k), dict)]
    if missing:  # e.g. a search file written before the stability observer was tuned
        raise EvaluationError(
            f"the search file {str(search_file)!r} has no {', '.join(missing)} (written by an older search): run"
            f" `python -m training.search so --search {search_file}` (stability_observer) or `python -m"
            " training.search tune` for a new file"
        )
    oracle = read_json(oracle_file, "oracle") if oracle_file is not None and Path(oracle_file).is_file() else None
    robot_kwargs = {} if common.robot() == "pr2" else {"robot": common.robot()}
    conditions = (
        read_json(conditions_file, "conditions-aware rule")
        if conditions_file is not None and Path(conditions_file).is_file()
        else None
    )
    if robot_kwargs:
        oracle = conditions = None  # the oracle and the rule were searched on the PR2
    policy_env_kwargs: dict = {}
    policy_name = None
    trained_on = ENV_ID
    if policy_dir:
        config = getattr(common.load_policy(policy_dir), "config", None)
        trained_on = getattr(config, "env_id", ENV_ID)
        if trained_on not in POLICY_ENV_IDS:
            raise EvaluationError(
                f"the policy in {str(policy_dir)!r} was trained on {trained_on}, not one of {', '.join(POLICY_ENV_IDS)}"
            )
        if getattr(config, "env_wrappers", None):  # the episodes run the bare env: a wrapped policy is refused
            names = ", ".join(next(iter(w)) for w in config.env_wrappers)
            raise EvaluationError(
                f"the policy in {str(policy_dir)!r} was trained inside env wrappers ({names}), which vkc-eval "
                "table-carry does not apply; score it with `python -m training.search compare`"
            )
        policy_env_kwargs = policy_env_kwargs_for(getattr(config, "env_kwargs", None), common.robot(), policy_dir)
        import gymnasium as gym

        import vkc_gym  # noqa: F401  (registers the ids)

        policy_weight_groups = policy_env_kwargs.get("weight_groups") or gym.spec(trained_on).kwargs.get(
            "weight_groups", ()
        )
        policy_name = Path(policy_dir).resolve().name
        if policy_name in (*BASELINES, *REFERENCES):
            policy_name = f"policy_{policy_name}"
    # the baselines act on the residual itself, not a rate (the registered env's action_rate_limit)
    runs = controller_runs(search, {**robot_kwargs, "action_rate_limit": None}, conditions)
    specs: list[tuple[str, RunSpec]] = []
    for name, r in runs.items():
        if r.get("same_as"):
            continue
        for label, options in cases:
            for s in seeds:
                specs.append(
                    (
                        name,
                        RunSpec(
                            ENV_ID,
                            duration_s,
                            seed=s,
                            reset_options=options,
                            make_kwargs=r["make_kwargs"],
                            baseline=r["baseline"],
                            label=f"{name} {label} s{s}",
                        ),
                    )
                )
    if policy_dir:
        for label, options in cases:
            for s in seeds:
                specs.append(
                    (
                        policy_name,
                        RunSpec(
                            trained_on,
                            duration_s,
                            seed=s,
                            reset_options=options,
                            make_kwargs=policy_env_kwargs,
                            policy_dir=str(policy_dir),
                            label=f"{policy_name} {label} s{s}",
                        ),
                    )
                )
    label_of = {id(options): label for label, options in cases}
    traces = run_many([sp for _, sp in specs], jobs=jobs, progress=progress, desc="table-carry")
    rows = []
    for (controller, spec), trace in zip(specs, traces):
        family, s = label_of[id(spec.reset_options)], trace.spec.seed
        series = timeseries(trace)
        atomic_write_npz(folder / episode_file(controller, family, s), **series)
        entry = {"family": family, "seed": s, "controller": controller}
        entry.update(score(series, trace.terminated, trace.termination_reason))
        entry.update(base_scores(series))
        entry["speed_mps"] = entry["path_speed"] = float(trace.get("path_speed")[0])
        entry["conditions"] = {
            k: float(trace.get(k)[0])
            for k in (
                "delay_ticks",
                "arm_stiffness_n_per_m",
                "arm_damping_ns_per_m",
                "table_mass_scale",
                "ft_noise_force_n",
                "base_accel_limit_mps2",
            )
        }
        entry["controller_failures"] = failures(trace)
        entry["timeseries"] = episode_file(controller, family, s)
        rows.append(entry)
    for name, r in runs.items():  # a controller whose runs are another's: the same episodes under its name
        if r.get("same_as"):
            rows += [{**e, "controller": name} for e in rows if e["controller"] == r["same_as"]]
    names = [*BASELINES, *[r for r in REFERENCES if r in runs], *([policy_name] if policy_name else [])]
    controllers = build_controllers(rows, names, runs)
    metrics = header(EXPERIMENT, seed, time.perf_counter() - start)
    metrics.update(
        {
            "duration_s": float(duration_s),
            "families": [label for label, _ in cases],
            "path_files": [str(p) for p in paths],
            "seeds": seeds,
            "speed_mps": speed,
            "objective": "J = mean interaction force [N] + 2 × oscillation (RMS above 2 Hz) [N] + 100 N × terminated",
            "controllers": controllers,
            "paired": paired(rows, names, seed),
            # the target: each baseline against the defaults before the retune
            "paired_vs_previous_defaults": paired(rows, names, seed, against="previous_defaults"),
            # the learned residual against each of the other baselines (issue 14's targets)
            "paired_vs_variable_admittance": (
                paired(rows, [policy_name], seed, against="variable_admittance") if policy_name else []
            ),
            "paired_vs_stability_observer": (
                paired(rows, [policy_name], seed, against="stability_observer") if policy_name else []
            ),
            "paired_vs_analytic": paired(rows, [policy_name], seed, against="analytic") if policy_name else [],
            "headroom": headroom(rows, oracle, float(duration_s), seed),
            "headroom_conditions_aware": headroom_conditions_aware(rows, seed),
            "search": {
                k: search[k]
                for k in (
                    "grid",
                    "best",
                    "damping_grid",
                    "mass_grid",
                    "duration_s",
                    "episodes_per_family",
                    "first_seed",
                )
            }
            | {
                "variable_admittance": search["variable_admittance"],
                "stability_observer": {
                    k: search["stability_observer"][k] for k in ("best_params", "candidates", "around", "first_seed")
                },
                "file": str(search_file),
            }
            | ({"conditions_rule": conditions["rule"], "conditions_file": str(conditions_file)} if conditions else {}),
            "episodes": rows,
            "summary": {name: {"all": controllers[name]["summary"]} for name in names},
            "base_motion": base_summary(rows),
        }
    )
    if policy_dir:
        metrics["policy_dir"] = str(policy_dir)
        metrics["policy_name"] = policy_name
        # the columns of the policy's weight_multipliers series (evaluation.plots.table_carry_policy_choice)
        metrics["policy_weight_groups"] = list(policy_weight_groups)
    write_metrics(out, EXPERIMENT, metrics)
    return metrics
