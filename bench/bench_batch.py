"""Batch benchmark: the speed-up from 1 to 2 Dask workers on a simulation-heavy planar batch,
and the scheduling overhead per run against a planar design's own time.

    python bench/bench_batch.py        # prints the figures and writes results/bench_batch.json
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import yaml

from bipedctl.batch.engine import run_batch
from bipedctl.batch.plan import load_batch
from bipedctl.config.loader import CONFIG_ROOT

STUDY = CONFIG_ROOT / "studies" / "biped2d-exp.yaml"


def _batch(folder: Path, runs: list[dict], name: str = "batch") -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"study": str(STUDY), "runs": runs}))
    return path


def _wall(path: Path, out: Path, workers: int) -> tuple[float, list[dict]]:
    t0 = time.perf_counter()
    records = run_batch(load_batch(path)[0], out, workers)
    return time.perf_counter() - t0, records


def cluster_start() -> float:
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None, silence_logs=40) as c, Client(c):
        pass
    return time.perf_counter() - t0


def main() -> dict:
    tmp = Path(tempfile.mkdtemp())
    design = [{"name": "exp", "command": "design exp", "sweep": {"exp.w": [0.1, 0.5]}}]
    _wall(_batch(tmp, design), tmp / "warm", 2)  # the planar orbit into the cache
    walks = design + [{"name": f"walk{k}", "command": "simulate", "controller": "exp",
                       "options": {"steps": 20, "trials": 4, "perturb": p}} for k, p in enumerate((0.002, 0.005))]
    path = _batch(tmp, walks, "walks")
    walls = {}
    for w in (1, 2):
        out = tmp / f"walks-{w}"
        # designs first (cached afterwards), then the walks alone on w workers
        _wall(_batch(tmp, design), out, w)
        wall, records = _wall(path, out, w)
        walls[w] = {"wall_seconds": wall, "runs": len([r for r in records if not r.get("cached")]),
                    "run_seconds": sum(r["seconds"] for r in records if not r.get("cached"))}
    start = cluster_start()
    # overhead: 1 worker, 6 planar designs one after another; the wall time minus the cluster
    # start and the runs' own time, per run
    many = _batch(tmp, [{"name": "d", "command": "design exp", "sweep": {"exp.w": [0.1, 0.2, 0.3, 0.5, 1.0, 2.0]}}],
                  "many")
    wall, records = _wall(many, tmp / "many", 1)
    own = [r["seconds"] for r in records]
    overhead = (wall - start - sum(own)) / len(own)
    out = {"walks_1_worker": walls[1], "walks_2_workers": walls[2],
           "speedup_1_to_2_workers": walls[1]["wall_seconds"] / walls[2]["wall_seconds"],
           "cluster_start_seconds": start, "designs": len(own), "mean_design_seconds": sum(own) / len(own),
           "overhead_per_run_seconds": overhead, "overhead_fraction_of_a_design": overhead / (sum(own) / len(own))}
    print(json.dumps(out, indent=2))
    Path("results").mkdir(exist_ok=True)
    Path("results/bench_batch.json").write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
