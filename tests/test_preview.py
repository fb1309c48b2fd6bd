"""Quick verdicts as previews: the shipped quick/full agreement data, read with suspicion, and how a quick
report states, claim by claim, whether its verdict matched the full one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from nfgrip_cli.cli import app
from nfgrip_cli.repro import preview as pv

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]
EXP = ROOT / "experiments"


def _report(verdicts: dict[str, str], code: str = "c" * 64) -> dict:  # type: ignore[type-arg]
    return {
        "code_sha256": code,
        "claims": {k: {"verdict": v, "experiments": [f"exp-{k}"]} for k, v in verdicts.items()},
    }


def _doc(quick: dict[int, dict[str, str]], full: dict[int, dict[str, str]]) -> dict:  # type: ignore[type-arg]
    digests = {k: f"d{k}" for k in next(iter(quick.values()))}
    return pv.agreement_doc(
        {s: _report(v) for s, v in quick.items()}, {s: _report(v) for s, v in full.items()}, digests, "2026-01-01"
    )


def test_a_claim_is_matched_only_where_quick_equals_full_at_every_seed_on_the_same_inputs() -> None:
    doc = _doc(
        {0: {"1": "reproduced", "2": "partly"}, 100: {"1": "reproduced", "2": "partly"}},
        {0: {"1": "reproduced", "2": "partly"}, 100: {"1": "reproduced", "2": "reproduced"}},
    )
    claims = _report({"1": "reproduced", "2": "partly"})["claims"]
    p = pv.preview(claims, {"1": "d1", "2": "d2"}, doc)
    assert p["1"]["status"] == "matched" and p["1"]["why"] == "quick matched full at seeds 0, 100"
    assert p["2"]["status"] == "preview" and "seed(s) 100" in p["2"]["why"]
    # other inputs (code or files): a preview, whatever was measured
    p = pv.preview(claims, {"1": "other", "2": "d2"}, doc)
    assert p["1"]["status"] == "preview" and "other code or files" in p["1"]["why"]
    # other experiments behind the claim
    other = {"1": {"verdict": "reproduced", "experiments": ["exp-1", "exp-x"]}}
    assert pv.preview(other, {"1": "d1"}, doc)["1"]["status"] == "preview"
    # a claim never compared, and no data at all
    assert pv.preview({"3": other["1"]}, {"3": "d3"}, doc)["3"]["status"] == "preview"
    assert pv.preview(claims, {}, None, "gone")["1"] == {"status": "preview", "why": "gone", "seeds": {}}


def test_agreement_doc_refuses_reports_of_other_code_or_seeds() -> None:
    with pytest.raises(ValueError, match="different code"):
        pv.agreement_doc({0: _report({"1": "partly"})}, {0: _report({"1": "partly"}, "e" * 64)}, {"1": "d"}, "x")
    with pytest.raises(ValueError, match="different seeds"):
        pv.agreement_doc({0: _report({"1": "partly"})}, {1: _report({"1": "partly"})}, {"1": "d"}, "x")


@pytest.mark.parametrize(
    "text, why",
    [
        ("{not json", "unreadable"),
        ("[]", "not an object"),
        ('{"measured": {"date": "x", "experiments": {}, "inputs_sha256": {}}, "seeds": [], "claims": {}}', "seeds"),
        (
            '{"measured": {"date": "x", "experiments": {}, "inputs_sha256": {}}, "seeds": [0],'
            ' "claims": {"1": {"0": {"quick": "yes", "full": "partly"}}}}',
            "unknown verdict",
        ),
        (
            '{"measured": {"date": "x", "experiments": {}, "inputs_sha256": {}}, "seeds": [0],'
            ' "claims": {"99": {"0": {"quick": "partly", "full": "partly"}}}}',
            "keyed by claim",
        ),
        (
            '{"measured": {"date": "x", "experiments": {}, "inputs_sha256": {}}, "seeds": [0, 1],'
            ' "claims": {"1": {"0": {"quick": "partly", "full": "partly"}}}}',
            "one entry per seed",
        ),
    ],
)
def test_damaged_agreement_data_counts_as_absent(tmp_path: Path, text: str, why: str) -> None:
    p = tmp_path / "a.json"
    p.write_text(text)
    data, problem = pv.load_agreement(p)
    assert data is None and problem is not None and why in problem
    assert pv.load_agreement(tmp_path / "missing.json") == (None, "missing.json: not shipped")


def test_the_shipped_agreement_data_is_well_formed_and_covers_every_claim() -> None:
    data, problem = pv.load_agreement()
    assert problem is None, problem
    assert data is not None and set(data["claims"]) == {str(k) for k in range(1, 8)}
    assert len(data["seeds"]) >= 2 and 100 in data["seeds"]  # the shipped first seed and at least one other


@pytest.mark.slow
def test_a_quick_report_says_matched_or_preview_from_measured_agreement(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "r"
    args = ["reproduce", "figure-5.10", "--quick", "--seeds", "1", "--jobs", "1", "--out", str(out), "--quiet"]
    monkeypatch.setattr(pv, "agreement_path", lambda: tmp_path / "none.json")  # no data yet
    reports = {}
    for seed in (0, 100):
        r = runner.invoke(app, [*args, "--seed", str(seed)])
        assert r.exit_code == 0, r.output
        reports[seed] = json.loads((out / "report.json").read_text())
    assert reports[0]["preview"]["1"]["status"] == "preview"  # no data: a preview
    digests = pv.claim_digests({"figure-5.10": EXP / "figure-5.10.yaml"}, reports[0]["claims"])
    # quick reports stand in for the full ones: the same verdicts by construction
    data = tmp_path / "agree.json"
    data.write_text(json.dumps(pv.agreement_doc(reports, reports, digests, "2026-01-01")))
    monkeypatch.setattr(pv, "agreement_path", lambda: data)
    r = runner.invoke(app, [*args, "--seed", "0"])
    assert r.exit_code == 0, r.output
    assert json.loads((out / "report.json").read_text())["preview"]["1"]["status"] == "matched"
    assert "quick matched full at seeds 0, 100" in (out / "README.md").read_text()
    # the full verdict at seed 100 differed: a preview, saying where
    doc = json.loads(data.read_text())
    v = doc["claims"]["1"]["100"]["quick"]
    doc["claims"]["1"]["100"]["full"] = "partly" if v != "partly" else "reproduced"
    data.write_text(json.dumps(doc))
    r = runner.invoke(app, [*args, "--seed", "0"])
    assert r.exit_code == 0, r.output
    p = json.loads((out / "report.json").read_text())["preview"]["1"]
    assert p["status"] == "preview" and "seed(s) 100" in p["why"]


@pytest.mark.parametrize("name", ["claims.py", "results.py", "gripper.xml"])
def test_the_agreement_key_covers_the_claim_rules_and_the_mujoco_model(
    monkeypatch: pytest.MonkeyPatch, name: str
) -> None:
    """A change to a claim rule, to the numbers it reads or to the MuJoCo plant's model gives other keys, so
    the shipped agreement no longer says "matched" for code it was not measured on."""
    from nfgrip_cli.repro import plan

    files = {"figure-5.10": EXP / "figure-5.10.yaml"}
    base = pv.inputs_digest(files)
    real = Path.read_bytes

    def edited(self: Path) -> bytes:
        return real(self) + (b"\n" if self.name == name else b"")

    monkeypatch.setattr(Path, "read_bytes", edited)
    monkeypatch.setattr(plan, "_CODE_DIGEST", None)
    assert pv.inputs_digest(files) != base
