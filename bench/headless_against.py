"""Headless speed against an older revision, in the same run: did a trim make the loop faster?

Run from the repository root::

    .venv/bin/python bench/headless_against.py REV [--rounds 5] [--repeats 5]

Checks ``REV`` out into a temporary git worktree and times the Fig. 6 mission (the
closed loop of ``helix_experiments.experiments.run_setup``) there and in this checkout, one
process after the other, ``--rounds`` times in turn; each process reports the best CPU time
(``time.process_time``) of ``--repeats`` runs per case after one warm-up run. CPU time and
alternation make the ratio stand on a shared machine whose speed drifts 2-3x within the hour.
Prints the best of all rounds per checkout and case, the ratio (REV / this checkout: > 1 is
faster now), and a digest of each trace: equal digests mean the two checkouts fly the same
mission to the last bit. Cases: 100 Hz perfect sensor with ``estimator=none`` and with the
default estimator, and a 30 Hz / 50 ms noisy camera with drops.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from checkout import ROOT, run_child, worktree

CASES = {
    "100 Hz, estimator none": {"estimator": "none"},
    "100 Hz, default estimator": {},
    "30 Hz / 50 ms noisy camera": {
        "pose_rate_hz": 30,
        "latency_s": 0.05,
        "latency_jitter_s": 0.01,
        "position_noise_m": 2e-6,
        "angle_noise_rad": 2e-3,
        "frame_drop_probability": 0.05,
    },
}

# Run in a child process with the checkout's packages first on sys.path; prints one JSON line.
_CHILD = """
import hashlib, importlib, json, sys, time, warnings
from pathlib import Path
root, module, repeats = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
cases = json.loads(sys.argv[4])
sys.path[:0] = [str(p) for p in sorted(root.glob("helix_*")) if (p / "setup.py").is_file()]
warnings.simplefilter("ignore")
experiments = importlib.import_module(module)
resolve, run_setup = experiments.resolve, experiments.run_setup
run_setup(resolve("fig6"))
out = {}
for name, overrides in cases.items():
    setup = resolve("fig6", overrides=overrides) if overrides else resolve("fig6")
    best = None
    for _ in range(repeats):
        start = time.process_time()
        trace, metrics = run_setup(setup)
        cpu = time.process_time() - start
        best = cpu if best is None else min(best, cpu)
    vectors = (trace.position_m, trace.rates_hz)
    rows = [trace.time_s, *([list(map(float, v)) for v in column] for column in vectors)]
    digest = hashlib.sha1(json.dumps(rows, default=float).encode()).hexdigest()[:12]
    keys = ("duration_s", "total_time_s", "final_position_error_m", "final_heading_error_deg")
    out[name] = {"cpu_s": best, "digest": digest, **{key: metrics[key] for key in keys}}
print(json.dumps(out))
"""


def measure_checkout(
    root: Path,
    repeats: int,
    cases: dict[str, dict] = CASES,
    module: str = "helix_experiments.experiments",
) -> dict[str, dict]:
    """Per case (name -> ``--param`` overrides of Fig. 6; ``{}``: none): the best CPU time of
    ``repeats`` Fig. 6 runs of the checkout at ``root`` (``cpu_s``), its trace's digest and
    metrics. ``module``: where that checkout keeps ``resolve`` and ``run_setup``."""
    return run_child(_CHILD, str(root), module, str(repeats), json.dumps(cases))


def keep_fastest(kept: dict | None, figures: dict) -> dict:
    """Of two measurements of one case (``kept`` may be None), the one with less CPU time."""
    return figures if kept is None or figures["cpu_s"] < kept["cpu_s"] else kept


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", help="the older revision (any git revision)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    print(
        f"command: python bench/headless_against.py {args.rev} --rounds {args.rounds} "
        f"--repeats {args.repeats}"
    )
    best: dict[str, dict[str, dict]] = {"old": {}, "new": {}}
    with worktree(args.rev) as old_root:
        for _ in range(args.rounds):
            for label, root in (("old", old_root), ("new", ROOT)):
                for name, figures in measure_checkout(root, args.repeats).items():
                    best[label][name] = keep_fastest(best[label].get(name), figures)
    for name in CASES:
        old, new = best["old"][name], best["new"][name]
        same = "same trace" if old["digest"] == new["digest"] else "TRACES DIFFER"
        print(
            f"{name}: {args.rev} {old['cpu_s'] * 1e3:.1f} ms CPU "
            f"({old['duration_s'] / old['cpu_s']:.0f}x real time), this checkout "
            f"{new['cpu_s'] * 1e3:.1f} ms ({new['duration_s'] / new['cpu_s']:.0f}x): "
            f"{old['cpu_s'] / new['cpu_s']:.2f}x faster; {same}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
