"""Byte-identity of a refactor: every composition's resolved config and seeded tiny runs.

``record DIR`` writes, under ``DIR``, the ``--cfg job`` of every composition of
``itdt_rl/conf/`` (each algorithm, preset, ``model=paper`` and experiment; the references'
experiments through the evaluate app) and the CSVs of seeded tiny runs of every
algorithm and preset; ``compare BEFORE AFTER`` compares two such records key by key and
byte by byte (the wall-clock columns aside) and exits non-zero on any difference::

    python benchmarks/config_identity.py record /tmp/before
    python benchmarks/config_identity.py compare /tmp/before /tmp/after

Run from the repository root; each tiny run takes seconds on one thread.
"""
from __future__ import annotations

import argparse
import filecmp
import os
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "itdt_rl" / "conf"
#: Scalars that measure the machine's speed, not what was learned.
WALL_CLOCK = ("frames_per_s",)
TINY = [
    "env.num_uavs=2", "env.num_sensors=3", "env.episode_length=5",
    "model.actor_cells=[8]", "model.sensor_actor_cells=[8]", "model.critic_cells=[8]",
    "replay.capacity=1000", "replay.batch_size=8", "train.num_envs=2",
    "train.total_frames=30", "train.updates_per_iteration=2", "train.eval_every=1",
    "train.eval_episodes=2", "train.threads=1", "train.progress=false",
    "algo.exploration.warmup_frames=10", "seed=3",
]
#: An on-policy algorithm at tiny sizes: no replay, no warm-up; B=2 x T=3 slots an
#: iteration (episodes span iterations), 2 epochs x 2 minibatches.
ON_POLICY_TINY = [
    *[o for o in TINY if not o.startswith(("replay.", "algo.exploration.", "train.updates_"))],
    "algo.updater.steps=3", "algo.updater.epochs=2", "algo.updater.minibatches=2",
]
#: The presets at tiny sizes: the clone fits 2 envs' episode, its warm-up 2 updates.
PRESET_TINY = {
    "paper_literal": [],
    "clone_optimum_bc": ["train.clone_frames=10", "train.clone_envs=2", "train.clone_steps=3",
                         "algo.updater.critic_warmup_updates=2"],
}


def compositions() -> dict[str, tuple[str, list[str]]]:
    """name -> (app, overrides) of every composition the yaml of ``itdt_rl/conf/`` allows."""
    out: dict[str, tuple[str, list[str]]] = {"default": ("train", [])}
    for path in sorted((CONF / "algo").glob("*.yaml")):
        out[f"algo_{path.stem}"] = ("train", [f"algo={path.stem}"])
    for path in sorted((CONF / "preset").glob("*.yaml")):
        out[f"preset_{path.stem}"] = ("train", [f"+preset={path.stem}"])
        out[f"preset_{path.stem}_matd3"] = ("train", [f"+preset={path.stem}", "algo=matd3"])
    out["model_paper"] = ("train", ["model=paper"])
    for path in sorted((CONF / "experiment").glob("*.yaml")):
        app = "evaluate" if path.stem.endswith("_references") else "train"
        out[f"experiment_{path.stem}"] = (app, [f"+experiment={path.stem}"])
    out["evaluate_default"] = ("evaluate", [])
    return out


def _on_policy(algo: str) -> bool:
    """Whether ``conf/algo/<algo>.yaml`` composes an on-policy algorithm."""
    from hydra import compose, initialize_config_dir

    import itdt_rl.train  # noqa: F401 (registers the defaults that conf/ composes)
    from itdt_rl.assembly import AlgoConfig

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return AlgoConfig.from_mapping(compose("config", overrides=[f"algo={algo}"]).algo).on_policy


def runs() -> dict[str, list[str]]:
    """name -> overrides of the seeded tiny runs: every algorithm (an on-policy one with
    :data:`ON_POLICY_TINY` in place of :data:`TINY`) and preset."""
    out = {}
    for path in sorted((CONF / "algo").glob("*.yaml")):
        tiny = ON_POLICY_TINY if _on_policy(path.stem) else TINY
        out[f"run_{path.stem}"] = [*tiny, f"algo={path.stem}"]
    for preset, extra in PRESET_TINY.items():
        out[f"run_preset_{preset}"] = [*TINY, f"+preset={preset}", *extra]
    return out


def _python(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HYDRA_FULL_ERROR": "1", "MPLBACKEND": "Agg",
           "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, check=True)


def dump_configs(out: Path) -> None:
    """Writes each composition's resolved job config (what ``--cfg job --resolve``
    prints), composed in this process with Hydra's compose API."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import itdt_rl.evaluate  # noqa: F401 (the apps register the defaults that conf/ composes)
    import itdt_rl.train  # noqa: F401

    (out / "configs").mkdir(parents=True, exist_ok=True)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for name, (app, overrides) in compositions().items():
            cfg = compose("config" if app == "train" else "evaluate", overrides=overrides)
            job = yaml.safe_dump(OmegaConf.to_container(cfg, resolve=True), sort_keys=False)
            (out / "configs" / f"{name}.yaml").write_text(job)


def record(out: Path) -> None:
    _python([__file__, "configs", str(out)], ROOT)
    for name, overrides in runs().items():
        run_dir = out / "runs" / name
        _python(["-m", "itdt_rl.train", *overrides, f"hydra.run.dir={run_dir}"], ROOT)
        print(name, "done", flush=True)


def _diff(a, b, where: str) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b), key=str)
                for d in (_diff(a.get(k, "<absent>"), b.get(k, "<absent>"), f"{where}.{k}")
                          if k in a and k in b else [f"{where}.{k}: {a.get(k, '<absent>')!r} "
                                                     f"!= {b.get(k, '<absent>')!r}"])]
    return [] if a == b and type(a) is type(b) else [f"{where}: {a!r} != {b!r}"]


def compare(before: Path, after: Path) -> int:
    problems: list[str] = []
    for path in sorted((before / "configs").glob("*.yaml")):
        other = after / "configs" / path.name
        if not other.is_file():
            problems.append(f"{path.name}: missing")
            continue
        problems += _diff(yaml.safe_load(path.read_text()), yaml.safe_load(other.read_text()),
                          path.stem)
    for run in sorted((before / "runs").iterdir()):
        scalars = sorted((run / "csv" / "scalars").glob("*.csv"))
        if not scalars:
            problems.append(f"{run.name}: no CSVs")
        for csv in scalars:
            if csv.stem in WALL_CLOCK:
                continue
            other = after / "runs" / run.name / "csv" / "scalars" / csv.name
            if not other.is_file() or not filecmp.cmp(csv, other, shallow=False):
                problems.append(f"{run.name}/{csv.name} differs")
                break  # one differing scalar says the run differs
        mine = {p.name for p in scalars}
        theirs = {p.name for p in (after / "runs" / run.name / "csv" / "scalars").glob("*.csv")}
        problems += [f"{run.name}/{n}: new" for n in sorted(theirs - mine)]
    configs = len(list((before / "configs").glob("*.yaml")))
    print("\n".join(problems) or f"identical: {configs} configs key by key, "
          f"{len(list((before / 'runs').iterdir()))} runs' CSVs byte by byte")
    return 1 if problems else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("record").add_argument("out", type=Path)
    sub.add_parser("configs").add_argument("out", type=Path)
    cmp = sub.add_parser("compare")
    cmp.add_argument("before", type=Path)
    cmp.add_argument("after", type=Path)
    args = parser.parse_args()
    if args.command == "configs":
        dump_configs(args.out.resolve())
        return 0
    if args.command == "record":
        record(args.out.resolve())
        return 0
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
