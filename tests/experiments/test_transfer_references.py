"""benchmarks/transfer.py reads a reference from the results page's records only when the
record is of that scale, the default scenario otherwise, and the 16 scoring episodes."""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from itdt_rl.envs import ITDTConfig
from tests.loading import ROOT, load_script


def _transfer():
    return load_script(ROOT / "benchmarks" / "transfer.py", "learning")


def _record(folder: Path, name: str, utility: float, *, episodes=16, seed=12345, **env):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.json").write_text(json.dumps({
        "policy": name.split("_")[0], "episodes": episodes, "seed": seed,
        "env": json.loads(json.dumps(asdict(ITDTConfig(**env)))),
        "score": {"utility_mean": utility}}))


def test_a_stored_reference_is_read_only_at_its_own_scale_and_episodes(tmp_path):
    transfer = _transfer()
    refs = tmp_path / "fig6a" / "references"
    _record(refs, "optimum_N3", -78.1, num_uavs=3)
    _record(refs, "optimum_N3_per_task", -50.0, num_uavs=3, delay="per_task")
    _record(tmp_path / "fig4c" / "references", "optimum_N10_R20", 1512.0, num_uavs=10,
            num_sensors=20)
    _record(tmp_path / "old" / "references", "greedy_N3", 1.0, num_uavs=3, episodes=8)
    assert transfer.stored_reference(tmp_path, "optimum", 3, 40) == -78.1  # R=40: the default
    assert transfer.stored_reference(tmp_path, "optimum", 10, 20) == 1512.0
    assert transfer.stored_reference(tmp_path, "optimum", 3, 20) is None  # no such scale
    assert transfer.stored_reference(tmp_path, "greedy", 3, 40) is None  # 8 episodes only
    assert transfer.stored_reference(tmp_path / "nowhere", "optimum", 3, 40) is None
