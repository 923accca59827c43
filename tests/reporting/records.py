"""Records and references as ``scripts/results_runs.py`` writes them, built for the
reporting tests, with hand-chosen numbers; and a loader of the scripts."""
from __future__ import annotations

import json
from pathlib import Path

from scipy import stats

from tests.loading import ROOT, load_script

SCRIPTS = ROOT / "scripts"


def load(name: str):
    """The script ``scripts/<name>.py`` as a module."""
    return load_script(SCRIPTS / f"{name}.py")


RANDOM, GREEDY, OPTIMUM = -800.0, 400.0, 1200.0


def record(algo, seed, utility, *, curve=(), overrides=(), fidelity=50.0, delay=8.0):
    return {"figure": "fig4a", "name": f"{algo}_seed{seed}", "algo": algo, "seed": seed,
            "overrides": list(overrides), "commit": "abcdef0123456789", "budget_frames": 800000,
            "iterations": 250, "frames": 800000, "updates": 15680, "wall_minutes": 30.0,
            "score": {"utility_mean": utility, "return_mean": 50 * utility,
                      "fidelity_mean": fidelity, "delay_mean": delay},
            "curve": [{"iteration": 10 * (i + 1), "frames": f, "train_seconds": s, "utility": u}
                      for i, (f, s, u) in enumerate(curve)]}


def reference(policy, utility, *, overrides=(), std=10.0):
    return {"figure": "fig4a", "name": policy, "policy": policy, "overrides": list(overrides),
            "commit": "abcdef0", "episodes": 16, "seed": 12345, "env": {}, "wall_seconds": 1.0,
            "solver": None, "score": {"utility_mean": utility, "utility_std": std,
                                      "fidelity_mean": 55.0, "delay_mean": 9.0,
                                      "utility_ci95": std * stats.t.ppf(0.975, 15) / 4}}


def write(folder: Path, records):
    folder.mkdir(parents=True, exist_ok=True)
    for r in records:
        (folder / f"{r['name']}.json").write_text(json.dumps(r))


REFS = {p: reference(p, v) for p, v in (("random", RANDOM), ("greedy", GREEDY),
                                        ("optimum", OPTIMUM))}
# the same curve for every run: -500 at 160k frames (2 min), 300 at 320k, 450 at 480k, 600 at 640k
CURVE = [(160_000, 120.0, -500.0), (320_000, 240.0, 300.0), (480_000, 360.0, 450.0),
         (640_000, 480.0, 600.0)]


