"""Execute planned runs on ``dask.distributed``: a LocalCluster of N single-threaded worker
processes, or an existing cluster at a scheduler address (its workers must see ``out`` on a
shared file system). Each run is one task that waits for the runs it needs; a run whose
record shows it completed with the same content key is not run again (resume)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from bipedctl.batch.execute import completed_record, execute
from bipedctl.batch.plan import Run
from bipedctl.config.errors import ConfigError


def import_distributed():
    """The ``distributed`` package, or a ConfigError naming the extra that installs it."""
    try:
        import distributed
    except ImportError:
        raise ConfigError("--workers", "", "batch files run on Dask: pip install 'bipedctl[cluster]'") from None
    return distributed


def run_batch(runs: list[Run], out: Path, workers: int = 2, scheduler: str | None = None,
              on_record: Callable[[dict], None] | None = None) -> list[dict]:
    """The records of every run, in the batch's order (cached ones included)."""
    distributed = import_distributed()
    records: dict[str, dict] = {}
    for r in runs:
        rec = completed_record(out, r)
        if rec is not None:
            records[r.name] = rec | {"cached": True}
            if on_record:
                on_record(records[r.name])
    todo = [r for r in runs if r.name not in records]
    if todo:
        out = out.resolve()
        with _client(distributed, workers, scheduler) as client:
            futures: dict[str, object] = {}
            for r in todo:  # runs are in dependency order: upstream futures exist already
                upstream = {n: futures.get(n, records.get(n)) for n in r.needs}
                futures[r.name] = client.submit(execute, r, out, upstream, key=f"{r.name}-{r.key}", pure=False)
            for fut in distributed.as_completed(list(futures.values())):
                rec = fut.result()
                records[rec["name"]] = rec | {"cached": False}
                if on_record:
                    on_record(records[rec["name"]])
    return [records[r.name] for r in runs]


def _client(distributed, workers: int, scheduler: str | None):
    if scheduler:
        try:
            return distributed.Client(scheduler, timeout="20s")
        except OSError as exc:
            raise ConfigError("--scheduler", "", f"no Dask scheduler at {scheduler}: {exc}") from None
    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
    return _Owned(distributed.Client(cluster), cluster)


class _Owned:
    """A client that closes its own LocalCluster with it."""

    def __init__(self, client, cluster) -> None:
        self.client, self.cluster = client, cluster

    def __enter__(self):
        return self.client

    def __exit__(self, *exc) -> None:
        self.client.close()
        self.cluster.close()


def summarize(runs: list[Run], records: list[dict], wall: float) -> dict:
    """summary.json: every run's status, headline figures and expectations; ``ok`` when all
    runs completed with exit status 0 (or with expectations, all held)."""
    rows = []
    for r, rec in zip(runs, records, strict=True):
        held = [e["held"] for e in rec.get("expectations", [])]
        ok = rec["status"] == "completed" and (all(held) if held else rec.get("exit_code") == 0)
        rows.append({"name": r.name, "command": r.command, "point": r.point, "status": rec["status"],
                     "exit_code": rec.get("exit_code"), "ok": ok, "cached": rec.get("cached", False),
                     "seconds": rec.get("seconds"), "result": rec.get("result"), "error": rec.get("error"),
                     "expectations": rec.get("expectations", []), "folder": r.name})
    return {"runs": rows, "ok": all(row["ok"] for row in rows), "wall_seconds": wall}


def markdown(summary: dict) -> str:
    """summary.md: one table row per run."""
    lines = ["| run | command | status | result | expectations | s |", "|---|---|---|---|---|---|"]
    for row in summary["runs"]:
        res = ", ".join(f"{k} {_fmt(v)}" for k, v in (row["result"] or {}).items())
        exp = "; ".join(f"{'✓' if e['held'] else '✗'} {e['expect']} ({_fmt(e['value'])})" for e in row["expectations"])
        status = row["status"] + (" (cached)" if row["cached"] else "")
        if row["error"]:
            status += f": {row['error'][:80]}"
        lines.append(f"| {row['name']} | {row['command']} | {status} | {res} | {exp} | {_fmt(row['seconds'])} |")
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items()) + "}"
    return "—" if v is None else str(v)

