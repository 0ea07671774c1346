"""One run of a batch, on whatever process executes it (a Dask worker, or this one): its
inputs written to ``<out>/<run>/inputs/``, the command called in-process through the same
function the CLI calls, its expectations checked and ``<run>/run.json`` written last (a run
without run.json did not finish: a resumed batch runs it again)."""

from __future__ import annotations

import io
import json
import operator
import sys
import threading
import time
import traceback
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

import typer
import yaml

from bipedctl.batch.plan import Run
from bipedctl.config.batch import EXPECT
from bipedctl.config.errors import ConfigError
from bipedctl.poincare.stride import FlowDiverged

RECORD = "run.json"
OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq,
       "!=": operator.ne}
# the headline figures of each command's document, copied into run.json and the summary
HEADLINES = {
    "gait": ("status", "metrics.cmt", "metrics.speed", "metrics.seconds"),
    "analyze": ("initial.spectral_radius", "initial.h2_norm", "fixed_point_residual"),
    "design exp": ("status", "initial.spectral_radius", "final.spectral_radius", "final.h2_norm", "iterations"),
    "design h2": ("status", "initial.h2_norm", "final.h2_norm", "final.spectral_radius", "iterations"),
    "design stride": ("status", "h2_norm.initial", "h2_norm.final", "spectral_radius.final", "iterations"),
    "simulate": ("fall_rate", "controller.steps_completed", "controller.reason", "controller.decay_rate"),
    "robustness": ("worst_fall_rate", "wall_seconds"),
}


def completed_record(out: Path, run: Run) -> dict | None:
    """The run's record when it already completed with the same inputs (resume)."""
    path = out / run.name / RECORD
    if not path.is_file():
        return None
    rec = json.loads(path.read_text())
    return rec if rec.get("key") == run.key and rec.get("status") == "completed" else None


def execute(run: Run, out: Path, upstream: dict[str, dict]) -> dict:
    """Run ``run`` into ``out/<name>``; ``upstream`` holds the records of the runs it needs.
    Never raises: a failure is recorded with its error."""
    folder = out / run.name
    t0 = time.perf_counter()
    record: dict[str, Any] = {"name": run.name, "command": run.command, "key": run.key, "point": run.point,
                              "folder": str(folder)}
    missing = [n for n in run.needs if upstream.get(n, {}).get("status") != "completed"]
    if missing:
        return record | {"status": "skipped", "error": f"needs {', '.join(missing)}, which did not complete",
                         "seconds": 0.0, "expectations": []}
    folder.mkdir(parents=True, exist_ok=True)
    (folder / RECORD).unlink(missing_ok=True)
    try:
        paths = _write_inputs(run, folder)
        with _logged(folder / "log.txt"), _single_threaded():
            code = _call(run, out, folder, paths)
        if not (folder / run.document).is_file():
            raise RuntimeError(f"{run.command} exited with status {code} before writing {run.document} "
                               f"(see {folder / 'log.txt'})")
        doc = json.loads((folder / run.document).read_text())
        record |= {"status": "completed", "exit_code": code, "error": None,
                   "result": {h: _headline(doc, h) for h in HEADLINES[run.command]},
                   "expectations": [check(e, doc) for e in run.expect]}
    except ConfigError as exc:
        record |= {"status": "failed", "error": f"bad input: {exc}", "expectations": []}
    except FlowDiverged as exc:
        record |= {"status": "failed", "error": f"numerical failure: {exc}", "expectations": []}
    except Exception as exc:  # isolated: the other runs go on
        record |= {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "expectations": [],
                   "traceback": traceback.format_exc(limit=8)}
    record["seconds"] = time.perf_counter() - t0
    from bipedctl.cli.common import write_json

    write_json(folder / RECORD, record)
    return record


def _write_inputs(run: Run, folder: Path) -> dict[str, Path]:
    from bipedctl.cli.common import write_atomic

    inputs = {k: dict(v) for k, v in run.inputs.items()}
    paths = {k: folder / "inputs" / f"{k}.yaml" for k in inputs}
    for k in ("controller", "gait"):
        if k in inputs:
            inputs["study"][k] = str(paths[k])
    for k, data in inputs.items():
        write_atomic(paths[k], yaml.safe_dump(data, sort_keys=False))
    return paths


def _call(run: Run, out: Path, folder: Path, paths: dict[str, Path]) -> int:
    """The command's own function (the one the CLI calls, without its exit-2 wrapper);
    returns its exit status (1: did not converge, fell, gait failed)."""
    from bipedctl.cli import analyze, design, gait, robustness, simulate

    study, refs, opts = paths["study"], run.refs, run.options

    def controller(key: str) -> Path | None:
        if f"{key}_run" in refs:
            return out / refs[f"{key}_run"] / "controller.yaml"
        return Path(refs[f"{key}_file"]) if f"{key}_file" in refs else None

    compare = [out / r / "controller.yaml" for r in refs.get("compare_runs", [])] + \
        [Path(f) for f in refs.get("compare_files", [])]
    calls = {
        "gait": lambda: gait.gait.__wrapped__(spec=Path(refs["gait_file"]) if "gait_file" in refs
                                              else Path(yaml.safe_load(study.read_text())["gait"]), out=folder),
        "analyze": lambda: analyze.analyze.__wrapped__(study=study, controller=controller("controller"), out=folder),
        "design exp": lambda: design.exp.__wrapped__(study=study, out=folder, controller=controller("controller")),
        "design h2": lambda: design.h2.__wrapped__(study=study, out=folder, from_=out / refs["from_run"]),
        "design stride": lambda: design.stride.__wrapped__(study=study, out=folder, from_=out / refs["from_run"],
                                                           **opts),
        "simulate": lambda: simulate.simulate.__wrapped__(
            study=study, controller=controller("controller"), compare=compare[0] if compare else None,
            out=folder, **{k: Path(v) if k == "contact" else v for k, v in opts.items()}),
        "robustness": lambda: robustness.robustness.__wrapped__(
            study=study, controller=controller("controller"), compare=compare or None, out=folder,
            workers=1, **{k: Path(v) if k == "grid" else v for k, v in opts.items()}),
    }
    try:
        calls[run.command]()
    except typer.Exit as stop:
        if stop.exit_code == 2:
            raise ConfigError(run.name, "", "the command refused its input") from None
        return stop.exit_code
    return 0


class _PerThread(io.TextIOBase):
    """A console file that writes to this thread's run log when one is set: a Dask worker
    runs a run and, in other threads, the trials that run hands to the cluster (or another
    run), so swapping the shared console's file would send them to a closed log."""

    def __init__(self, stderr: bool) -> None:
        self.stderr, self.local = stderr, threading.local()

    def _target(self):
        # without a run log: the process's stream as it is now (a test runner swaps it)
        return getattr(self.local, "file", None) or (sys.stderr if self.stderr else sys.stdout)

    def write(self, text: str) -> int:
        return self._target().write(text)

    def flush(self) -> None:
        self._target().flush()

    def isatty(self) -> bool:
        return False


@contextmanager
def _logged(path: Path):
    """The command's console output into the run's log.txt (workers have no terminal)."""
    from bipedctl.cli.common import console, err_console

    routers = []
    for c in (console, err_console):
        if not isinstance(c.file, _PerThread):
            c.file = _PerThread(c.stderr)
        routers.append(c.file)
    with path.open("w") as fh:
        for r in routers:
            r.local.file = fh
        try:
            yield
        finally:
            for r in routers:
                r.local.file = None


def _single_threaded():
    """One BLAS thread per task, set at run time (a worker may have loaded numpy before
    bipedctl's import-time default): designs are then reproducible on any worker."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return nullcontext()
    return threadpool_limits(limits=1)


def _headline(doc: dict, dotted: str) -> Any:
    value = lookup(doc, dotted)
    return len(value) if isinstance(value, list) else value  # a design's iterations: their number


def lookup(doc: Any, dotted: str) -> Any:
    """``a.b[2].c`` in a JSON document (None when absent)."""
    for part in dotted.replace("[", ".[").split("."):
        if not part:
            continue
        if part.startswith("["):
            idx = int(part[1:-1])
            doc = doc[idx] if isinstance(doc, list) and -len(doc) <= idx < len(doc) else None
        else:
            doc = doc.get(part) if isinstance(doc, dict) else None
        if doc is None:
            return None
    return doc


def check(expr: str, doc: dict) -> dict:
    """One expectation ``path op number`` against the run's document."""
    path, op, rhs = EXPECT.match(expr).groups()
    value = lookup(doc, path)
    held = isinstance(value, int | float) and OPS[op](float(value), float(rhs))  # a bool reads as 0 / 1
    return {"expect": expr, "value": value, "held": bool(held)}
