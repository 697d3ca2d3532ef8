"""vkc-eval: run the paper's experiments with the analytic controller (and a trained residual), write results
files, draw the figures from them and build the report against the paper.

    vkc-eval lissajous    [--out results] [--seed 0] [--duration 120] [--settle-time 10]   Sec. 6.3, Figs. 5-7
    vkc-eval comparison   [--out results] [--seed 0] [--duration 30] [--amplitudes 1 2 3]  Sec. 6.1, Fig. 3
                          [--readings NAME ... | none]                     + the sensitivity table
    vkc-eval optimization [--out results] [--seed 0] [--starts 50]                         Sec. 6.2, Fig. 4
    vkc-eval table-carry  [--out results] [--seed 10000] [--duration 12] [--episodes 10]    Sec. 6.4 benchmark
                          [--families ...] [--speed M_S] [--policy RUN_DIR] [--search F] [--oracle F]
                          [--conditions F]
    vkc-eval all          [--out results] [--policy RUN_DIR]                               all four, defaults
    vkc-eval report       [--out results]                                  redraw figures, rebuild report.md

Every experiment writes ``<out>/<experiment>/metrics.json`` (atomically), its time series and figures, then rebuilds
``<out>/report.md`` from all metrics files present. Another robot's results go in ``<out>/<robot>/``
(``vkc-eval all --robot tiago_dual --out results/tiago_dual``): ``results/report.md`` then has a section with them
beside the PR2's (rebuilt when that robot's runs finish, or by ``vkc-eval report``). Each episode's result is
appended to ``<out>/<experiment>/episodes.jsonl`` as soon as it finishes (an interrupted run keeps the finished
ones), and when stdout is not a terminal (a log file, CI) one line per finished episode is printed instead of
progress bars.
``--video`` also writes one episode per experiment as ``<out>/<experiment>/video/<run>.mp4`` (the ``video``
extra; the optimisation experiment has no episode, it draws pictures). ``--jobs`` runs independent episodes in
parallel processes (default: min(2, cores)). Bad input exits with status 2 and a one-line message; Ctrl-C exits
with 130 and leaves no half-written file.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from evaluation.io import EvaluationError, ensure_writable_dir

os.environ.setdefault("MUJOCO_GL", "egl")

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage block), exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def _positive(kind):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a {kind.__name__}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be positive")
        return v

    parse.__name__ = kind.__name__
    return parse


def _non_negative_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an int") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be ≥ 0")
    return v


def _walking_speed(text: str) -> float:
    """``--speed``: a walking speed inside the person's range (:data:`vkc_gym.person.SPEED_RANGE`) [m/s]."""
    from controller.errors import InputError
    from vkc_gym.person import check_walking_speed

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a float") from None
    try:
        return check_walking_speed(v, name=f"--speed {text}")
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    from evaluation.experiments import comparison, lissajous, table_carry
    from evaluation.experiments.common import default_jobs

    parser = _Parser(prog="vkc-eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="experiment", metavar="experiment", parser_class=_Parser, required=True)

    def common(p, duration: float | None, seed: int = 0, jobs: bool = True):
        p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default: results)")
        p.add_argument("--seed", type=int, default=seed, help=f"random seed (default: {seed})")
        if duration is not None:
            p.add_argument(
                "--duration", type=_positive(float), default=duration, help=f"simulated seconds per run ({duration:g})"
            )
        if jobs:
            p.add_argument(
                "--jobs", type=_positive(int), default=default_jobs(), help="parallel runs (default: min(2, cores))"
            )
        p.add_argument("--no-progress", action="store_true", help="no progress bars or per-episode lines")
        _robot_arg(p)
        if duration is not None:
            p.add_argument("--video", action="store_true", help="write one episode as an mp4 (the video extra)")

    p = sub.add_parser("lissajous", help="Sec. 6.3: Lissajous tracing, feed-forward off and on (Figs. 5-7)")
    common(p, lissajous.DEFAULT_DURATION_S)
    p.add_argument(
        "--settle-time",
        type=float,
        default=lissajous.M.SETTLE_TIME_S,
        help="means are taken after this many seconds (default: 10, the paper's)",
    )
    p = sub.add_parser("comparison", help="Sec. 6.1: VKC vs master-slave under a 6-D velocity wave (Fig. 3)")
    common(p, comparison.DEFAULT_DURATION_S)
    p.add_argument(
        "--amplitudes",
        type=int,
        nargs="+",
        choices=comparison.AMPLITUDES,
        default=list(comparison.AMPLITUDES),
        help="wave amplitude levels (default: 1 2 3)",
    )
    from evaluation.experiments.readings import READINGS

    p.add_argument(
        "--readings",
        nargs="+",
        default=None,
        metavar="READING",
        help=f"sensitivity readings in the kinematic loop (default: all of {', '.join(r.name for r in READINGS)}; "
        "'none' skips them)",
    )
    p = sub.add_parser("optimization", help="Sec. 6.2: γ_v before and after configuration optimisation (Fig. 4)")
    common(p, None)
    p.add_argument("--no-render", action="store_true", help="skip the MuJoCo pictures of the configurations")
    from evaluation.experiments.optimization import N_RANDOM_STARTS

    p.add_argument(
        "--starts",
        type=_non_negative_int,
        default=N_RANDOM_STARTS,
        help=f"seeded random starts besides home and the documented one (default: {N_RANDOM_STARTS}; 0: none)",
    )
    p = sub.add_parser("table-carry", help="Sec. 6.4: table carrying on every path family × seeds (benchmark)")
    common(p, table_carry.DEFAULT_DURATION_S, seed=table_carry.HELD_OUT_SEED)
    _table_carry_args(p)
    p = sub.add_parser("all", help="every experiment on its defaults, then the report")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default: results)")
    p.add_argument("--jobs", type=_positive(int), default=default_jobs(), help="parallel runs")
    p.add_argument("--policy", type=Path, default=None, help="also evaluate this trained run on table-carry")
    p.add_argument("--no-progress", action="store_true", help="no progress bars or per-episode lines")
    p.add_argument("--video", action="store_true", help="write one episode per experiment as an mp4")
    _robot_arg(p)
    p = sub.add_parser("report", help="redraw every figure and rebuild report.md from the files under --out")
    p.add_argument("--out", type=Path, default=Path("results"), help="results folder (default: results)")
    return parser


def _robot_arg(p):
    from vkc_gym.robots import ROBOTS

    choices = ("pr2", *ROBOTS)
    p.add_argument("--robot", choices=choices, default="pr2", help=f"the robot: {', '.join(choices)} (default: pr2)")


def _table_carry_args(p):
    from evaluation.experiments import table_carry
    from vkc_gym.person import SPEED_RANGE

    p.add_argument(
        "--episodes", type=_positive(int), default=table_carry.DEFAULT_EPISODES, help="seeds per path family"
    )
    p.add_argument(
        "--families",
        nargs="+",
        default=list(table_carry.FAMILIES),
        metavar="FAMILY",
        help=f"path families (default: all of {', '.join(table_carry.FAMILIES)})",
    )
    lo, hi = SPEED_RANGE
    p.add_argument(
        "--speed",
        type=_walking_speed,
        default=None,
        help=f"walking speed [m/s], {lo:g}–{hi:g} (default: drawn from the seed in that range)",
    )
    p.add_argument("--policy", type=Path, default=None, help="a training run folder: evaluate its residual policy too")
    p.add_argument(
        "--paths",
        type=Path,
        nargs="+",
        default=[],
        metavar="CSV",
        help="recorded walks (t,x,y,yaw CSV) to add as families 'path:<name>' (shipped: vkc_gym/data/paths/*.csv)",
    )
    p.add_argument(
        "--search",
        type=Path,
        default=table_carry.SEARCH_FILE,
        help="the constant-weight search's result (python -m training.search tune; default: the shipped one)",
    )
    p.add_argument(
        "--oracle",
        type=Path,
        default=table_carry.ORACLE_FILE,
        help="the per-episode oracle (python -m training.search oracle; default: the shipped one) for the headroom",
    )
    p.add_argument(
        "--conditions",
        type=Path,
        default=table_carry.CONDITIONS_FILE,
        help="the conditions-aware rule (python -m training.search conditions; default: the shipped one)",
    )


def _finish(out: Path, experiment: str, quiet: bool) -> None:
    from evaluation import plots, report

    paths = plots.draw(out, experiment)
    rep = report.write(out)
    parent = Path(out).parent
    if Path(out).name in report.ROBOT_TITLES and (parent / report.REPORT_FILE).is_file():
        report.write(parent)  # the report beside which this robot's results sit (its robot section)
    if not quiet:
        for p in paths:
            print(f"  figure  {p}")
        print(f"  report  {rep}")


def _summary(experiment: str, m: dict) -> str:
    from evaluation.report import PAPER_GAMMA_V_RATIO, PAPER_LISSAJOUS

    if experiment == "lissajous":
        on, paper = m["runs"][1], PAPER_LISSAJOUS
        return (
            f"lissajous: after {m['settle_time_s']:g} s, ff off: translation {m['translation_error_mean_m']:.4f} m "
            f"(paper {paper['translation_error']}), orientation {m['orientation_error_mean']:.4f} "
            f"({paper['orientation_error']}), relative {m['relative_translation_error_mean_m']:.2e} m "
            f"({paper['relative_translation_error']}) / {m['relative_orientation_error_mean']:.2e} "
            f"({paper['relative_orientation_error']}); ff on: translation {on['translation_error_mean_m']:.2e} m, "
            f"orientation {on['orientation_error_mean']:.2e}"
        )
    if experiment == "comparison":
        return f"comparison: the paper's claim {m['claim']['statement']}"
    if experiment == "optimization":
        return (
            f"optimization: γ_v1 {m['gamma_v_left_before']:.4f} → {m['gamma_v_left_after']:.4f} "
            f"(×{m['gamma_v_left_ratio']:.2f}), γ_v2 {m['gamma_v_right_before']:.4f} → {m['gamma_v_right_after']:.4f} "
            f"(×{m['gamma_v_right_ratio']:.2f}; paper ×{PAPER_GAMMA_V_RATIO}), relative pose moved "
            f"{m['relative_translation_change_m']:.1e} m"
            + (
                f"; over {m['n_starts']} starts median ×{m['ratio_median']:.2f} "
                f"[{m['ratio_q25']:.2f}, {m['ratio_q75']:.2f}], "
                f"relative pose only ×{m['ratio_median_relative_only']:.1f}"
                if "ratio_median" in m
                else ""
            )
        )
    c = m["controllers"]
    line = f"table-carry: {c['analytic']['episodes']} episodes per controller; " + ", ".join(
        f"{name} J {v['objective']:.1f} (force {v['interaction_force_mean_n']:.1f} N, osc {v['oscillation']:.2f} N, "
        f"success {v['success_rate']:.0%}"
        + (f" [{v['success_ci95'][0]:.0%}, {v['success_ci95'][1]:.0%}]" if "success_ci95" in v else "")
        + ")"
        for name, v in c.items()
    )
    h = m["headroom"]
    if h.get("available"):
        line += f"; headroom oracle − best_constant {h['mean']:+.2f} [{h['ci95'][0]:+.2f}, {h['ci95'][1]:+.2f}]"
    h = m.get("headroom_conditions_aware", {})
    if h.get("available"):
        line += f"; conditions_aware − best_constant {h['mean']:+.2f} [{h['ci95'][0]:+.2f}, {h['ci95'][1]:+.2f}]"
    return line


def run_experiment(name: str, args: argparse.Namespace) -> dict:
    """Run one experiment from parsed arguments; returns its metrics (already written)."""
    from evaluation.experiments import comparison, lissajous, optimization, table_carry

    progress = not getattr(args, "no_progress", False)
    jobs = getattr(args, "jobs", 1)
    if name == "lissajous":
        return lissajous.run(
            args.out, args.duration, args.seed, jobs=jobs, progress=progress, settle_time_s=args.settle_time
        )
    if name == "comparison":
        return comparison.run(
            args.out,
            args.duration,
            args.seed,
            jobs=jobs,
            progress=progress,
            amplitudes=args.amplitudes,
            readings=args.readings,
        )
    if name == "optimization":
        return optimization.run(
            args.out,
            args.seed,
            render=not getattr(args, "no_render", False),
            progress=progress,
            jobs=jobs,
            n_random=args.starts,
        )
    if name == "table-carry":
        unknown = [f for f in args.families if f not in table_carry.FAMILIES]
        if unknown:
            raise EvaluationError(f"unknown path family {unknown[0]!r}; choose from {', '.join(table_carry.FAMILIES)}")
        return table_carry.run(  # loads --policy (or fails on it) before any simulation
            args.out,
            args.duration,
            args.seed,
            episodes=args.episodes,
            families=args.families,
            policy_dir=str(args.policy) if args.policy else None,
            speed=args.speed,
            jobs=jobs,
            progress=progress,
            search_file=getattr(args, "search", table_carry.SEARCH_FILE),
            oracle_file=getattr(args, "oracle", table_carry.ORACLE_FILE),
            paths=getattr(args, "paths", []),
            conditions_file=getattr(args, "conditions", table_carry.CONDITIONS_FILE),
        )
    raise EvaluationError(f"unknown experiment {name!r}")


def _defaults_argv(name: str, base: argparse.Namespace) -> list[str]:
    """The arguments of ``vkc-eval <name>`` on its defaults, with --out/--jobs/--policy from ``vkc-eval all``."""
    argv = [name, "--out", str(base.out), "--jobs", str(base.jobs)]
    if name == "table-carry" and base.policy is not None:
        argv += ["--policy", str(base.policy)]
    if base.no_progress:
        argv.append("--no-progress")
    if base.robot != "pr2":
        argv += ["--robot", base.robot]
        if name == "comparison":  # the sensitivity readings run the PR2's kinematic loop: its table, not this robot's
            argv += ["--readings", "none"]
    if base.video and name != "optimization":
        argv.append("--video")
    return argv


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.experiment == "report":
            from evaluation import plots, report

            if not Path(args.out).is_dir():
                raise EvaluationError(f"results folder {str(args.out)!r} does not exist")
            for p in plots.draw_all(args.out):
                print(f"  figure  {p}")
            print(f"  report  {report.write(args.out)}")
            return 0
        from evaluation.experiments.common import (
            command_line,
            set_command,
            set_episode_log,
            set_robot,
            set_video_dir,
        )

        ensure_writable_dir(args.out)
        names = (
            ("lissajous", "comparison", "optimization", "table-carry")
            if args.experiment == "all"
            else (args.experiment,)
        )
        if args.experiment == "all" and args.policy is not None:
            from evaluation.experiments.common import load_policy

            load_policy(args.policy)  # fail fast, before the other experiments' simulations
        start = time.perf_counter()
        for name in names:
            sub_argv = _defaults_argv(name, args) if args.experiment == "all" else argv
            sub_args = parser.parse_args(sub_argv) if args.experiment == "all" else args
            set_command(command_line(a for a in sub_argv if a != "--no-progress"))
            set_robot(sub_args.robot)
            has_episodes = name != "optimization"
            set_episode_log(Path(args.out) / name / "episodes.jsonl" if has_episodes else None)
            video = has_episodes and getattr(sub_args, "video", False)
            set_video_dir(Path(args.out) / name / "video" if video else None)
            t0 = time.perf_counter()
            m = run_experiment(name, sub_args)
            print(f"{_summary(name, m)}  [{time.perf_counter() - t0:.0f} s]", flush=True)
            _finish(args.out, name, quiet=args.experiment == "all")
        if args.experiment == "all":
            print(f"all experiments in {time.perf_counter() - start:.0f} s → {args.out}/report.md", flush=True)
        return 0
    except EvaluationError as exc:
        print(f"vkc-eval: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(
            "vkc-eval: interrupted (metrics files are written atomically: none is half-written; the finished "
            "episodes are in <out>/<experiment>/episodes.jsonl)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except Exception as exc:  # errors raised on purpose by controller/vkc_gym carry a one-line message
        from controller.errors import VKCError

        if isinstance(exc, (VKCError, OSError)):
            print(f"vkc-eval: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        raise


if __name__ == "__main__":
    sys.exit(main())
