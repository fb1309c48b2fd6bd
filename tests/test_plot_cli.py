"""``nfgrip plot surface`` and ``nfgrip plot sets``: every shipped rule base, formats, axes, errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.errors import InputError
from nfgrip_cli.report.rulebase_plots import axis_label, literal, surface_inputs
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec
from tests.test_cli import SHIPPED, assert_user_error, run

pytest.importorskip("matplotlib")
import matplotlib.image  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def net(name: str):  # type: ignore[no-untyped-def]
    return network_from_spec(load_spec(resolve(name, "rulebases")).spec)


@pytest.mark.slow
@pytest.mark.parametrize("what", ["surface", "sets"])
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_rulebase_renders(path: Path, what: str, tmp_path: Path) -> None:
    out = tmp_path / f"{what}.png"
    result = run("plot", what, path.stem, "--out", out)
    assert result.exit_code == 0, result.stderr
    data = out.read_bytes()
    assert data.startswith(PNG)
    img = matplotlib.image.imread(out)
    assert img.shape[0] >= 300 and img.shape[1] >= 400
    assert img[..., :3].std() > 0.05  # something is drawn, not a blank canvas


@pytest.mark.slow
def test_formats_follow_the_suffix(tmp_path: Path) -> None:
    assert run("plot", "surface", "table-5.3", "--out", tmp_path / "s.svg").exit_code == 0
    assert (tmp_path / "s.svg").read_text().lstrip().startswith("<?xml")
    assert run("plot", "sets", "table-5.3", "--out", tmp_path / "s.pdf").exit_code == 0
    assert (tmp_path / "s.pdf").read_bytes().startswith(b"%PDF")
    for bad in ("s.jpg", "s", "s.PNG.txt"):
        r = run("plot", "sets", "table-5.3", "--out", tmp_path / bad)
        assert_user_error(r, "name the format with the suffix: .png, .svg, .pdf")
        assert not (tmp_path / bad).exists()


def test_same_rulebase_same_bytes(tmp_path: Path) -> None:
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for p in (a, b):
        assert run("plot", "surface", "table-5.1-supervised", "--out", p).exit_code == 0
    assert a.read_bytes() == b.read_bytes()


def test_surface_axes_and_fixed_inputs() -> None:
    t53 = net("table-5.3")
    assert surface_inputs(t53, None, None, {}) == ("slip", "force", {"acceleration": 0.0})  # middle of [-20, 20]
    assert surface_inputs(t53, "force", "acceleration", {"slip": 30}) == ("force", "acceleration", {"slip": 30.0})
    assert surface_inputs(t53, None, "slip", {}) == ("force", "slip", {"acceleration": 0.0})
    assert surface_inputs(net("table-5.5"), None, None, {}) == ("acceleration", None, {})
    with pytest.raises(InputError, match="its surface is a curve"):
        surface_inputs(net("table-5.5"), None, "acceleration", {})
    with pytest.raises(InputError, match="both slip"):
        surface_inputs(t53, "slip", "slip", {})


def test_labels_carry_units_and_text_is_literal() -> None:
    assert axis_label("acceleration", "m/s^2") == "acceleration (m/s²)"
    assert axis_label("increase", "%") == "increase (%)"
    assert literal("cost $5 and $6_a") == r"cost \$5 and \$6_a"  # no mathtext


def test_rulebase_with_dollar_in_its_name(tmp_path: Path) -> None:
    src = (resolve("table-5.1-supervised", "rulebases")).read_text()
    p = tmp_path / "odd.yaml"
    p.write_text(src.replace("name: table-5.1-supervised", "name: 'price $5 ^ x_1 $'", 1))
    for what in ("surface", "sets"):
        result = run("plot", what, p, "--out", tmp_path / f"{what}.png")
        assert result.exit_code == 0, result.stderr


def test_bad_plot_options(tmp_path: Path) -> None:
    out = tmp_path / "x.png"
    assert_user_error(run("plot", "surface", "table-5.3", "--x", "speed", "--out", out), "--x speed", "inputs: slip")
    assert_user_error(run("plot", "surface", "table-5.3", "--at", "slip=abc", "--out", out), "not a number")
    assert_user_error(run("plot", "surface", "table-5.3", "--at", "slip", "--out", out), "NAME=VALUE")
    assert_user_error(run("plot", "surface", "table-5.3", "--at", "slip=1", "--out", out), "is an axis")
    assert_user_error(run("plot", "surface", "table-5.5", "--y", "force", "--out", out), "--y force")
    assert_user_error(run("plot", "sets", "nosuch", "--out", out), "no shipped rulebase")
    assert_user_error(run("plot", "sets", "table-5.3", "--out", tmp_path / "no" / "x.png"), "does not exist")
    assert not out.exists()


@pytest.mark.slow
def test_shell_completion_is_on() -> None:
    import os
    import shutil
    import subprocess
    import sys

    assert "--install-completion" in run("--help").stdout
    exe = shutil.which("nfgrip", path=str(Path(sys.executable).parent)) or shutil.which("nfgrip")
    if exe is None:
        pytest.skip("the nfgrip script is not installed next to this Python")
    env = {**os.environ, "_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION": "1"}  # name the shell, not detect it
    for shell, marker in (
        ("bash", "_nfgrip_completion"),
        ("zsh", "#compdef nfgrip"),
        ("fish", "complete --command nfgrip"),
    ):
        done = subprocess.run([exe, "--show-completion", shell], capture_output=True, text=True, env=env, timeout=60)
        assert done.returncode == 0, done.stderr
        assert marker in done.stdout, done.stdout
