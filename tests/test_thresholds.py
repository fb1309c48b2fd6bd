"""Claims 4-6 judged where they can be decided: a* and the slip-vs-acceleration curves over the
``thresholds:`` grid, medians with bootstrap intervals; no condition compares two zeros; structural facts
are numbers, not conditions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from nfgrip_cli.repro import claims as cl

ROOT = Path(__file__).resolve().parents[1]
HEIGHTS = tuple(float(h) for h in range(14, 31))
MASSES = (0.08, 0.1, 0.12)


def _curves(onset: dict[float, float], slope: float = 3.0, seeds: int = 20, jitter: float = 0.0) -> cl.Curves:
    """Slip 0 below each mass's onset height, rising ``slope`` mm per m/s^2 above it (capped at 29 mm)."""
    rng = np.random.default_rng(0)
    h = np.asarray(HEIGHTS)[None, :, None]
    on = np.array([onset[m] for m in MASSES])[:, None, None]
    on = on + jitter * rng.standard_normal((len(MASSES), 1, seeds))
    slip = np.clip((h - on + 1.0) * slope, 0.0, 29.0)
    slip = np.broadcast_to(slip, (len(MASSES), len(HEIGHTS), seeds)).copy()
    held = np.ones_like(slip)
    return cl.Curves(MASSES, HEIGHTS, slip, held, 0.1, 1.0, 500, "r")


def _run(curves: cl.Curves, name: str, held: float = 1.0) -> cl.RunOutcome:
    n = curves.slip_mm.shape[2]
    z = np.zeros(n)
    j = cl.Judged(np.full(n, held), z, z, z, z, False)
    return cl.RunOutcome(name, judged={"standard": j}, curves=curves)


def test_a_star_is_the_smallest_height_that_slips_and_a_run_that_never_slips_is_censored() -> None:
    c = _curves({0.08: 26.0, 0.1: 20.0, 0.12: 40.0}, seeds=3)
    assert c.a_star(0).tolist() == [26.0] * 3
    assert c.a_star(1).tolist() == [20.0] * 3
    assert c.a_star(2).tolist() == [31.0] * 3  # above the grid: one step past its top


def test_feedback_reduces_slip_when_its_threshold_is_higher_with_intervals_apart() -> None:
    nofb = _run(_curves({0.08: 24.0, 0.1: 20.0, 0.12: 16.0}, jitter=0.3), "no-feedback")
    fb = _run(_curves({0.08: 27.0, 0.1: 23.0, 0.12: 19.0}, jitter=0.3), "feedback")
    res = cl.claim_4(nofb, fb)
    assert res["verdict"] == "reproduced", res["conditions"]
    for c in res["conditions"]:
        assert c["interval"], c  # every condition carries its interval
    core = res["conditions"][1]
    assert core["interval"]["a_star_m_s2 feedback"][0] > core["interval"]["a_star_m_s2 no-feedback"][1]
    # the same controllers: no difference to find
    same = cl.claim_4(nofb, _run(_curves({0.08: 24.0, 0.1: 20.0, 0.12: 16.0}, jitter=0.3), "feedback"))
    assert same["verdict"] == "partly" and not same["conditions"][1]["holds"]
    # the curves for the figure: per mass a median, its band and a*
    curve = res["numbers"]["curves"]["feedback"]["masses"]["100 g"]
    assert len(curve["slip_mm"]) == len(HEIGHTS) and curve["slip_mm_lo"][-1] <= curve["slip_mm"][-1]
    assert curve["a_star_m_s2"][0] == 23.0


def test_no_condition_compares_two_runs_that_never_slip() -> None:
    never = {0.08: 40.0, 0.1: 40.0, 0.12: 40.0}
    res = cl.claim_6(_run(_curves(never), "hierarchy"), _run(_curves(never), "limiter"))
    texts = [c["text"] for c in res["conditions"]]
    assert len(texts) == 1 and texts[0].startswith("both hold")  # only the held condition
    assert res["numbers"]["undecided"] == ["80 g", "100 g", "120 g"]
    assert all(c["value"] == c["value"] for c in res["conditions"])  # no NaN


def test_claim_6_without_a_grid_does_not_count_0_vs_0_mm_as_failing() -> None:
    z = np.zeros(3)
    j = cl.Judged(np.ones(3), z, z, z, z, False)
    hi, lim = cl.RunOutcome("h", judged={"std": j}), cl.RunOutcome("l", judged={"std": j})
    res = cl.claim_6(hi, lim)
    assert res["verdict"] == "reproduced"
    assert all(c["value"] == c["value"] for c in res["conditions"])


def test_the_limiter_removes_the_slip_over_the_band() -> None:
    hi = _run(_curves({0.08: 24.0, 0.1: 20.0, 0.12: 16.0}, jitter=0.3), "hierarchy")
    lim = _run(_curves({0.08: 40.0, 0.1: 40.0, 0.12: 40.0}), "limiter")
    res = cl.claim_6(hi, lim)
    assert res["verdict"] == "reproduced", res["conditions"]


def test_the_rule_count_is_a_number_not_a_condition() -> None:
    fb = _run(_curves({0.08: 24.0, 0.1: 20.0, 0.12: 16.0}, jitter=0.3), "feedback")
    hi = _run(_curves({0.08: 24.0, 0.1: 20.0, 0.12: 16.0}, jitter=0.3), "hierarchy")
    fb = cl.RunOutcome(fb.label, judged=fb.judged, curves=fb.curves, possible_rules=800)
    hi = cl.RunOutcome(hi.label, judged=hi.judged, curves=hi.curves, possible_rules=188)
    res = cl.claim_5(fb, hi)
    assert not any("possible rules" in c["text"] for c in res["conditions"])
    assert res["numbers"]["possible_rules"] == {"feedback": 800, "hierarchy": 188}
    assert res["verdict"] == "reproduced"  # as good: the same curves
    worse = _run(_curves({0.08: 20.0, 0.1: 16.0, 0.12: 14.0}, jitter=0.3), "hierarchy")
    assert cl.claim_5(fb, worse)["verdict"] == "not reproduced"


def test_an_interval_is_the_same_for_the_same_numbers() -> None:
    v = np.arange(20.0)
    assert cl.stat(v, "k") == cl.stat(v, "k")
    m, lo, hi = cl.stat(v, "k")
    assert lo <= m <= hi and m == 9.5


def test_a_thresholds_grid_upside_down_is_refused(tmp_path: Path) -> None:
    from test_cli import assert_user_error, run

    text = (ROOT / "experiments" / "figure-5.16.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("from_m_s2: 14", "from_m_s2: 31").replace("../training/", str(ROOT / "training") + "/"))
    assert_user_error(run("validate", str(bad)), "thresholds.to_m_s2: 30 is below from_m_s2 (31)")


def test_the_shipped_claim_4_6_experiments_have_a_grid() -> None:
    from nfgrip_cli.specs import load_spec

    for name in ("figure-5.16", "figure-5.20", "figure-5.23"):
        spec = load_spec(ROOT / "experiments" / f"{name}.yaml", expect="experiment").spec
        assert spec.thresholds is not None
        h = spec.thresholds.heights()
        assert h[0] == 14.0 and h[-1] == 30.0 and spec.thresholds.masses_kg == [0.08, 0.09, 0.1, 0.11, 0.12]
    assert json.dumps(spec.thresholds.model_dump())  # plain data


def test_the_thresholds_figure_draws_each_run_with_its_band_and_a_star() -> None:
    from nfgrip_cli.report.plots import figure_bytes
    from nfgrip_cli.report.thresholds import threshold_figure

    a = cl.curve_numbers(_curves({0.08: 24.0, 0.1: 20.0, 0.12: 40.0}, jitter=0.3))
    b = cl.curve_numbers(_curves({0.08: 27.0, 0.1: 23.0, 0.12: 40.0}, jitter=0.3))
    fig = threshold_figure("figure-5.16", [("4", {"no-feedback": a, "feedback": b})])
    axes = fig.axes
    assert len(axes) == len(MASSES)
    assert axes[0].get_ylabel().startswith("true slip (mm)") and "(m/s$^2$)" in axes[0].get_xlabel()
    assert len(axes[1].lines) >= 4  # two medians, two a* lines (and the 1 mm line)
    assert any("a* > 30" in t.get_text() for t in axes[2].texts)  # the 120 g can slips nowhere on the grid
    assert figure_bytes(fig).startswith(b"\x89PNG")
