"""The open_loop command: output formats, schedules, options, errors."""

import csv
import io
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_core.parameters import value_text
from helix_core.rotations import matrix_from_x_axis, matrix_to_quat, quat_to_matrix
from helix_sim.open_loop import CSV_COLUMNS, main
from helix_sim.params import PARAMETERS, config_from_overrides
from helix_sim.plant import Plant


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_equal_rates_print_the_final_pose_as_json(capsys):
    out = run_json(capsys, "--rates", "50", "50", "50", "--duration", "2", "--json")
    assert set(out) >= {"position_m", "orientation_xyzw", "time_s", "approach", "rates_hz", "model"}
    assert out["time_s"] == 2.0 and out["model"] == "rigid" and out["rates_hz"] == [50.0] * 3
    assert_allclose(out["position_m"], [3 * 0.0213e-3 * 50 * 2, 0, 0], rtol=1e-12)
    assert_allclose(out["approach"], [1, 0, 0], atol=1e-12)
    roll = 3 * 0.0227 * 50 * 2
    assert_allclose(
        quat_to_matrix(out["orientation_xyzw"])[1:, 1:],
        [[math.cos(roll), -math.sin(roll)], [math.sin(roll), math.cos(roll)]],
        atol=1e-12,
    )


def test_the_result_matches_the_plant_and_does_not_depend_on_dt(capsys):
    argv = [
        "--rates",
        "30",
        "-12",
        "7",
        "--duration",
        "1.5",
        "--initial-position",
        "1",
        "2",
        "3",
        "--initial-approach",
        "0",
        "1",
        "1",
        "--param",
        "omega_max_hz=25",
    ]
    coarse = run_json(capsys, *argv, "--dt", "0.5")
    fine = run_json(capsys, *argv, "--dt", "0.0001")
    assert_allclose(coarse["position_m"], fine["position_m"], atol=1e-12)
    assert_allclose(coarse["orientation_xyzw"], fine["orientation_xyzw"], atol=1e-9)
    assert coarse["rates_hz"] == [25.0, -12.0, 7.0]
    start = matrix_to_quat(matrix_from_x_axis([0, 1, 1]))
    plant = Plant(config_from_overrides({"omega_max_hz": 25}), (1, 2, 3), start)
    plant.step((30.0, -12.0, 7.0), 1.5)
    assert_allclose(coarse["position_m"], plant.position_m, atol=1e-15)
    assert_allclose(coarse["orientation_xyzw"], plant.orientation_xyzw, atol=1e-15)


def test_the_initial_approach_sets_the_nose(capsys):
    out = run_json(
        capsys, "--rates", "0", "0", "0", "--duration", "0.1", "--initial-approach", "0", "0", "-2"
    )
    assert_allclose(out["approach"], [0, 0, -1], atol=1e-15)
    out = run_json(
        capsys,
        "--rates",
        "0",
        "0",
        "0",
        "--duration",
        "0.1",
        "--initial-orientation",
        "0",
        "0",
        "1",
        "0",
    )
    assert_allclose(out["approach"], [-1, 0, 0], atol=1e-15)


def test_a_trajectory_as_csv(capsys):
    assert (
        main(
            [
                "--rates",
                "20",
                "-10",
                "-10",
                "--duration",
                "0.05",
                "--dt",
                "0.01",
                "--trajectory",
                "--csv",
                "--model",
                "euler",
            ]
        )
        == 0
    )
    rows = list(csv.reader(io.StringIO(capsys.readouterr().out)))
    assert tuple(rows[0]) == CSV_COLUMNS
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (6, len(CSV_COLUMNS))
    assert_allclose(table[:, 0], [0, 0.01, 0.02, 0.03, 0.04, 0.05], atol=1e-15)
    pitch = 0.0184 * 60 * table[:, 0]
    assert_allclose(table[:, 10], -np.sin(pitch), atol=1e-15)  # approach_z, eq 25


def test_a_trajectory_as_json(capsys):
    out = run_json(
        capsys, "--rates", "1", "2", "3", "--duration", "0.01", "--dt", "0.004", "--trajectory"
    )
    assert [record["time_s"] for record in out] == pytest.approx([0, 1 / 300, 2 / 300, 0.01])
    assert all(record["model"] == "rigid" for record in out)


def test_a_csv_schedule_is_piecewise_constant(capsys, tmp_path):
    schedule = tmp_path / "schedule.csv"
    schedule.write_text("time_s,w1,w2,w3\n0,50,50,50\n1.0,20,-10,-10\n1.5,0,0,0\n")
    out = run_json(capsys, "--csv-in", str(schedule), "--dt", "0.3")
    plant = Plant(config_from_overrides({}))
    plant.step((50, 50, 50), 1.0)
    plant.step((20, -10, -10), 0.5)
    assert out["time_s"] == 1.5 and out["rates_hz"] == [20.0, -10.0, -10.0]
    assert_allclose(out["position_m"], plant.position_m, atol=1e-15)
    assert_allclose(out["orientation_xyzw"], plant.orientation_xyzw, atol=1e-12)
    longer = run_json(capsys, "--csv-in", str(schedule), "--duration", "2.5")
    plant.step((0, 0, 0), 1.0)
    assert longer["time_s"] == 2.5 and longer["rates_hz"] == [0.0, 0.0, 0.0]
    assert_allclose(longer["position_m"], plant.position_m, atol=1e-15)


def test_help_lists_every_parameter_with_unit_and_default(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for spec in PARAMETERS:
        line = next(line for line in text.splitlines() if line.split()[:1] == [spec.name])
        assert f"default {value_text(spec.default)}" in line
        assert f"[{spec.unit}]" in line or not spec.unit
        assert spec.range_text() in line


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--rates", "1", "2"], "expected 3 arguments"),
        (["--duration", "1"], "one of the arguments --rates --csv-in is required"),
        (["--rates", "1", "2", "3"], "--rates needs --duration"),
        (["--rates", "1", "2", "3", "--duration", "-1"], "--duration must be a finite positive"),
        (
            ["--rates", "1", "2", "3", "--duration", "1", "--dt", "0"],
            "--dt must be a finite positive",
        ),
        (["--rates", "1", "nan", "3", "--duration", "1"], "commanded_rates_hz must be 3 finite"),
        (["--rates", "1", "2", "3", "--duration", "1", "--param", "c9=1"], "unknown parameter"),
        (["--rates", "1", "2", "3", "--duration", "1", "--param", "c1"], "expects NAME=VALUE"),
        (
            ["--rates", "1", "2", "3", "--duration", "1", "--param", "omega_max_hz=0"],
            "omega_max_hz must be in (0, 1000] Hz",
        ),
        (["--rates", "1", "2", "3", "--duration", "1", "--model", "quaternion"], "invalid choice"),
        (
            ["--rates", "1", "2", "3", "--duration", "1", "--initial-approach", "0", "0", "0"],
            "x_axis must be a finite non-zero 3-vector",
        ),
        (["--rates", "1", "2", "3", "--duration", "1", "--json", "--csv"], "not allowed with"),
        (["--csv-in", "/nonexistent/schedule.csv"], "cannot read /nonexistent/schedule.csv"),
    ],
)
def test_bad_input_gives_one_error_line_and_exit_2(capsys, argv, match):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("open_loop: error: ") and match in lines[0]


@pytest.mark.parametrize(
    "text, match",
    [
        ("", "no rows"),
        ("0,1,2\n", "expected 4 finite numbers"),
        ("0,1,2,3\n0,1,2,3\n", "times must increase"),
        ("0.5,1,2,3\n", "the first row must be at time 0"),
        ("0,1,2,3\n1,a,2,3\n", "expected numbers"),
        ("0,1,2,3\n", "the schedule ends at time 0"),
    ],
)
def test_bad_schedules_are_reported(capsys, tmp_path, text, match):
    schedule = tmp_path / "bad.csv"
    schedule.write_text(text)
    assert main(["--csv-in", str(schedule)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and match in err
