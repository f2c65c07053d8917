"""``paper_figures --out DIR``: the paper-style figures and the laws x cases table.

Runs every law on every case (plus the Fig. 6 mission in both modes, a random batch and the
paper's unscaled fuzzy ranges), then writes into ``DIR``:

- ``heading_error.png``  heading error vs time, one panel per rotation case, one line per law
- ``gains.png``          fuzzy Kp and Ki vs time (Fig. 4 fuzzy-PI, Fig. 5a/5b proposed)
- ``trajectory_3d.png``  Fig. 6 trajectory in 3-D, both mission modes
- ``rates.png``          Fig. 6 helix rates and errors vs time, both modes
- ``ranges.png``         Fig. 5a with a pitch disturbance: paper ranges vs the scaled ones
- ``results_table.md``   the tables (markdown)

``--markdown FILE`` also writes a complete results page (tables, figures linked relative to
FILE, the commands). Every run uses ``estimator=none`` (:data:`PAPER_CONTROLLER`), the
paper's controller on each pose as it comes. matplotlib is imported lazily with the Agg
backend.

Example::

    paper_figures --out docs/figures --markdown docs/results.md
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from helix_control.mission import LAWS, Stage
from helix_experiments.experiments import CASES, resolve, resolve_random, run_random, run_setup

ROTATION_CASES = ("fig3", "fig4", "fig5a", "fig5b")
PAPER_RANGES = {"fuzzy_kp_scale": 1.0, "fuzzy_ki_scale": 1.0}
PAPER_RANGES_WIDE = {
    **PAPER_RANGES,
    "fuzzy_error_max": math.sin(math.radians(6.0)),
    "fuzzy_error_rate_max_per_s": 0.15,
}
LAW_LABELS = {"p": "P", "pi": "PI (fixed)", "fuzzy_pi": "fuzzy-PI", "proposed": "proposed"}
STAGE_COLOURS = {
    Stage.ALIGN: "#dbe9f6",
    Stage.SWIM: "#e6f4e1",
    Stage.ORIENT: "#fbe8d3",
    Stage.HOLD: "#eeeeee",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: The paper's figures are made with the laws on each pose as it comes (no estimator): the
#: controller the paper describes, behind the perfect 100 Hz sensor.
PAPER_CONTROLLER = {"estimator": "none"}


def _run(case, law=None, mode=None, overrides=None):
    return run_setup(resolve(case, law, mode, {**PAPER_CONTROLLER, **(overrides or {})}))


def collect(random_count: int, progress=print) -> dict:
    """Run everything the figures and tables need."""
    runs = {}
    for case in ROTATION_CASES + ("fig6",):
        for law in LAWS:
            for mode in ("steer", "paper") if case == "fig6" else (None,):
                progress(f"  {case} {law} {mode or ''}")
                runs[(case, law, mode)] = _run(case, law, mode)
    variants = {}
    for label, overrides in (
        ("paper Kp/Ki ranges", PAPER_RANGES),
        ("paper ranges, wide universes", PAPER_RANGES_WIDE),
        ("paper ranges + coarse P gain 50", {**PAPER_RANGES_WIDE, "coarse_p_gain": 50.0}),
        ("tuned fuzzy, coarse P gain 50", {"coarse_p_gain": 50.0}),
        (
            "paper mode, align threshold 0.3 deg",
            {"mode": "paper", "align_threshold_rad": math.radians(0.3)},
        ),
    ):
        for case in ("fig5a", "fig5b", "fig6"):
            if "mode" in overrides and case != "fig6":
                continue
            progress(f"  variant {label}: {case}")
            variants[(label, case)] = _run(case, "proposed", None, overrides)
    randoms = {}
    for law in LAWS:
        progress(f"  random x{random_count} {law}")
        params, sim = resolve_random(law, overrides=PAPER_CONTROLLER)
        randoms[law] = run_random(params, sim, count=random_count, seed=0)
    return {"runs": runs, "variants": variants, "randoms": randoms, "random_count": random_count}


def _fmt(value, digits=3):
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e4):
            return f"{value:.2e}"
        return f"{value:.{digits}g}"
    return str(value)


def tables_markdown(data: dict) -> str:
    """The laws x cases table, the Fig. 6 stage table, the variants and the random batch."""
    lines = [
        "### Laws x cases",
        "",
        "| case | law | mode | final err [deg] | steady-state err [deg] | rise [s] | "
        "settle 0.5 deg [s] | to 0.1 deg [s] | overshoot [deg] | final pos err [m] | "
        "total [s] | effort [rev] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (case, law, mode), (_, m) in data["runs"].items():
        lines.append(
            f"| {case} | {LAW_LABELS[law]} | {mode or '-'} | {_fmt(m['final_heading_error_deg'])}"
            f" | {_fmt(m['steady_state_error_deg'])} | {_fmt(m['rise_time_s'])} | "
            f"{_fmt(m['settling_time_s'])} | {_fmt(m['time_to_0p1_deg_s'])} | "
            f"{_fmt(m['overshoot_deg'])} | {_fmt(m['final_position_error_m'])} | "
            f"{_fmt(m['total_time_s'])} | {_fmt(m['effort'], 4)} |"
        )
    lines += [
        "",
        "Rotation cases (fig3-fig5b): times from the start; `total` = time after "
        "which the error stays within the 0.05 deg angle tolerance; steady-state = mean "
        "error over the last 2 s of 20 s. fig6: orientation metrics from the last entry "
        "into ORIENT; `total` = time HOLD was reached.",
        "",
        "### Fig. 6 stage times",
        "",
        "| law | mode | ALIGN [s] | SWIM [s] | ORIENT [s] | total [s] |",
        "|---|---|---|---|---|---|",
    ]
    for (case, law, mode), (_, m) in data["runs"].items():
        if case != "fig6":
            continue
        st = m["stage_times_s"]
        lines.append(
            f"| {LAW_LABELS[law]} | {mode} | {_fmt(st.get('ALIGN'))} | "
            f"{_fmt(st.get('SWIM'))} | {_fmt(st.get('ORIENT'))} | "
            f"{_fmt(m['total_time_s'])} |"
        )
    lines += [
        "",
        "### Proposed law with the paper's ranges and other variants",
        "",
        "| variant | case | final err [deg] | steady-state err [deg] | to 0.1 deg [s] | "
        "total [s] |",
        "|---|---|---|---|---|---|",
    ]
    for (label, case), (_, m) in data["variants"].items():
        lines.append(
            f"| {label} | {case} | {_fmt(m['final_heading_error_deg'])} | "
            f"{_fmt(m['steady_state_error_deg'])} | {_fmt(m['time_to_0p1_deg_s'])} | "
            f"{_fmt(m['total_time_s'])} |"
        )
    lines += [
        "",
        f"### Random batch ({data['random_count']} random start orientations, "
        "random roll, random targets; worst case of each metric)",
        "",
        "| law | converged (0.1 deg) | worst to 0.1 deg [s] | worst final err [deg] | "
        "worst overshoot [deg] | worst rise [s] |",
        "|---|---|---|---|---|---|",
    ]
    for law, r in data["randoms"].items():
        w = r["worst"]
        lines.append(
            f"| {LAW_LABELS[law]} | {r['converged']}/{r['count']} | "
            f"{_fmt(w['time_to_0p1_deg_s'])} | {_fmt(w['final_heading_error_deg'])} | "
            f"{_fmt(w['overshoot_deg'])} | {_fmt(w['rise_time_s'])} |"
        )
    return "\n".join(lines) + "\n"


def _shade_stages(ax, t, stage):
    start = 0
    for k in range(1, len(t) + 1):
        if k == len(t) or stage[k] != stage[start]:
            colour = STAGE_COLOURS.get(Stage(int(stage[start])))
            if colour:
                ax.axvspan(t[start], t[min(k, len(t) - 1)], color=colour, lw=0)
            start = k


def write_figures(data: dict, out_dir: str) -> list[str]:
    """Write the PNGs; returns their file names."""
    plt = _pyplot()
    written = []
    runs = data["runs"]

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for ax, case in zip(axes.ravel(), ROTATION_CASES):
        for law in LAWS:
            a = runs[(case, law, None)][0].arrays()
            ax.semilogy(
                a["time_s"],
                np.maximum(np.degrees(a["heading_error_rad"]), 1e-4),
                label=LAW_LABELS[law],
            )
        ax.axhline(0.1, color="grey", ls=":", lw=1)
        ax.set_title(f"{case}: {CASES[case].description}", fontsize=8)
        ax.set_ylabel("heading error [deg]")
        ax.set_ylim(1e-3, 200)
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    written.append(_save(fig, out_dir, "heading_error.png"))

    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
    for col, (case, law) in enumerate(
        (("fig4", "fuzzy_pi"), ("fig5a", "proposed"), ("fig5b", "proposed"))
    ):
        a = runs[(case, law, None)][0].arrays()
        axes[0, col].plot(a["time_s"], a["kp"])
        axes[1, col].plot(a["time_s"], a["ki"], color="C1")
        axes[0, col].set_title(f"{case} {LAW_LABELS[law]}", fontsize=9)
        axes[0, col].set_ylabel("Kp [Hz] (mean of the two)")
        axes[1, col].set_ylabel("Ki [Hz/s]")
        axes[1, col].set_xlabel("time [s]")
        axes[0, col].set_xlim(0, 6)
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    fig.suptitle("fuzzy-scheduled gains (P stage shows its fixed gain, Ki = 0)", fontsize=9)
    fig.tight_layout()
    written.append(_save(fig, out_dir, "gains.png"))

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for mode in ("steer", "paper"):
        p = runs[("fig6", "proposed", mode)][0].arrays()["position_m"] * 1e3
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=f"proposed, {mode} mode")
    goal = np.array(CASES["fig6"].goal_position_m) * 1e3
    ax.scatter(*goal, color="k", marker="*", s=80, label="goal")
    ax.scatter(0, 0, 0, color="k", marker="o", s=20, label="start")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 6: [0,0,0] -> [-10,-15,20] mm, approach [1,0,0] -> [4,7,-4]/9", fontsize=9)
    written.append(_save(fig, out_dir, "trajectory_3d.png"))

    fig, axes = plt.subplots(2, 2, figsize=(12, 6), sharex="col")
    for col, mode in enumerate(("steer", "paper")):
        a = runs[("fig6", "proposed", mode)][0].arrays()
        t, stage = a["time_s"], a["stage"]
        for row in range(2):
            _shade_stages(axes[row, col], t, stage)
        for i in range(3):
            axes[0, col].plot(t, a["rates_hz"][:, i], lw=1, label=f"w{i + 1}")
        axes[1, col].semilogy(
            t, np.maximum(np.degrees(a["heading_error_rad"]), 1e-3), label="to current target"
        )
        axes[1, col].semilogy(
            t,
            np.maximum(np.degrees(a["approach_error_rad"]), 1e-3),
            label="approach error",
            ls="--",
        )
        axes[1, col].semilogy(
            t,
            np.maximum(
                np.linalg.norm(a["position_m"] - np.array(CASES["fig6"].goal_position_m), axis=1)
                * 1e3,
                1e-4,
            ),
            label="distance [mm]",
            ls=":",
        )
        axes[0, col].set_title(
            f"Fig. 6, proposed, {mode} mode (blue ALIGN, green SWIM, orange ORIENT)", fontsize=9
        )
        axes[0, col].set_ylabel("helix rate [Hz]")
        axes[1, col].set_ylabel("error [deg] / distance [mm]")
        axes[1, col].set_xlabel("time [s]")
        axes[0, col].legend(fontsize=7, loc="lower left")
        axes[1, col].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    written.append(_save(fig, out_dir, "rates.png"))

    fig, ax = plt.subplots(figsize=(8, 4.5))
    series = [
        ("tuned (default)", runs[("fig5a", "proposed", None)][0]),
        ("paper Kp/Ki ranges", data["variants"][("paper Kp/Ki ranges", "fig5a")][0]),
        (
            "paper ranges, wide universes",
            data["variants"][("paper ranges, wide universes", "fig5a")][0],
        ),
        ("P only", runs[("fig5a", "p", None)][0]),
    ]
    for label, trace in series:
        a = trace.arrays()
        ax.semilogy(a["time_s"], np.maximum(np.degrees(a["heading_error_rad"]), 1e-4), label=label)
    ax.axhline(0.05, color="grey", ls=":", lw=1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("heading error [deg]")
    ax.set_ylim(1e-3, 200)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(
        "Fig. 5a with 0.05 rad/s pitch disturbance: proposed law, fuzzy output ranges", fontsize=9
    )
    fig.tight_layout()
    written.append(_save(fig, out_dir, "ranges.png"))
    return written


def _save(fig, out_dir, name):
    fig.savefig(os.path.join(out_dir, name), dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return name


def results_page(
    tables: str, figures: list[str], figure_dir_rel: str, command: str, wall_s: float
) -> str:
    """A complete markdown page: commands, tables, figures."""
    parts = [
        "# Results: laws x cases",
        "",
        "Generated by `paper_figures` (rigid plant, C1..C4 as printed, |w| <= 50 Hz, "
        "paper lengths read as mm, controller at 100 Hz). Regenerate with:",
        "",
        "```",
        command,
        "```",
        "",
        f"(that run took {wall_s:.0f} s of wall time). Single cases: "
        "`experiment fig6 [--mode paper] [--law L] [--param NAME=VALUE] [--json]`, "
        "`experiment random --count 500`.",
        "",
        "Other measurements (not regenerated by this command; figures in "
        "[control.md](control.md)): `experiment random --count 500 --json` (500 random "
        "orientations, proposed law), `.venv/bin/python bench/fuzzy_speed.py`, "
        "`.venv/bin/python bench/headless_speed.py`.",
        "",
        tables,
        "## Figures",
        "",
    ]
    for name in figures:
        parts += [f"![{name}]({figure_dir_rel}/{name})", ""]
    return "\n".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="paper_figures",
        description=__doc__.split("\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--markdown",
        metavar="FILE",
        help="also write a results page (figures linked relative to it)",
    )
    parser.add_argument(
        "--random-count",
        type=int,
        default=100,
        metavar="N",
        help="runs per law in the random batch (default 100)",
    )
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    if args.random_count <= 0:
        parser.error("--random-count must be positive")
    os.makedirs(args.out, exist_ok=True)
    started = time.perf_counter()
    progress = (
        (lambda message: None) if args.quiet else (lambda message: print(message, file=sys.stderr))
    )
    data = collect(args.random_count, progress)
    tables = tables_markdown(data)
    with open(os.path.join(args.out, "results_table.md"), "w", encoding="utf-8") as handle:
        handle.write(tables)
    figures = write_figures(data, args.out)
    wall = time.perf_counter() - started
    if args.markdown:
        rel = os.path.relpath(args.out, os.path.dirname(os.path.abspath(args.markdown)))
        command = " ".join(["paper_figures"] + (argv if argv is not None else sys.argv[1:]))
        with open(args.markdown, "w", encoding="utf-8") as handle:
            handle.write(results_page(tables, figures, rel.replace(os.sep, "/"), command, wall))
    print(f"wrote {len(figures)} figures and results_table.md to {args.out} ({wall:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
