"""``bipedctl batch``: a batch file of runs (gait, analyze, design, simulate, robustness),
sweeps and dependencies, on a Dask cluster; or, as shorthand, ``design exp`` (and H2) of
several studies."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.live import Live
from rich.table import Table

from bipedctl.batch.engine import markdown, run_batch, summarize
from bipedctl.batch.plan import Run, load_batch, plan
from bipedctl.cli.common import console, handles_bad_input, is_terminal, write_atomic, write_json, write_page
from bipedctl.config.batch import BatchSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import read_yaml, validate
from bipedctl.config.study import load_study


def _shorthand(studies: list[Path], h2: bool) -> list[Run]:
    """`batch STUDY...`: design exp of each study (and design h2 from it with --h2)."""
    runs, names = [], []
    for path in studies:  # validate every input before any work: bad input writes nothing
        spec, _ = load_study(path)
        if spec.name in names:
            raise ConfigError(str(path), "name", f"two studies are named {spec.name!r}")
        names.append(spec.name)
        runs.append({"name": f"{spec.name}-exp", "command": "design exp", "study": str(path.resolve())})
        if h2:
            runs.append({"name": f"{spec.name}-h2", "command": "design h2", "study": str(path.resolve()),
                         "from": f"{spec.name}-exp"})
    return plan(validate(BatchSpec, {"runs": runs}, "batch"), Path.cwd(), "batch")


def _is_batch_file(paths: list[Path]) -> bool:
    return len(paths) == 1 and "runs" in read_yaml(paths[0])


def _table(rows: dict[str, dict], runs: list[Run]) -> Table:
    t = Table(title="batch")
    for col in ("run", "command", "status", "s"):
        t.add_column(col)
    for r in runs:
        rec = rows.get(r.name)
        status = "running or queued" if rec is None else rec["status"] + (" (cached)" if rec.get("cached") else "")
        t.add_row(r.name, r.command, status, f"{rec['seconds']:.0f}" if rec and rec.get("seconds") else "")
    return t


@handles_bad_input
def batch(inputs: Annotated[list[Path], typer.Argument(help="A batch YAML file, or study YAML files.")],
          out: Annotated[Path, typer.Option("--out")] = Path("out/batch"),
          h2: Annotated[bool, typer.Option(help="Studies: the H2 design after each exp design.")] = False,
          workers: Annotated[int | None, typer.Option(min=1, help="Local Dask workers (default 2).")] = None,
          scheduler: Annotated[str | None, typer.Option(help="A running Dask scheduler, tcp://host:port.")] = None,
          ) -> None:
    """Run a batch: every run in DIR/<run>/, DIR/summary.json and summary.md. Runs are keyed
    by their inputs' content: a re-run skips completed runs and a killed batch resumes.
    Exit 1 when a run failed or an expectation did not hold; 2 for a bad batch file."""
    if _is_batch_file(inputs):
        runs, default_workers = load_batch(inputs[0])
        workers = workers or default_workers or 2
    else:
        runs = _shorthand(inputs, h2)
        workers = workers or 2
    from bipedctl.batch.engine import import_distributed

    import_distributed()  # a missing extra is bad input: exit 2 before anything is written
    console.print(f"batch: {len(runs)} runs on {scheduler or f'{workers} local workers'}; output in {out}")
    rows: dict[str, dict] = {}
    live = Live(_table(rows, runs), console=console, refresh_per_second=2) if is_terminal() else None

    def on_record(rec: dict) -> None:
        rows[rec["name"]] = rec
        if live:
            live.update(_table(rows, runs))
        else:
            tail = f": {rec['error']}" if rec.get("error") else ""
            console.print(f"[{len(rows)}/{len(runs)}] {rec['name']}: {rec['status']}"
                          f"{' (cached)' if rec.get('cached') else ''} {rec.get('seconds') or 0:.1f} s{tail}",
                          highlight=False, soft_wrap=True)

    t0 = time.perf_counter()
    if live:
        with live:
            records = run_batch(runs, out, workers, scheduler, on_record)
    else:
        records = run_batch(runs, out, workers, scheduler, on_record)
    summary = summarize(runs, records, time.perf_counter() - t0)
    write_json(out / "summary.json", summary)
    write_atomic(out / "summary.md", markdown(summary))
    write_page(out)
    console.print(markdown(summary), highlight=False, soft_wrap=True)
    if not summary["ok"]:
        raise typer.Exit(1)
