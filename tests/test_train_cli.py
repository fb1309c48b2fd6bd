"""`nfgrip data record` and `nfgrip train` end to end through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.cli import app
from nfgrip_cli.learn.confidences import from_scratch
from nfgrip_cli.learn.supervised import SupervisedParams, train_supervised
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec

runner = CliRunner()


def _record(tmp: Path, name: str, seed: int = 3, trials: int = 3) -> Path:
    out = tmp / name
    r = runner.invoke(app, ["data", "record", "--seed", str(seed), "--trials", str(trials), "--out", str(out)])
    assert r.exit_code == 0, r.output
    return out


@pytest.mark.slow
def test_record_then_train_is_reproducible_and_usable(tmp_path: Path) -> None:
    demos = _record(tmp_path, "demos.csv")
    again = _record(tmp_path, "demos2.csv")
    assert demos.read_bytes() == again.read_bytes()
    other = _record(tmp_path, "demos3.csv", seed=4)
    assert other.read_bytes() != demos.read_bytes()
    header = [ln for ln in demos.read_text().splitlines() if not ln.startswith("#")][0]
    assert header == "trial,t [s],slip [mm/s],force [mN],acceleration [m/s^2],voltage [V]"
    before = demos.read_bytes()

    outs = []
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        out = tmp_path / sub / "learned.yaml"
        r = runner.invoke(
            app, ["train", "--data", str(demos), "--out", str(out), "--history", str(tmp_path / sub / "h.csv")]
        )
        assert r.exit_code == 0, r.output
        outs.append(out)
    assert outs[0].read_bytes() == outs[1].read_bytes()  # same seed, same data: byte-identical
    assert demos.read_bytes() == before  # the data file is never modified
    doc = yaml.safe_load(outs[0].read_text())
    prov = doc["provenance"]
    assert prov["method"] == "supervised" and len(prov["data_sha256"]) == 64
    assert prov["hyperparameters"]["eta"] == 0.5 and prov["hyperparameters"]["momentum"] == 0.5
    hist = (tmp_path / "a" / "h.csv").read_text().splitlines()
    assert hist[0] == "epoch,mse [V^2]" and len(hist) - 1 == prov["epochs"]
    # the learned file works with every other command
    for args in (
        ["validate", str(outs[0])],
        ["table", "export", str(outs[0]), "table-5.1-supervised"],
        ["eval", str(outs[0]), "-i", "slip=80", "-i", "force=0"],
        ["export", "fll", str(outs[0])],
    ):
        r = runner.invoke(app, args)
        assert r.exit_code == 0, (args, r.output)
    r = runner.invoke(app, ["simulate", "-r", str(outs[0]), "-s", "hold", "--json"])
    assert r.exit_code == 0, r.output


@pytest.mark.slow
def test_fifteen_demonstrations_train_a_controller_that_holds_the_heaviest_can(tmp_path: Path) -> None:
    """The chapter's condition (i) end to end: 15 kept trials, from scratch, 0.2 V^2, then hold 210 g."""
    demos = _record(tmp_path, "demos.csv", trials=15)
    out = tmp_path / "learned.yaml"
    r = runner.invoke(app, ["train", "--data", str(demos), "--out", str(out)])
    assert r.exit_code == 0, r.output
    prov = yaml.safe_load(out.read_text())["provenance"]
    assert prov["converged"] is True and prov["final_mse_v2"] <= 0.2 and prov["from_scratch"] is True
    r = runner.invoke(app, ["simulate", "-r", str(out), "-s", "can-210g", "-s", "can-50g", "--json"])
    assert r.exit_code == 0, r.output
    results = json.loads(r.stdout)
    assert [(x["scenario"], x["outcome"]) for x in results] == [("can-210g", "held"), ("can-50g", "held")]


def test_train_refuses_bad_data_and_writes_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("trial,t [s],slip [mm/s],force [mN],voltage [V]\n0,0.0,1.0,abc,2.0\n")
    out = tmp_path / "out.yaml"
    r = runner.invoke(app, ["train", "--data", str(bad), "--out", str(out)])
    assert r.exit_code == 2
    assert f"{bad}:2" in r.stderr and "force" in r.stderr and "Traceback" not in r.output
    assert not out.exists()
    bad.write_text("trial,t [s],slip [mm/s],force [mN],voltage [V]\n0,0.0,1.0,9000,2.0\n")
    r = runner.invoke(app, ["train", "--data", str(bad), "--out", str(out)])
    assert r.exit_code == 2 and "outside the range" in r.stderr and not out.exists()
    bad.write_text("slip,force\n1,2\n")
    r = runner.invoke(app, ["train", "--data", str(bad), "--out", str(out)])
    assert r.exit_code == 2 and "missing column" in r.stderr and not out.exists()
    r = runner.invoke(app, ["train", "--data", str(bad), "--out", str(bad)])
    assert r.exit_code == 2 and bad.read_text() == "slip,force\n1,2\n"


def test_adaptive_step_never_raises_the_error(tmp_path: Path) -> None:
    demos = _record(tmp_path, "demos.csv")
    spec = load_spec("rulebases/table-5.1-supervised.yaml").spec
    net = from_scratch(network_from_spec(spec))
    rows = [ln.split(",") for ln in demos.read_text().splitlines()[2:]]
    X = np.array([[float(r[2]), float(r[3])] for r in rows])
    y = np.array([float(r[5]) for r in rows])
    res = train_supervised(net, X, y, SupervisedParams(max_epochs=200, target_mse=0.0))
    assert np.all(np.diff(res.history) <= 1e-12)
    fixed = train_supervised(net, X, y, SupervisedParams(max_epochs=200, target_mse=0.0, adaptive=False))
    assert res.final_mse <= fixed.final_mse


def test_training_file_paths_are_relative_to_it_and_flags_override(tmp_path: Path, monkeypatch) -> None:
    cfg_dir = tmp_path / "cfg"
    cfg_dir.mkdir()
    _record(cfg_dir, "demos.csv")
    cfg = cfg_dir / "train.yaml"
    cfg.write_text(
        "kind: training\nname: t\ninit: table-5.1-supervised\ndata: demos.csv\n"
        "supervised: {max_epochs: 7, target_mse: 0.01}\nseed: 5\n"
    )
    r = runner.invoke(app, ["validate", str(cfg)])
    assert r.exit_code == 0, r.output
    monkeypatch.chdir(tmp_path)  # the data path must resolve against the file, not the working directory
    out = tmp_path / "learned.yaml"
    r = runner.invoke(app, ["train", "--config", str(cfg), "--out", str(out), "--max-epochs", "3"])
    assert r.exit_code == 0, r.output
    prov = yaml.safe_load(out.read_text())["provenance"]
    assert prov["epochs"] == 3 and prov["seed"] == 5 and prov["data"].endswith("demos.csv")
    assert prov["hyperparameters"]["target_mse"] == 0.01
    assert prov["hyperparameters"]["projection"] == "simplex" and prov["hyperparameters"]["adaptive"] is True


def test_bad_hyperparameter_flags_exit_2_and_write_nothing(tmp_path: Path) -> None:
    demos = _record(tmp_path, "demos.csv")
    out = tmp_path / "out.yaml"
    for flags, text in ((["--eta", "-1"], "--eta"), (["--mode", "sideways"], "--mode")):
        r = runner.invoke(app, ["train", "--data", str(demos), "--out", str(out), *flags])
        assert r.exit_code == 2, r.output
        assert text in r.stderr and "Traceback" not in r.output
        assert not out.exists()


@pytest.mark.slow
def test_reinforcement_through_the_cli_is_reproducible_resumable_and_logged(tmp_path: Path) -> None:
    args = [
        "train",
        "--method",
        "reinforcement",
        "--init",
        "table-5.1-supervised",
        "--scenario",
        "sensor-failure",
        "--seed",
        "2",
    ]
    full, again, part, rest = (tmp_path / n for n in ("full.yaml", "again.yaml", "part.yaml", "rest.yaml"))
    log, ckpt = tmp_path / "log.csv", tmp_path / "ckpt.npz"
    r = runner.invoke(app, [*args, "--interactions", "3", "--out", str(full), "--log", str(log)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, [*args, "--interactions", "3", "--out", str(again)])
    assert r.exit_code == 0, r.output
    strip = lambda p: [ln for ln in p.read_text().splitlines() if "name:" not in ln]  # noqa: E731
    assert strip(full) == strip(again)
    rows = log.read_text().splitlines()
    assert rows[0].startswith("interaction,held,failures") and len(rows) == 4
    # two interactions with a checkpoint, then the third resumed: the same learned file
    r = runner.invoke(app, [*args, "--interactions", "2", "--out", str(part), "--checkpoint", str(ckpt)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, [*args, "--interactions", "3", "--out", str(rest), "--resume", str(ckpt)])
    assert r.exit_code == 0, r.output
    assert strip(rest) == strip(full)
    prov = yaml.safe_load(full.read_text())["provenance"]
    assert prov["method"] == "reinforcement" and prov["interactions"] == 3 and len(prov["held_per_interaction"]) == 3
    assert prov["hyperparameters"]["gamma"] == 0.47  # the chapter's constants are the defaults
    # a checkpoint of another configuration is refused, and so are flags of the other method
    r = runner.invoke(
        app, [*args, "--seed", "3", "--interactions", "3", "--out", str(tmp_path / "x.yaml"), "--resume", str(ckpt)]
    )
    assert r.exit_code == 2 and "another configuration" in r.output
    r = runner.invoke(app, ["train", "--out", str(tmp_path / "y.yaml"), "--log", str(log)])
    assert r.exit_code == 2 and "--log is for the on-line methods" in r.output
    assert not (tmp_path / "x.yaml").exists() and not (tmp_path / "y.yaml").exists()


def test_a_hierarchy_trains_on_line_into_three_files_that_run(tmp_path: Path) -> None:
    repo = Path(__file__).resolve().parents[1]
    out = tmp_path / "h.yaml"
    r = runner.invoke(
        app,
        [
            "train",
            "--config",
            str(repo / "training" / "hierarchy-standard.yaml"),
            "--interactions",
            "2",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    assert {p.name for p in tmp_path.iterdir()} == {"h.yaml", "h-a.yaml", "h-b.yaml"}
    doc = yaml.safe_load(out.read_text())
    assert doc["kind"] == "hierarchy" and doc["a"] == "h-a.yaml" and doc["b"] == "h-b.yaml"
    b = yaml.safe_load((tmp_path / "h-b.yaml").read_text())
    assert b["provenance"]["method"] == "reinforcement" and b["provenance"]["init"] == "hierarchy-5.4-5.5"
    sim = runner.invoke(app, ["simulate", "-r", str(out), "-s", "hold", "--json"])
    assert sim.exit_code == 0, sim.output
    # a limiter is not a start for learning (its controller (2) trains apart, not built yet)
    bad = runner.invoke(
        app, ["train", "--method", "reinforcement", "--init", "limiter-5.6", "--out", str(tmp_path / "x.yaml")]
    )
    assert bad.exit_code == 2 and "not a limiter" in bad.output and not (tmp_path / "x.yaml").exists()


def test_eta_sets_the_learner_of_the_method_being_run(tmp_path: Path) -> None:
    out = tmp_path / "rl.yaml"
    r = runner.invoke(
        app, ["train", "--method", "reinforcement", "--interactions", "1", "--eta", "0.3", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    hyper = yaml.safe_load(out.read_text())["provenance"]["hyperparameters"]
    assert hyper["eta"] == 0.3  # the actor's rate, not the supervised block's


def test_a_learner_added_by_its_module_and_a_registry_line_trains_checkpoints_and_resumes(tmp_path: Path) -> None:
    """``critic-only`` (learn/baselines.py, one line in learn/methods.py): GARIC's loop with the actor frozen.
    The critic learns and the SAM explores, the confidences stay the start's; it checkpoints and resumes
    like every on-line method, and the file's schema knows it."""
    from nfgrip_cli.learn.methods import METHODS
    from nfgrip_cli.specs.training import TrainingSpec

    assert "critic-only" in METHODS and "critic-only" in json.dumps(TrainingSpec.model_json_schema())
    args = ["train", "--method", "critic-only", "--init", "table-5.1-supervised", "--scenario", "sensor-failure"]
    whole, part, rest, ckpt = (tmp_path / n for n in ("whole.yaml", "part.yaml", "rest.yaml", "c.npz"))
    r = runner.invoke(app, [*args, "--interactions", "3", "--seed", "1", "--out", str(whole)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, [*args, "--interactions", "2", "--seed", "1", "--out", str(part), "--checkpoint", str(ckpt)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, [*args, "--interactions", "3", "--seed", "1", "--out", str(rest), "--resume", str(ckpt)])
    assert r.exit_code == 0, r.output
    strip = lambda p: [ln for ln in p.read_text().splitlines() if "name:" not in ln]  # noqa: E731
    assert strip(rest) == strip(whole)
    learned = network_from_spec(load_spec(whole, expect="rulebase").spec)
    start = network_from_spec(load_spec(resolve("table-5.1-supervised", "rulebases"), expect="rulebase").spec)
    np.testing.assert_array_equal(learned.weights, start.weights)
    prov = yaml.safe_load(whole.read_text())["provenance"]
    assert prov["method"] == "critic-only" and len(prov["held_per_interaction"]) == 3


@pytest.mark.parametrize("minutes", ["1e308", "inf", "10000.01"])
@pytest.mark.parametrize("method", ["reinforcement", "limiter", "hybrid", "critic-only", "supervised"])
def test_minutes_beyond_the_interactions_limit_are_refused(method: str, minutes: str, tmp_path: Path) -> None:
    if minutes == "10000.01" and method == "limiter":
        minutes = "17500.01"  # its interactions are 10.5 s
    out = tmp_path / "x.yaml"
    r = runner.invoke(app, ["train", "--method", method, "--minutes", minutes, "--out", str(out)])
    assert r.exit_code == 2 and isinstance(r.exception, SystemExit), (r.output, r.exception)
    assert "above the limit of 100,000 interactions" in r.output and r.output.count("\n") == 1
    assert not out.exists()


def test_minutes_at_the_limit_make_the_largest_trial() -> None:
    from nfgrip_cli.specs.flags import TrainFlags, train_spec

    assert train_spec(TrainFlags(method="reinforcement", minutes=10_000)).reinforcement.interactions == 100_000
    assert train_spec(TrainFlags(method="limiter", minutes=17_500)).reinforcement.interactions == 100_000
    assert train_spec(TrainFlags(method="reinforcement", minutes=0.01)).reinforcement.interactions == 1


@pytest.mark.parametrize(
    ("method", "flag"),
    [
        ("reinforcement", ["--data", "demos.csv"]),
        ("reinforcement", ["--from-scratch"]),
        ("reinforcement", ["--target-mse", "0.1"]),
        ("limiter", ["--mode", "online"]),
        ("supervised", ["--scenario", "standard"]),
        ("supervised", ["--interactions", "3"]),
        ("supervised", ["--minutes", "1"]),
    ],
)
def test_a_flag_the_method_does_not_read_is_refused(tmp_path: Path, method: str, flag: list[str]) -> None:
    from tests.test_cli import assert_user_error, run

    out = tmp_path / "out.yaml"
    r = run("train", "--method", method, *flag, "--out", out)
    assert_user_error(r, f"{flag[0]}: --method {method} does not read it")
    assert not out.exists()


def test_divergence_is_flagged_in_the_interaction_it_starts_and_named(tmp_path: Path) -> None:
    """The chapter's constants blow the critic up in interaction 2 of seed 1 (|r̂| about 1e15, the bound of
    a converging critic 377); its values turn non-finite only in interaction 9. The log says "diverged"
    from 2, the summary names 2 and the constants to try."""
    out, log = tmp_path / "rl.yaml", tmp_path / "log.csv"
    r = runner.invoke(
        app,
        ["train", "--method", "reinforcement", "--config", str(resolve("reinforcement-chapter", "training")),
         "--interactions", "3", "--seed", "1", "--out", str(out), "--log", str(log)],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    rows = [ln.split(",") for ln in log.read_text().splitlines()]
    col = rows[0].index("diverged")
    assert [row[col] for row in rows[1:]] == ["no", "yes", "yes"]
    text = " ".join(r.output.split())
    assert "DIVERGED from interaction 2" in text and "bound 377" in text
    assert "training/reinforcement-eligibility.yaml" in text
    prov = yaml.safe_load(out.read_text())["provenance"]
    assert prov["diverged"] is True and prov["diverged_at_interaction"] == 2
    # the interaction where it started survives a checkpoint: resumed, the trial says the same
    ckpt, rest = tmp_path / "c.npz", tmp_path / "rest.yaml"
    base = ["train", "--method", "reinforcement", "--config", str(resolve("reinforcement-chapter", "training")),
            "--seed", "1"]  # fmt: skip
    r = runner.invoke(app, [*base, "--interactions", "2", "--out", str(tmp_path / "p.yaml"), "--checkpoint", str(ckpt)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, [*base, "--interactions", "3", "--out", str(rest), "--resume", str(ckpt)])
    assert r.exit_code == 0, r.output
    assert "DIVERGED from interaction 2" in " ".join(r.output.split())
    assert yaml.safe_load(rest.read_text())["provenance"]["diverged_at_interaction"] == 2


def test_the_divergence_bound_follows_the_reward_and_the_discount() -> None:
    from nfgrip_cli.learn.online import divergence
    from nfgrip_cli.learn.online.reward import SlipReward

    R = divergence.reward_bound(SlipReward(0.017), np.array([0.5, 25.0, np.nan]))
    assert R.tolist() == [10.0, 25.0, 10.0]  # the failure reward, or a larger reward seen
    rhat_bound, reach_bound = divergence.bounds(np.array([10.0]), 0.47)
    assert rhat_bound[0] == pytest.approx(10 * (10 + 1.47 * 10 / 0.53)) and reach_bound[0] == pytest.approx(100 / 0.53)
    b, c = np.array([[1.0, -2.0], [100.0, 100.0]]), np.array([[3.0], [1e9]])
    got = divergence.crossed(np.array([377.0, 0.0]), divergence.reach(b, c), np.array([10.0, 10.0]), 0.47)
    assert got.tolist() == [False, True]  # at the |r̂| bound: not beyond it; a reach of 1e9: beyond
    assert divergence.crossed(np.array([np.nan]), np.array([0.0]), np.array([10.0]), 0.47).tolist() == [True]
    assert not divergence.crossed(np.array([1e300]), np.array([1e300]), np.array([10.0]), 1.0).any()  # no discount
