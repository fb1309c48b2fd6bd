"""Golden hashes of on-line learning: a change meant only for structure or speed leaves every one unchanged.

    python tests/golden_online.py                      # print one sha256 per configuration
    python tests/golden_online.py --check              # exit 1 when any hash differs from tests/golden/online.json
    python tests/golden_online.py --save               # (re)write tests/golden/online.json: only for a change
                                                       # meant to change the numbers, said in its commit

``tests/test_golden_online.py`` checks every configuration on every CI run, with the compiled kernels and
with ``NFGRIP_NO_JIT=1`` (the numpy reference).

Each configuration trains a few interactions and hashes (``ndarray.tobytes()``, with dtype and shape) every
learned confidence array, the critic, the eligibility traces, the plant state carried over and every field of
every interaction log, plus, for the hybrid, its transfer history. The configurations cover both simulator
backends (one learner: Python floats; a batch: arrays), both actor rules (chapter: ``value``, eligibility:
``output``), both pairings, the decay and constant rates, the decay restarted at each failure, the stop rule
(a batch split into deployed and learning learners), a critic that diverges (the chapter's constants), the
flat network and the hierarchy, the slip and the MDP reward, the greedy frozen trial (``learn=False``), the
hybrid and the limiter's controller (2).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from nfgrip_cli.build import training_config  # noqa: E402
from nfgrip_cli.learn.garic import train_garic  # noqa: E402
from nfgrip_cli.learn.hybrid import Hybrid  # noqa: E402
from nfgrip_cli.learn.online.checkpoint import state_arrays  # noqa: E402
from nfgrip_cli.learn.online.params import HybridParams  # noqa: E402
from nfgrip_cli.learn.train import prelabelled_pairs  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402
from nfgrip_cli.specs.training import with_overrides  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / "online.json"


def _digest(a: Any) -> str:
    arr = np.asarray(a)
    h = hashlib.sha256(f"{arr.dtype.str}{arr.shape}".encode())
    h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def _config(file: str, top: dict[str, Any], interactions: int, rl: dict[str, Any] | None = None) -> Any:
    spec = load_spec(ROOT / "training" / file, expect="training").spec
    cfg, _, _ = training_config(with_overrides(spec, None, top, {}, {"interactions": interactions, **(rl or {})}))
    return cfg


def _hashes(res: Any, extra: dict[str, Any] | None = None) -> dict[str, str]:
    out = {f"state.{k}": _digest(v) for k, v in state_arrays(res.state).items()}
    for b, m in enumerate(res.models):
        for i, w in enumerate(m.weight_blocks):
            out[f"model{b}.w{i}"] = _digest(w)
    for log in res.logs:
        for f in dataclasses.fields(log):
            v = getattr(log, f.name)
            if f.name == "weights":
                for i, w in enumerate(v):
                    out[f"log{log.index}.weights{i}"] = _digest(w)
            else:
                out[f"log{log.index}.{f.name}"] = _digest(v)
    for k, v in (extra or {}).items():
        out[k] = _digest(v)
    return out


def run_flat(file: str, seeds: list[int], n: int, rl: dict[str, Any] | None = None, **kw: Any) -> dict[str, str]:
    cfg = _config(file, {}, n, rl)
    src = cfg.source
    res = train_garic(cfg.init, src.schedule(), n, cfg.garic, seeds, reward=src.reward, **kw)
    return _hashes(res)


def run_mdp(seeds: list[int], n: int) -> dict[str, str]:
    spec = load_spec(ROOT / "training" / "reinforcement-eligibility.yaml", expect="training").spec
    cfg, _, _ = training_config(with_overrides(spec, None, {}, {}, {"interactions": n, "reward": "mdp-gripper"}))
    src = cfg.source
    res = train_garic(cfg.init, src.schedule(), n, cfg.garic, seeds, reward=src.reward)
    return _hashes(res)


def run_hybrid(seeds: list[int], n: int) -> dict[str, str]:
    cfg = _config("reinforcement-eligibility.yaml", {"method": "hybrid"}, n)
    src = cfg.source
    hy = Hybrid(cfg.init, cfg.hybrid or HybridParams(), len(seeds), src.setup.control_period_s, prelabelled_pairs(cfg))
    res = train_garic(
        cfg.init, src.schedule(), n, cfg.garic, seeds, reward=src.reward, recorder=hy.record, callback=hy.after
    )
    extra: dict[str, Any] = {}
    for h in hy.history:
        for f in ("rows", "epochs", "final_mse", "transferred"):
            extra[f"hybrid{h.index}.{f}"] = np.asarray(getattr(h, f), dtype=float)
    return _hashes(res, extra)


def run_limiter(seeds: list[int], n: int, learn: bool = True) -> dict[str, str]:
    from nfgrip_cli.learn.limiter import train_limiter

    cfg = _config("limiter-standard.yaml", {}, n)
    src = cfg.source
    c1 = [cfg.controller_1] * len(seeds)
    res = train_limiter(c1, cfg.init, src.schedule(), n, cfg.limiter, seeds, reward=src.reward, learn=learn)
    return _hashes(res)


def run_hierarchy(init: str, seeds: list[int], n: int) -> dict[str, str]:
    cfg = _config("hierarchy-standard.yaml", {"init": init}, n)
    setup = cfg.source.setup
    res = train_garic(cfg.init, lambda i, s=setup: s, n, cfg.garic, seeds)
    return _hashes(res)


CONFIGS = {
    "chapter/batch0-3": lambda: run_flat("reinforcement-chapter.yaml", [0, 1, 2, 3], 8),
    "chapter/seed2": lambda: run_flat("reinforcement-chapter.yaml", [2], 8),
    "eligibility/batch0-3": lambda: run_flat("reinforcement-eligibility.yaml", [0, 1, 2, 3], 8),
    "eligibility/seed2": lambda: run_flat("reinforcement-eligibility.yaml", [2], 8),
    "eligibility/batch0-19": lambda: run_flat("reinforcement-eligibility.yaml", list(range(20)), 4),
    "chapter/batch0-19": lambda: run_flat("reinforcement-chapter.yaml", list(range(20)), 3),
    "eligibility/stop1-batch0-3": lambda: run_flat(
        "reinforcement-eligibility.yaml", [0, 1, 2, 3], 6, {"stop_after_held": 1}
    ),
    "eligibility/previous-constant-seed2": lambda: run_flat(
        "reinforcement-eligibility.yaml",
        [2],
        6,
        {"pairing": "previous", "decay_interactions": None, "exploration_decay_interactions": None},
    ),
    "eligibility/greedy-batch0-1": lambda: run_flat("reinforcement-eligibility.yaml", [0, 1], 3, learn=False),
    "eligibility/from-failure-batch0-3": lambda: run_flat(
        "reinforcement-eligibility.yaml", [0, 1, 2, 3], 8, {"decay_from": "failure", "healthy_interactions": 2}
    ),
    "eligibility/from-failure-seed2": lambda: run_flat(
        "reinforcement-eligibility.yaml", [2], 8, {"decay_from": "failure", "healthy_interactions": 2}
    ),
    "mdp/batch0-2": lambda: run_mdp([0, 1, 2], 4),
    "mdp/seed1": lambda: run_mdp([1], 4),
    "hybrid/batch0-3": lambda: run_hybrid([0, 1, 2, 3], 8),
    "hybrid/seed2": lambda: run_hybrid([2], 8),
    **{
        f"hierarchy-standard/{init}/{tag}": (lambda init=init, seeds=seeds: run_hierarchy(init, seeds, 3))
        for init in ("table-5.2", "table-5.3", "hierarchy-5.4-5.5")
        for tag, seeds in (("batch0-2", [0, 1, 2]), ("seed1", [1]))
    },
    "limiter/batch0-2": lambda: run_limiter([0, 1, 2], 3),
    "limiter/seed1": lambda: run_limiter([1], 3),
    "limiter/greedy-seed0": lambda: run_limiter([0], 1, learn=False),
    **{
        f"hierarchy-standard/{init}/batch0-19": (lambda init=init: run_hierarchy(init, list(range(20)), 2))
        for init in ("table-5.3", "hierarchy-5.4-5.5")
    },
}


def differences(name: str, got: dict[str, str], want: dict[str, str]) -> list[str]:
    """The keys of configuration ``name`` whose hash differs (or is missing on either side)."""
    return [f"{name} {k}" for k in sorted(set(got) | set(want)) if got.get(k) != want.get(k)]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--save", action="store_true", help=f"write the hashes to {GOLDEN.relative_to(ROOT)}")
    ap.add_argument("--check", action="store_true", help=f"compare with {GOLDEN.relative_to(ROOT)}")
    ap.add_argument("--only", help="run only the configurations whose name contains this")
    args = ap.parse_args()
    got: dict[str, dict[str, str]] = {}
    for name, fn in CONFIGS.items():
        if args.only and args.only not in name:
            continue
        got[name] = fn()
        whole = hashlib.sha256(json.dumps(got[name], sort_keys=True).encode()).hexdigest()
        print(f"{name}: {len(got[name])} arrays, {whole}", flush=True)
    if args.save:
        old = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
        GOLDEN.write_text(json.dumps(old | got, indent=1, sort_keys=True) + "\n")
    if args.check:
        want = json.loads(GOLDEN.read_text())
        bad = [d for name, hashes in got.items() for d in differences(name, hashes, want.get(name, {}))]
        for d in bad[:20]:
            print(f"DIFFERS: {d}")
        print("golden: all unchanged" if not bad else f"golden: {len(bad)} hash(es) differ")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
