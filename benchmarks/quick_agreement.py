"""Measure how far ``nfgrip reproduce --quick`` can be trusted: the quick and the full report at each first
seed (0, 100 and 200 by default), claim by claim, written to ``experiments/quick-preview.json``, which
every quick report reads (``nfgrip_cli/repro/preview.py``). ``--also 1000`` runs the full report at more
first seeds and records their verdicts beside (a check that the full verdicts do not rest on the seeds).

    python benchmarks/quick_agreement.py [EXPERIMENT...] [--seeds 0 100 200] [--also 1000] [--jobs 2] [--work DIR]

(no experiments: all the shipped ones, as a quick report of all of them).

The full reports take minutes each (the Performance page gives the times); the runs share one cache in
``--work``, so a second call computes only what changed.
"""

from __future__ import annotations

import argparse
import datetime
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from machine import cpu, machine_line  # noqa: E402

from nfgrip_cli.io import atomic_write_text  # noqa: E402
from nfgrip_cli.repro.plan import experiment_files  # noqa: E402
from nfgrip_cli.repro.preview import agreement_doc, agreement_path, claim_digests  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402


def run(experiments: list[str], seed: int, quick: bool, out: Path, jobs: int) -> dict:
    cmd = [
        sys.executable,
        "-m",
        "nfgrip_cli",
        "reproduce",
        *experiments,
        "--seed",
        str(seed),
        "--jobs",
        str(jobs),
        "--quiet",
    ]
    cmd += ["--out", str(out), *(["--quick"] if quick else [])]
    print("$", " ".join(cmd[2:]), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    keep = out.parent / f"{out.name}-{seed}"  # each report kept apart (the runs share one cache folder)
    keep.mkdir(exist_ok=True)
    for f in out.iterdir():
        if f.is_file():
            shutil.copy2(f, keep / f.name)
    return json.loads((out / "report.json").read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("experiments", nargs="*", help="experiment files or shipped names (none: all)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 100, 200])
    ap.add_argument("--also", type=int, nargs="*", default=[])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", type=Path, default=None, help="folder of the reports and their cache (default: temp)")
    ap.add_argument(
        "--out", type=Path, default=None, help=f"the data file (default: experiments/{agreement_path().name})"
    )
    a = ap.parse_args()
    print(machine_line(), flush=True)
    work = a.work or Path(tempfile.mkdtemp(prefix="nfgrip-agreement-"))
    work.mkdir(parents=True, exist_ok=True)
    quick = {s: run(a.experiments, s, True, work / "quick", a.jobs) for s in a.seeds}
    full = {s: run(a.experiments, s, False, work / "full", a.jobs) for s in [*a.seeds, *a.also]}
    paths = {load_spec(f, expect="experiment").spec.name: Path(f) for f in experiment_files(a.experiments)}
    first = quick[a.seeds[0]]["claims"]
    extra = {
        "cpu": cpu(),
        "command": "python benchmarks/quick_agreement.py " + " ".join(sys.argv[1:]),
        "full_only": {str(s): {k: c["verdict"] for k, c in full[s]["claims"].items()} for s in a.also},
    }
    doc = agreement_doc(
        quick,
        {s: full[s] for s in a.seeds},
        claim_digests(paths, first),
        datetime.date.today().isoformat(),
        extra,
    )
    dest = a.out or (ROOT / "experiments" / agreement_path().name)
    atomic_write_text(dest, json.dumps(doc, indent=1, sort_keys=True) + "\n")
    for k in first:
        row = "  ".join(
            f"{s}: {doc['claims'][k][str(s)]['quick']} / {doc['claims'][k][str(s)]['full']}" for s in a.seeds
        )
        also = "  ".join(f"{s}: {extra['full_only'][str(s)][k]}" for s in a.also)
        print(f"claim {k}: {row}" + (f"  | full {also}" if also else ""))
    print(f"wrote {dest}")


if __name__ == "__main__":
    main()
