"""Put the helix packages' sources on ``sys.path`` (the benchmarks run from a checkout,
with or without the colcon overlay sourced). Import it first: ``import source_paths``."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(p) for p in sorted(ROOT.glob("helix_*")) if (p / "setup.py").is_file()]
