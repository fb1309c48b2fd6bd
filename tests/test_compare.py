"""`nfgrip compare` through the CLI: stable JSON keys, claims judged by their written rules, reproducible."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from nfgrip_cli.cli import app
from nfgrip_cli.experiments.compare import MethodResult, claims

runner = CliRunner()


@pytest.mark.slow
def test_compare_json_has_stable_keys_and_is_reproducible() -> None:
    args = ["compare", "--seeds", "3", "--interactions", "3", "--json", "-m", "supervised", "-m", "reinforcement"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["methods"] == ["supervised", "reinforcement"] and data["interactions"] == 3
    for m in data["methods"]:
        per = data["per_method"][m]
        assert len(per["held"]) == 3 and all(0.0 <= h <= 1.0 for h in per["held"])
        assert set(per["greedy_held"]) == {"section-5.5", "standard"}
        assert len(per["dropped_at_s"]) == 3
    # the frozen supervised controller: interaction 1 ends 0.5 s after the failure with the grip still
    # releasing (not held: the settle rule), and a failure in every later interaction
    sup = data["per_method"]["supervised"]
    assert sup["held"][0] == 0.0 and sup["held"][1] == 0.0 and sup["dropped_at_s"][0] == []
    assert set(data["claims"]) == {"1", "2"}
    for c in data["claims"].values():
        assert isinstance(c["reproduced"], bool) and c["rule"] and c["numbers"]
    again = runner.invoke(app, args)
    assert again.stdout == r.stdout


def test_compare_refuses_an_unknown_method() -> None:
    r = runner.invoke(app, ["compare", "-m", "ppo"])
    assert r.exit_code == 2 and "compare knows" in r.output


def _result(name: str, held: list[list[int]], greedy: float = 1.0) -> MethodResult:
    h = np.array(held, dtype=float)
    greedy_held = {"x": np.full(h.shape[1], greedy)}
    return MethodResult(name, h, np.full(h.shape, np.nan), 1 - h, greedy_held, np.zeros(h.shape[1]))


def test_the_claim_rules_decide_as_written() -> None:
    sup = _result("supervised", [[1, 1], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0]])
    rl = _result("reinforcement", [[1, 1], [0, 0], [0, 1], [1, 1], [1, 1], [1, 1]])
    hy = _result("hybrid", [[1, 1], [1, 1], [1, 1], [1, 1], [1, 1], [1, 1]])
    c = claims([sup, rl, hy])
    assert c["1"]["reproduced"] and c["2"]["reproduced"] and c["3"]["reproduced"]
    # one seed of two is not "more often" than none: the hybrid's interval is not apart from the others'
    once = _result("hybrid", [[1, 1], [1, 0], [1, 1], [1, 1], [1, 1], [1, 1]])
    assert not claims([sup, rl, once])["3"]["reproduced"]
    slow = _result("reinforcement", [[1, 1], [0, 0], [0, 0], [0, 0], [0, 0], [0, 1]])
    assert not claims([sup, slow])["2"]["reproduced"]
    broken = _result("supervised", [[1, 1], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0]], greedy=0.5)
    assert not claims([broken])["1"]["reproduced"]


@pytest.mark.slow
def test_compare_judges_held_out_conditions_and_draws_the_figures(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import pytest

    pytest.importorskip("matplotlib")
    out = tmp_path / "figs.png"
    r = runner.invoke(app, ["compare", "--seeds", "2", "--interactions", "6", "--json", "--plot", str(out)])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    held_out = data["per_method"]["supervised"]["held_out"]
    assert set(held_out) == {
        "as trained (fault from the start)",
        "fault gain 2",
        "fault gain 4",
        "125 g can",
        "210 g can",
        "pushes 1 s later",
    }
    assert held_out["as trained (fault from the start)"] == 0.0  # the frozen controller cannot adapt
    assert out.read_bytes().startswith(b"\x89PNG") and out.stat().st_size > 20_000
    bad = runner.invoke(app, ["compare", "--seeds", "2", "--plot", str(tmp_path / "f.jpg")])
    assert bad.exit_code == 2 and not (tmp_path / "f.jpg").exists()


def test_compare_runs_reinforcement_from_the_init_files_rules_as_train_does() -> None:
    """The hybrid may learn over the whole rule grid (``hybrid.consequents: all``); reinforcement in
    ``compare`` starts from the init file's rules, the same learners as ``train --method reinforcement``."""
    from nfgrip_cli.build import training_config
    from nfgrip_cli.learn.garic import train_garic
    from nfgrip_cli.resources import resolve
    from nfgrip_cli.specs import load_spec

    config = resolve("reinforcement-eligibility", "training")
    args = ["compare", "--config", str(config), "-m", "reinforcement", "--seeds", "2", "--interactions", "3"]
    r = runner.invoke(app, [*args, "--json", "--quiet"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout)["per_method"]["reinforcement"]
    spec = load_spec(config, expect="training").spec.model_copy(update={"method": "reinforcement"})
    cfg, _, _ = training_config(spec)
    res = train_garic(cfg.init, cfg.source.schedule(), 3, cfg.garic, [0, 1], reward=cfg.source.reward)
    assert got["held"] == [float(np.mean(log.held)) for log in res.logs]
    assert got["failures_mean"] == [float(np.mean(log.failures)) for log in res.logs]
    first = [sorted(float(t) for t in log.failed_at_s if t == t) for log in res.logs]  # when each learner failed
    assert [sorted(t) for t in got["dropped_at_s"]] == first
