"""The peers benchmark: our compiled VKC tick (feed-forward off and on) against pink and mink (each with DAQP and
OSQP), and placo when ``$VKC_PLACO_PYTHON`` names its venv's interpreter, on the same PR2 model and moving target, a
short run of ``python -m controller.bench --peers``.

Needs the ``peers`` extra (``pip install ".[peers]"``: pin-pink, mink, daqp, qpsolvers); without it this example
says so in one line and exits 0. The benchmarks page gives the full run's figures and placo's set-up.

    python examples/peers_benchmark.py [--ticks 200]
"""

from __future__ import annotations

import argparse
import subprocess
import sys

from evaluation.peers import missing_packages


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python examples/peers_benchmark.py", description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=200, help="timed ticks per solver (the full run: 2000)")
    args = parser.parse_args(argv)
    missing = missing_packages()
    if missing:
        print(f"skipped: the peers extra is not installed (missing {', '.join(missing)}): pip install '.[peers]'")
        return 0
    cmd = [sys.executable, "-m", "controller.bench", "--peers", "--ticks", str(args.ticks)]
    print("running:", " ".join(cmd[1:]), flush=True)
    return subprocess.call(cmd)


if __name__ == "__main__":
    sys.exit(main())
