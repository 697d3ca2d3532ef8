"""``python -m benchmarks.dense_qp``: :func:`benchmarks.dense_qp.main`."""

import sys

from benchmarks.dense_qp import main

sys.exit(main())
