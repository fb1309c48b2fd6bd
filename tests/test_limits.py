"""Bounded work on any input: every limit of the Limits page (docs/limits.md), refused with a clear message.

Inputs that used to hang or exhaust memory run in a child process capped at 1 GiB and 15 s
(``tests/capped.py``), so a regression fails the test instead of taking the machine down.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from capped import run_capped

from nfgrip_cli.errors import SpecError
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.loader import MAX_ALIAS_NODES, MAX_DEPTH, MAX_FILE_BYTES, MAX_NODES

HERE = Path(__file__).resolve().parent
MALFORMED = HERE / "malformed"


def load_error(path: Path) -> SpecError:
    with pytest.raises(SpecError) as info:
        load_spec(path)
    return info.value


# --------------------------------------------------------------------------- YAML loader budgets
def test_alias_bomb_is_refused_quickly_in_bounded_memory(tmp_path: Path) -> None:
    # nine levels of nine-fold aliases: 9**9 = 387 million nodes if expanded
    lines = ["kind: rulebase", "name: bomb", "l0: &l0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 10)]
    f = tmp_path / "bomb.yaml"
    f.write_text("\n".join(lines) + "\n")
    assert f.stat().st_size < 600
    r = run_capped("validate", f)
    assert r.returncode == 2, r.stderr
    assert f"{f}:7: aliases expand to more than {MAX_ALIAS_NODES:,} nodes" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_few_aliases_are_fine(tmp_path: Path) -> None:
    f = tmp_path / "rb.yaml"
    f.write_text(
        "kind: rulebase\nname: a\n"
        "inputs:\n  - {name: slip, range: [0, 80], sets: &s [Z, S, L]}\n  - {name: force, range: [0, 9], sets: *s}\n"
        "output: {name: v, sets: {Z: 0, S: 1, L: 2}}\nrules: [{if: {slip: Z, force: Z}, then: {Z: 1}}]\n"
    )
    spec = load_spec(f).spec
    assert spec.inputs[1].set_names() == ["Z", "S", "L"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "shape",
    ["flow-list", "flow-map", "block-map", "block-list"],
)
def test_deep_nesting_is_refused_with_its_line(tmp_path: Path, shape: str) -> None:
    n = 10_000
    if shape == "flow-list":
        body = "x: " + "[" * n + "]" * n + "\n"
    elif shape == "flow-map":
        body = "x: " + "{a: " * n + "1" + "}" * n + "\n"
    elif shape == "block-map":
        body = "".join(" " * i + f"k{i}:\n" for i in range(800)) + " " * 800 + "v\n"
    else:
        body = "x:\n" + "".join(" " * i + "-\n" for i in range(800)) + " " * 800 + "v\n"
    f = tmp_path / "deep.yaml"
    f.write_text("kind: rulebase\n" + body)
    err = load_error(f)
    assert len(err.problems) == 1 and err.problems[0].line is not None
    assert f"nested deeper than {MAX_DEPTH} levels" in str(err)
    r = run_capped("validate", f)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "nested deeper" in r.stderr


def test_nesting_at_the_limit_is_read(tmp_path: Path) -> None:
    f = tmp_path / "ok.yaml"
    f.write_text("kind: rulebase\nx: " + "[" * (MAX_DEPTH - 2) + "]" * (MAX_DEPTH - 2) + "\n")
    err = load_error(f)  # it parses; what is wrong is the content, not the nesting
    assert "nested deeper" not in str(err) and "unknown key 'x'" in str(err)


@pytest.mark.slow
def test_too_many_nodes(tmp_path: Path) -> None:
    f = tmp_path / "many.yaml"
    f.write_text("kind: rulebase\nx: [" + ",".join(["1"] * (MAX_NODES + 10)) + "]\n")
    assert f.stat().st_size < MAX_FILE_BYTES
    err = load_error(f)
    assert f"more than {MAX_NODES:,} YAML nodes" in str(err) and err.problems[0].line == 2


def test_file_size_limit_and_endless_device(tmp_path: Path) -> None:
    f = tmp_path / "big.yaml"
    f.write_text("kind: rulebase\n" + "# padding\n" * (MAX_FILE_BYTES // 10 + 1))
    assert "larger than 2 MiB" in str(load_error(f))
    r = run_capped("validate", "/dev/zero")  # an endless device: refused before reading, not read
    assert r.returncode == 2 and "/dev/zero: is a character device, not a regular file" in r.stderr


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("kind: rulebase\nname: 2021-13-01\n", "cannot read '2021-13-01'"),
        ("kind: rulebase\nname: " + "9" * 5000 + "\n", "Exceeds the limit (4300 digits)"),
    ],
    ids=["bad-date", "huge-integer"],
)
def test_values_the_constructor_cannot_build(tmp_path: Path, text: str, fragment: str) -> None:
    f = tmp_path / "v.yaml"
    f.write_text(text)
    err = load_error(f)
    assert err.problems[0].line == 2 and fragment in str(err)


# --------------------------------------------------------------------------- numbers: strict, finite, in range
def test_exponent_without_a_dot_is_a_number_and_an_integer_is_a_float(tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("kind: scenario\nname: s\nduration_s: 1e1\nobject: {mass_kg: 1}\nliftoff_s: 5E-1\n")
    spec = load_spec(f).spec
    assert (spec.duration_s, spec.object.mass_kg, spec.liftoff_s) == (10.0, 1.0, 0.5)
    assert isinstance(spec.object.mass_kg, float)


SIM_CRASHERS = {
    "duration": ("duration_s: 1e308\n", "duration_s: Input should be less than or equal to 600"),
    "mass": ("object: {mass_kg: 1e308}\n", "object.mass_kg: Input should be less than or equal to 10"),
    "noise": ("faults: [{sensor: force, kind: noise, value: -0.0}]\n", "faults[0].value: noise standard deviation"),
    "period": ("control_period_s: .inf\n", "control_period_s: Input should be a finite number"),
    "long": ("duration_s: 1e6\n", "duration_s: Input should be less than or equal to 600"),
}


@pytest.mark.parametrize("case", sorted(SIM_CRASHERS))
def test_values_that_crashed_simulate_are_refused_at_load_time(tmp_path: Path, case: str) -> None:
    from test_cli import assert_user_error, run

    body, message = SIM_CRASHERS[case]
    f = tmp_path / "s.yaml"
    f.write_text("kind: scenario\nname: s\n" + body)
    assert_user_error(run("validate", f), f"{f}:3: {message}")
    assert_user_error(run("simulate", "-s", f), f"{f}:3: {message}")


@pytest.mark.slow
def test_grid_limit_refuses_a_small_file_with_a_huge_grid(tmp_path: Path) -> None:
    inputs = "".join(f"  - {{name: x{i}, range: [0, 1], sets: [A, B, C, D, E]}}\n" for i in range(12))
    f = tmp_path / "grid.yaml"
    f.write_text(f"kind: rulebase\nname: grid\ninputs:\n{inputs}output: {{name: v, sets: {{Z: 0, L: 1}}}}\n")
    assert f.stat().st_size < 1000
    for args in (("validate", f), ("eval", f, "-i", "x0=0")):
        r = run_capped(*args)
        assert r.returncode == 2, r.stderr
        assert f"{f}:3: inputs: 244,140,625 antecedents" in r.stderr and "above the limit of 100,000" in r.stderr


def test_grid_at_the_limit_is_accepted(tmp_path: Path) -> None:
    from nfgrip_cli.specs.rulebase import MAX_POSSIBLE_RULES

    # 10 x 10 x 10 antecedents x 100 output sets = 100,000 possible rules
    sets = ", ".join(f"S{j}" for j in range(10))
    inputs = "".join(f"  - {{name: x{i}, range: [0, 1], sets: [{sets}]}}\n" for i in range(3))
    outs = ", ".join(f"O{k}: {k}" for k in range(100))
    f = tmp_path / "grid.yaml"
    rule = "rules: [{if: {x0: S0, x1: S0, x2: S0}, then: {O0: 1}}]\n"
    f.write_text(f"kind: rulebase\nname: grid\ninputs:\n{inputs}output: {{name: v, sets: {{{outs}}}}}\n{rule}")
    assert load_spec(f).spec.n_possible_rules() == MAX_POSSIBLE_RULES
    f.write_text(f.read_text().replace("O99: 99", "O99: 99, O100: 100"))
    assert "101,000 possible rules, above the limit" in str(load_error(f))


def test_infinite_output_width_is_refused_by_eval() -> None:
    from test_cli import assert_user_error, run

    bad = MALFORMED / "infinite-output-width.yaml"
    assert_user_error(run("eval", bad, "-i", "slip=1"), f"{bad}:11: output.sets.Z.width: Input should be a finite")


def test_record_mass_flag_names_the_flag(tmp_path: Path) -> None:
    from test_cli import assert_user_error, run

    out = tmp_path / "d.csv"
    for m in ("inf", "nan", "0", "1e9"):
        assert_user_error(run("data", "record", "--mass", m, "--out", out), f"--mass {float(m)}", "(0, 10] kg")
    assert not out.exists()


@pytest.mark.parametrize(
    ("flags", "fragment"),
    [
        (["--eta", "inf"], "--eta: Input should be a finite number"),
        (["--target-mse", "1e308"], "--target-mse: Input should be less than or equal to 100"),
        (["--momentum", "nan"], "--momentum: Input should be a finite number"),
    ],
)
def test_train_flags_out_of_range(tmp_path: Path, flags: list[str], fragment: str) -> None:
    from test_cli import assert_user_error, run

    out = tmp_path / "o.yaml"
    assert_user_error(run("train", "--out", out, *flags), fragment)
    assert not out.exists()


# --------------------------------------------------------------------------- simulate: runs x steps in memory
@pytest.mark.slow
@pytest.mark.parametrize("seeds", ["100000", "1000000"])
def test_many_seeds_are_refused_with_the_numbers(seeds: str) -> None:
    r = run_capped("simulate", "--seeds", seeds)
    assert r.returncode == 2, r.stderr
    n = int(seeds)
    assert f"--seeds {n}: {n:,} runs x 618 control steps" in r.stderr
    assert "above the limit of 4,000,000 held in memory; use at most --seeds 6472" in r.stderr


def test_seed_cap_counts_every_scenario_and_rule_base() -> None:
    from test_cli import assert_user_error, run

    # 3000 x 618 is allowed for one pair; two rule bases x two scenarios is four times that
    assert_user_error(
        run(
            "simulate",
            "--seeds",
            "3000",
            "-r",
            "table-5.1-supervised",
            "-r",
            "table-5.2",
            "-s",
            "standard",
            "-s",
            "sensor-failure",
        ),
        "3,000 runs x 2,648 control steps",  # (618 + 706) x 2: standard 10.5 s, sensor-failure 12 s
    )


def test_too_many_control_steps(tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("kind: scenario\nname: s\nduration_s: 300\ncontrol_period_s: 0.001\n")
    assert "300,000 control steps, above the limit of 200,000" in str(load_error(f))


def test_training_data_times_antecedents_is_bounded(tmp_path: Path) -> None:
    from test_cli import assert_user_error, run

    sets = ", ".join(f"S{j}" for j in range(50))
    rb = tmp_path / "wide.yaml"
    rb.write_text(
        "kind: rulebase\nname: wide\ninputs:\n"
        f"  - {{name: slip, unit: mm/s, range: [0, 80], sets: [{sets}]}}\n"
        f"  - {{name: force, unit: mN, range: [0, 2500], sets: [{sets}]}}\n"
        "output: {name: voltage, unit: V, sets: {Z: 0, L: 4}}\nrules: [{if: {slip: S0, force: S0}, then: {L: 1}}]\n"
    )
    data = tmp_path / "d.csv"
    data.write_text("slip [mm/s],force [mN],voltage [V]\n" + "1,2,3\n" * 8001)
    out = tmp_path / "o.yaml"
    assert_user_error(
        run("train", "--init", rb, "--data", data, "--out", out),
        "8,001 rows x 2,500 antecedents = 20,002,500 firing strengths, above the limit of 20,000,000",
    )
    assert not out.exists()


# --------------------------------------------------------------------------- CSV input
@pytest.mark.slow
def test_eval_csv_from_an_endless_device_is_refused() -> None:
    r = run_capped("eval", "table-5.1-supervised", "--csv", "/dev/zero")
    assert r.returncode == 2, r.stderr
    assert "/dev/zero: is a character device, not a regular CSV file" in r.stderr


@pytest.mark.slow
def test_csv_with_100000_columns_is_refused_quickly(tmp_path: Path) -> None:
    import time

    f = tmp_path / "wide.csv"
    n = 100_000
    f.write_text(",".join(f"c{i}" for i in range(n)) + ",slip,force\n" + ",".join(["1"] * (n + 2)) + "\n")
    t0 = time.perf_counter()
    r = run_capped("eval", "table-5.1-supervised", "--csv", f)
    assert time.perf_counter() - t0 < 10
    assert r.returncode == 2 and f"{f}:1: 100,002 cells, above the limit of 1,000" in r.stderr


def test_csv_header_check_is_linear_in_the_columns(tmp_path: Path) -> None:
    import time

    from nfgrip_cli.errors import DataError
    from nfgrip_cli.tabular import MAX_CSV_COLUMNS, read_csv

    f = tmp_path / "w.csv"
    names = [f"c{i}" for i in range(MAX_CSV_COLUMNS - 1)] + ["c7"]  # one duplicate, at the end
    f.write_text(",".join(names) + "\n" + ",".join(["1"] * MAX_CSV_COLUMNS) + "\n")
    t0 = time.perf_counter()
    with pytest.raises(DataError, match="column 'c7' appears more than once"):
        read_csv(f)
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ("slip\n" + "1\n" * 1_002, "more than 1,000 data rows, the limit"),
        ("slip,force," + ",".join(f"c{i}" for i in range(998)) + "\n" + ("1," * 1000)[:-1] + "\n" * 1, None),
        ("slip,force,c\n" + "1,2,3\n" * 700, "more than 2,000 cells, the limit"),
    ],
    ids=["rows", "columns-at-the-limit", "cells"],
)
def test_csv_row_and_cell_limits(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, body: str, fragment: str | None
) -> None:
    import nfgrip_cli.tabular as tabular
    from nfgrip_cli.errors import DataError
    from nfgrip_cli.tabular import read_csv

    monkeypatch.setattr(tabular, "MAX_CSV_ROWS", 1000)  # the same code path as 1,000,000, in less time
    monkeypatch.setattr(tabular, "MAX_CSV_CELLS", 2000)
    f = tmp_path / "d.csv"
    f.write_text(body)
    if fragment is None:
        assert len(read_csv(f, required=("slip", "force")).header) == 1000
    else:
        with pytest.raises(DataError, match=fragment):
            read_csv(f)


# --------------------------------------------------------------------------- the whole corpus under the caps
@pytest.mark.slow
def test_every_corpus_file_under_one_gib_and_fifteen_seconds() -> None:
    corpus = sorted(MALFORMED.glob("*.yaml"))
    shipped = sorted((HERE.parent / "rulebases").glob("*.yaml")) + sorted((HERE.parent / "scenarios").glob("*.yaml"))
    r = run_capped("validate", *corpus, *shipped)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout
    assert f"{len(shipped)} of {len(corpus) + len(shipped)} file(s) valid" in r.stdout
    for f in corpus:
        assert str(f) in r.stderr, f


def test_record_trial_counts_are_bounded(tmp_path: Path) -> None:
    from test_cli import run

    out = tmp_path / "d.csv"
    for flags in (["--trials", "1001"], ["--max-attempts", "100001"]):
        r = run("data", "record", "--out", out, *flags)
        assert r.exit_code == 2 and "less than or equal to" in r.stderr, r.stderr
    assert not out.exists()


def test_sets_and_inputs_per_rule_base_are_bounded(tmp_path: Path) -> None:
    f = tmp_path / "rb.yaml"
    sets = ", ".join(f"S{i}" for i in range(1001))
    f.write_text(
        f"kind: rulebase\nname: s\ninputs:\n  - {{name: x, range: [0, 1], sets: [{sets}]}}\n"
        "output: {name: v, sets: {Z: 0}}\n"
    )
    assert "inputs[0].sets: List should have at most 1000 items" in str(load_error(f))
    inputs = "".join(f"  - {{name: x{i}, range: [0, 1], sets: [A]}}\n" for i in range(17))
    f.write_text(f"kind: rulebase\nname: s\ninputs:\n{inputs}output: {{name: v, sets: {{Z: 0}}}}\n")
    assert "inputs: List should have at most 16 items" in str(load_error(f))


@pytest.mark.slow
def test_simulate_with_a_thousand_sets_finishes(tmp_path: Path) -> None:
    sets = ", ".join(f"S{i}" for i in range(1000))
    f = tmp_path / "rb.yaml"
    f.write_text(
        f"kind: rulebase\nname: s\ninputs:\n  - {{name: slip, range: [0, 80], sets: [{sets}]}}\n"
        "output: {name: voltage, unit: V, sets: {Z: 0, L: 5}}\nrules: [{if: {slip: S0}, then: {L: 1}}]\n"
    )
    r = run_capped("simulate", "-r", f, "-s", "hold")
    assert r.returncode == 0, r.stderr


def test_eval_csv_rows_times_antecedents_is_bounded(tmp_path: Path) -> None:
    from test_cli import assert_user_error, run

    sets = ", ".join(f"S{i}" for i in range(1000))
    rb = tmp_path / "rb.yaml"
    rb.write_text(
        f"kind: rulebase\nname: w\ninputs:\n  - {{name: slip, range: [0, 80], sets: [{sets}]}}\n"
        "  - {name: force, range: [0, 2500], sets: [A, B, C]}\noutput: {name: voltage, sets: {Z: 0, L: 5}}\n"
        "rules: [{if: {slip: S0, force: A}, then: {L: 1}}]\n"
    )
    data = tmp_path / "in.csv"
    data.write_text("slip,force\n" + "1,2\n" * 66_667)
    out = tmp_path / "out.csv"
    assert_user_error(
        run("eval", rb, "--csv", data, "--out", out),
        "66,667 rows x 3,000 antecedents = 200,001,000 firing strengths, above the limit of 200,000,000",
    )
    assert not out.exists()


# --------------------------------------------------------------------------- sweep: values, setups, seeds, runs x steps
def _sweep(tmp_path: Path, params: str, extra: str = "", scenario: str = "") -> Path:
    f = tmp_path / "sw.yaml"
    f.write_text(
        "kind: sweep\nname: sw\n" + (f"scenario: {scenario}\n" if scenario else "")
        + "controllers: [table-5.1-supervised, table-5.2]\nparameters:\n" + params + extra + "metrics: [held]\n"
    )  # fmt: skip
    return f


MASS = "  - path: object.mass_kg\n    values: {from: 0.05, to: 0.2, steps: STEPS}\n"
MU = "  - path: object.mu_kinetic\n    values: {from: 0.3, to: 0.5, steps: STEPS}\n"
WIDTH = "  - path: object.width_mm\n    values: {from: 10, to: 50, steps: STEPS}\n"


@pytest.mark.parametrize(
    ("params", "extra", "where", "message"),
    [
        (MASS.replace("STEPS", "1000000000"), "", "6: parameters[0].values.steps",
         "Input should be less than or equal to 1000 (got 1000000000)"),
        ((MASS + MU + WIDTH).replace("STEPS", "1000"), "", "4: parameters",
         "1,000 x 1,000 x 1,000 values = 1,000,000,000 combinations (setups), above the limit of 10,000"),
        ("  - path: object.mass_kg\n    values: [" + ", ".join(f"0.{i:04d}1" for i in range(1001)) + "]\n", "",
         "6: parameters[0].values", "1,001 values, above the limit of 1,000"),
        (MASS.replace("STEPS", "5"), "seeds: 1000000000000\n", "7: seeds",
         "Input should be less than or equal to 10000 (got 1000000000000)"),
        ((MASS + MU).replace("STEPS", "50"), "seeds: 3\n", "9: seeds",
         "2,500 setups x 2 controllers x 3 seeds: 9,270,000 control steps in all, above the limit of 4,000,000; "
         "use at most 1 seed"),
        (MASS.replace("STEPS", "50") + MU.replace("STEPS", "80"), "", "4: parameters",
         "4,000 setups x 2 controllers x 1 seeds: 4,944,000 control steps in all, above the limit of 4,000,000; "
         "vary fewer values, use fewer controllers or a shorter scenario"),
    ],
)  # fmt: skip
def test_sweep_work_is_bounded_before_any_run(
    tmp_path: Path, params: str, extra: str, where: str, message: str
) -> None:
    f = _sweep(tmp_path, params, extra)
    out = tmp_path / "out.csv"
    r = run_capped("sweep", f, "--jobs", "1", "--out", out)
    assert r.returncode == 2, r.stderr
    assert f"{f}:{where}: {message}" in r.stderr, r.stderr
    assert not out.exists()


def test_sweep_runs_are_bounded_however_short_the_scenario(tmp_path: Path) -> None:
    (tmp_path / "short.yaml").write_text("kind: scenario\nname: short\nduration_s: 0.017\nliftoff_s: 0\n")
    f = _sweep(tmp_path, (MASS + MU).replace("STEPS", "100"), "seeds: 6\n", scenario="short.yaml")
    r = run_capped("sweep", f, "--jobs", "1")
    assert r.returncode == 2, r.stderr
    assert (
        f"{f}:10: seeds: 10,000 setups x 2 controllers x 6 seeds = 120,000 runs, above the limit of 100,000; "
        "use at most 5 seeds" in r.stderr
    ), r.stderr


@pytest.mark.parametrize(
    ("seeds", "message"),
    [
        ("100000", "--seeds 100,000: above the limit of 10,000 seeds per setup and controller"),
        ("1000000000000", "--seeds 1,000,000,000,000: above the limit of 10,000"),
        ("300", "--seeds 300: 25 setups x 2 controllers x 300 seeds: 9,270,000 control steps in all, above the "
         "limit of 4,000,000; use at most 129 seeds"),
    ],
)  # fmt: skip
def test_sweep_seeds_flag_is_bounded(seeds: str, message: str) -> None:
    r = run_capped("sweep", "friction-mass", "--jobs", "1", "--seeds", seeds)
    assert r.returncode == 2, r.stderr
    assert f"error: {message}" in r.stderr, r.stderr


def test_simulate_runs_are_bounded_however_short_the_scenario(tmp_path: Path) -> None:
    s = tmp_path / "short.yaml"
    s.write_text("kind: scenario\nname: short\nduration_s: 0.017\nliftoff_s: 0\n")  # one control step
    r = run_capped("simulate", "-s", s, "-r", "table-5.1-supervised", "-r", "table-5.2", "--seeds", "60000")
    assert r.returncode == 2, r.stderr
    assert (
        "--seeds 60000: 60,000 seeds x 2 scenario-controller pairs = 120,000 runs, above the limit of 100,000; "
        "use at most --seeds 50000" in r.stderr
    ), r.stderr
