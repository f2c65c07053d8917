"""Sweep specs: parsing, the one-sentence errors before any run, expansion and run hashes."""

from __future__ import annotations

import dataclasses

import pytest

from helix_experiments import sweep
from helix_experiments.sweep_spec import (
    SpecError,
    expand,
    parse_grid_option,
    read_spec_file,
    spec_from_mapping,
)

BASE = {"case": "fig3", "duration_s": 1.0, "grid": {"p_gain": [20, 50]}}


def runs_of(**changes):
    return expand(spec_from_mapping({**BASE, **changes}))


def test_grid_zip_and_seeds_expand_to_the_product_with_seeds_innermost():
    runs = runs_of(
        seeds=2,
        grid={"p_gain": [20, 50], "thrust_efficiency": ["1,1,1", [0.8, 1, 1]]},
        zip=[{"latency_s": [0, 0.02], "position_noise_m": [0, 1e-6]}],
    )
    assert len(runs) == 2 * 2 * 2 * 2
    assert [run.seed for run in runs[:4]] == [0, 1, 0, 1]
    first = dict(runs[0].overrides)
    assert first == {
        "p_gain": 20,
        "thrust_efficiency": "1,1,1",
        "latency_s": 0,
        "position_noise_m": 0,
    }
    # zipped parameters vary together: never latency 0 with noise 1e-6
    pairs = {(dict(r.overrides)["latency_s"], dict(r.overrides)["position_noise_m"]) for r in runs}
    assert pairs == {(0, 0), (0.02, 1e-6)}
    assert dict(runs[-1].overrides)["thrust_efficiency"] == "0.8,1.0,1.0"


def test_run_ids_are_content_hashes_and_cells_group_the_seeds():
    runs = runs_of(seeds=[3, 7])
    assert len({run.run_id for run in runs}) == 4
    assert len({run.cell_id for run in runs}) == 2
    assert runs[0].cell_id == runs[1].cell_id != runs[2].cell_id
    # the same runs again, written differently: same ids
    again = runs_of(seeds=[3, 7], grid={"p_gain": [20.0, 50.0]})
    assert [run.run_id for run in again] == [run.run_id for run in runs]
    # a fixed parameter, or another duration, is another run
    assert runs_of(seeds=[3, 7], params={"latency_s": 0.01})[0].run_id != runs[0].run_id
    assert runs_of(seeds=[3, 7], duration_s=2.0)[0].run_id != runs[0].run_id


def test_a_parameter_at_its_default_is_the_same_run_as_not_setting_it():
    default_gain = runs_of(grid={"p_gain": [50]})[0]
    with_default_latency = runs_of(grid={"p_gain": [50]}, params={"latency_s": 0.0})[0]
    assert default_gain.run_id == with_default_latency.run_id


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"grid": {"no_such_gain": [1, 2]}}, r"grid 'no_such_gain': unknown parameter"),
        ({"grid": {}}, r"grid: empty"),
        ({"grid": {"p_gain": []}}, r"grid 'p_gain': the list of values is empty"),
        ({"grid": {"p_gain": 50}}, r"grid 'p_gain': expected a list of values"),
        ({"grid": ["p_gain", 50]}, r"grid: expected a mapping"),
        ({"grid": {"p_gain": [50, -1]}}, r"grid 'p_gain' value -1: p_gain must be"),
        ({"grid": {"latency_s": [0.0, -0.5]}}, r"grid 'latency_s' value -0.5: latency_s"),
        ({"grid": {"thrust_efficiency": ["1,1"]}}, r"grid 'thrust_efficiency' value '1,1'"),
        ({"grid": {"model": ["rigid", "quaternion"]}}, r"grid 'model' value 'quaternion'"),
        ({"grid": {"p_gain": [50, 50.0]}}, r"grid 'p_gain': a value is repeated"),
        ({"grid": {"seed": [1, 2]}}, r"grid 'seed': give seeds with 'seeds'"),
        ({"params": {"p_gain": 20}}, r"grid 'p_gain': the parameter is set twice"),
        ({"zip": [{"latency_s": [0, 0.01], "p_gain": [1]}]}, r"zip\[0\]: the lists differ"),
        (
            {"zip": [{"latency_s": [0.02, 0.05], "latency_jitter_s": [0.004, 0.06]}]},
            r"zip row latency_s=0.05, latency_jitter_s=0.06: latency_jitter_s \(0.06\) must not",
        ),
        ({"seeds": 0}, r"seeds: a count must be positive"),
        ({"seeds": [1, 1]}, r"seeds: the list repeats a seed"),
        ({"duration_s": -1}, r"duration_s: expected a positive number"),
        ({"case": "fig9"}, r"case 'fig9': unknown"),
        ({"law": "bang_bang"}, r"case/law/mode/params: law must be one of"),
        ({"grids": {}}, r"unknown spec key 'grids'"),
    ],
)
def test_bad_specs_are_refused_with_one_sentence_naming_the_entry(changes, message):
    with pytest.raises(SpecError, match=message) as caught:
        runs_of(**changes)
    assert "\n" not in str(caught.value)


def test_a_spec_file_that_is_not_yaml_or_not_a_mapping_is_refused(tmp_path):
    (tmp_path / "bad.yaml").write_text("case: fig3\ngrid: {p_gain: [1, 2\n")
    with pytest.raises(SpecError, match="is not valid YAML"):
        read_spec_file(tmp_path / "bad.yaml")
    (tmp_path / "list.yaml").write_text("- fig3\n")
    with pytest.raises(SpecError, match="must be a mapping"):
        read_spec_file(tmp_path / "list.yaml")


def test_grid_option_values_use_colons_inside_vectors():
    assert parse_grid_option("thrust_efficiency=1:1:1,0.8:0.8:0.8") == (
        "thrust_efficiency",
        ["1,1,1", "0.8,0.8,0.8"],
    )
    assert parse_grid_option(" p_gain = 20, 50") == ("p_gain", ["20", "50"])
    for bad in ("p_gain", "p_gain=", "=1,2", "p_gain=1,,2"):
        with pytest.raises(SpecError, match="--grid"):
            parse_grid_option(bad)


def test_command_line_grid_is_the_same_sweep_as_the_spec_file(tmp_path):
    (tmp_path / "spec.yaml").write_text(
        "case: fig3\nduration_s: 1\nseeds: 2\ngrid:\n  p_gain: [20, 50]\n"
        "  thrust_efficiency: ['1,1,1', [0.8, 1, 1]]\n"
    )
    parser = sweep._run_parser()
    from_file = sweep.build_spec(parser.parse_args([str(tmp_path / "spec.yaml"), "--out", "x"]))
    from_cli = sweep.build_spec(
        parser.parse_args(
            "--case fig3 --duration 1 --seeds 2 --grid p_gain=20,50 "
            "--grid thrust_efficiency=1:1:1,0.8:1:1 --out x".split()
        )
    )
    assert [r.run_id for r in expand(from_file)] == [r.run_id for r in expand(from_cli)]
    assert expand(from_cli)[0].overrides == (("p_gain", 20.0), ("thrust_efficiency", "1,1,1"))
    # options on top of a file override it
    fewer = sweep.build_spec(
        parser.parse_args([str(tmp_path / "spec.yaml"), "--seeds", "1", "--out", "x"])
    )
    assert dataclasses.replace(from_file, seeds=(0,)) == fewer


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--case", "fig3", "--grid", "p_gain=20,-5"], "grid 'p_gain' value -5.0: p_gain must be"),
        (["--case", "fig3", "--grid", "p_gain=20,fast"], "grid 'p_gain' value 'fast': p_gain"),
        (["--case", "fig3", "--grid", "nope=1,2"], "grid 'nope': unknown parameter"),
        (["--case", "fig3"], "grid: empty"),
        (["--grid", "p_gain=1,2"], "give a spec file or --case"),
        (["--case", "fig3", "--grid", "p_gain=1", "--seeds", "x"], "--seeds expects"),
        (["--case", "fig3", "--grid", "p_gain=1", "--workers", "-1"], "--workers must be"),
    ],
)
def test_the_cli_reports_bad_input_in_one_line_and_runs_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert sweep.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sweep: error: ") and message in err
    assert err.count("\n") == 1
    assert not (out / "runs").exists() or not any((out / "runs").iterdir())


def test_a_zip_row_is_checked_as_a_whole():
    """Zipped values that depend on each other (jitter <= latency) pass together, as the
    robustness map pairs them, though a jitter alone would exceed the default latency 0."""
    runs = runs_of(zip=[{"latency_s": [0.0, 0.02], "latency_jitter_s": [0.0, 0.004]}])
    assert len(runs) == 4  # p_gain 20, 50 x the two zip rows, one seed
    assert {dict(run.overrides)["latency_jitter_s"] for run in runs} == {0.0, 0.004}
