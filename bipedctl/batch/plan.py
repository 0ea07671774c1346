"""A batch file → concrete runs: sweeps expanded, study fields overridden (in memory, each
derived file validated), dependencies resolved and every run keyed by its inputs' content.

Nothing is written here: a bad batch file is a ConfigError before any work (exit 2)."""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bipedctl import __version__
from bipedctl.config.batch import DESIGNS, LINKED, BatchSpec, RunSpec
from bipedctl.config.controller import ControllerSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.gait import GaitSpec
from bipedctl.config.loader import config_path, load_spec, read_yaml, validate
from bipedctl.config.study import StudySpec

DOCUMENT = {"gait": "report.json", "analyze": "report.json", "design exp": "report.json",
            "design h2": "report.json", "design stride": "report.json", "simulate": "summary.json",
            "robustness": "robustness.json"}
STUDY_PATHS = ("robot", "gait", "controller", "orbit")
OPTION_FILES = ("contact", "grid")


@dataclass(frozen=True)
class Run:
    """One concrete run. ``inputs`` are the derived spec files the run writes into
    ``<run>/inputs/`` (study, and controller or gait when a field of theirs is overridden);
    ``refs`` the runs whose designs it uses (controller, compare, from)."""

    name: str
    command: str
    key: str
    inputs: dict[str, dict]
    refs: dict[str, Any]  # "controller": run name or file, "compare": [...], "from": run name, "gait": file
    options: dict[str, Any]
    expect: tuple[str, ...]
    point: dict[str, Any] = field(default_factory=dict)  # the sweep's values
    # every study override applied: the named design's (inherited), the run's `set`, its point
    overrides: dict[str, Any] = field(default_factory=dict)

    @property
    def needs(self) -> list[str]:
        return upstream_runs(self.refs)

    @property
    def document(self) -> str:
        return DOCUMENT[self.command]


def upstream_runs(refs: dict[str, Any]) -> list[str]:
    """The names of the runs whose outputs a run reads."""
    return [refs[k] for k in ("controller_run", "from_run") if k in refs] + list(refs.get("compare_runs", []))


def load_batch(path: Path) -> tuple[list[Run], int | None]:
    """The runs of a batch file, in an order where every run follows the ones it needs, and
    the file's default number of workers."""
    spec = load_spec(BatchSpec, path)
    return plan(spec, path.resolve().parent, str(path)), spec.workers


def plan(spec: BatchSpec, root: Path, file: str) -> list[Run]:
    """The concrete runs of a validated batch (paths relative to ``root``; errors name ``file``).

    A run that names a swept run by its base name, or a run expanded over one, is expanded over
    the same points; every run inherits the study overrides of the design it names (controller
    or from), so a walk or H2 design of a swept gait's design runs on that gait."""
    names = {r.name: r for r in spec.runs}
    points = {r.name: _points(r) for r in spec.runs}
    runs: dict[str, Run] = {}
    lineage: dict[str, str | None] = {}  # the swept run a batch run is expanded over (None: not)
    suffixes: dict[str, list[str]] = {}  # its runs' name suffixes after expansion
    for r in _ordered(spec.runs, names, file):
        where = f"runs[{spec.runs.index(r)}]"
        upstream, lineage[r.name] = _expanded_upstream(r, names, lineage, suffixes, f"{file}: {where}")
        if r.sweep:
            lineage[r.name] = r.name
        suffixes[r.name] = []
        for up_suffix, (suffix, point) in itertools.product(upstream, points[r.name]):
            name = r.name + up_suffix + suffix
            if name in runs:
                raise ConfigError(file, f"{where}.name", f"the run name {name!r} appears twice after expansion")
            runs[name] = _concrete(r, name, up_suffix, point, names, lineage, runs, root, spec.study,
                                   f"{file}: {where}")
            suffixes[r.name].append(up_suffix + suffix)
    return list(runs.values())


def _points(r: RunSpec) -> list[tuple[str, dict]]:
    """(name suffix, {field: value}) per point of the run's sweep (one point without one)."""
    if not r.sweep:
        return [("", {})]
    fields = list(r.sweep)
    out = []
    for values in itertools.product(*(r.sweep[f] for f in fields)):
        point = dict(zip(fields, values, strict=True))
        out.append(("".join(f"-{f.split('.')[-1]}{v}" for f, v in point.items()), point))
    return out


def _references(r: RunSpec) -> list[str]:
    return [x for x in (r.controller, r.from_, *r.compare) if x]


def _ordered(specs: list[RunSpec], names: dict, file: str) -> list[RunSpec]:
    """Topological order of the runs by their references to other runs (cycles are errors)."""
    done: list[RunSpec] = []
    state: dict[str, str] = {}

    def visit(r: RunSpec, chain: list[str]) -> None:
        if state.get(r.name) == "done":
            return
        if state.get(r.name) == "visiting":
            raise ConfigError(file, "runs", "a cycle of dependencies: " + " → ".join([*chain, r.name]))
        state[r.name] = "visiting"
        for ref in _references(r):
            base = _base(ref, names)
            if base:
                visit(names[base], [*chain, r.name])
        state[r.name] = "done"
        done.append(r)

    for r in specs:
        visit(r, [])
    return done


def _base(ref: str, names: dict[str, RunSpec]) -> str | None:
    """The batch-file run a reference names: itself, or the swept run of a point's name
    ("exp-w0.1" → "exp")."""
    if ref in names:
        return ref
    return next((b for b, r in names.items() if r.sweep and ref.startswith(b + "-")), None)


def _expanded_upstream(r: RunSpec, names: dict, lineage: dict, suffixes: dict,
                       where: str) -> tuple[list[str], str | None]:
    """The name suffixes the run is expanded over (those of the expanded runs it names by
    their base names, all of one sweep; or just "") and that sweep's run."""
    refs = [ref for ref in _references(r) if ref in names and lineage.get(ref)]
    sweeps = {lineage[ref] for ref in refs}
    if len(sweeps) > 1:
        raise ConfigError(where, "", f"refers to runs of {len(sweeps)} sweeps ({', '.join(sorted(sweeps))}): "
                                     "name the concrete runs")
    if not refs:
        return [""], None
    return suffixes[refs[0]], sweeps.pop()


def _concrete(r: RunSpec, name: str, up_suffix: str, point: dict, names: dict, lineage: dict,
              done: dict[str, Run], root: Path, default_study: str | None, where: str) -> Run:
    def resolve(ref: str | None, key: str):
        """A run name (base name of a swept run: the point's), else a file relative to the batch."""
        if ref is None:
            return {}
        concrete = ref + up_suffix if ref in names and lineage.get(ref) else ref
        if concrete in done:
            return {f"{key}_run": concrete}
        if ref in names:
            raise ConfigError(where, key, f"run {concrete!r} does not exist")
        path = (root / ref).resolve()
        if not path.is_file():
            raise ConfigError(where, key, f"{ref!r} is neither a run of this batch nor a file")
        return {f"{key}_file": str(path)}

    refs: dict[str, Any] = resolve(r.controller, "controller") | resolve(r.from_, "from")
    cmp = [resolve(c, "compare") for c in r.compare]
    refs["compare_runs"] = [c["compare_run"] for c in cmp if "compare_run" in c]
    refs["compare_files"] = [c["compare_file"] for c in cmp if "compare_file" in c]
    if r.gait:
        refs["gait_file"] = str((root / r.gait).resolve())
    for k in ("controller_run", "from_run"):
        if k in refs and done[refs[k]].command not in DESIGNS:
            raise ConfigError(where, k.split("_")[0], f"run {refs[k]!r} is a {done[refs[k]].command}, not a design")
    if "from_run" in refs and r.command == "design h2" and done[refs["from_run"]].command != "design exp":
        raise ConfigError(where, "from", f"run {refs['from_run']!r} is not an exp design")
    options = {k: str((root / v).resolve()) if k in OPTION_FILES else v for k, v in r.options.items()}
    for k in OPTION_FILES:
        if k in options and not Path(options[k]).is_file():
            raise ConfigError(where, f"options.{k}", f"file not found: {r.options[k]}")
    study = r.study or default_study
    design = refs.get("controller_run") or refs.get("from_run")
    overrides = {**(done[design].overrides if design else {}), **r.set, **point}
    inputs = derived_inputs(root / study if study else config_path("studies", "biped3d-exp"), overrides, where)
    key = _key(r.command, inputs, refs, options, [done[n].key for n in upstream_runs(refs)])
    return Run(name, r.command, key, inputs, refs, options, tuple(r.expect), point, overrides)


def derived_inputs(study_path: Path, overrides: dict[str, Any], where: str) -> dict[str, dict]:
    """The study (and its controller or gait when overridden) as validated dicts with absolute
    paths: {"study": …, "controller": …?, "gait": …?}."""
    study = read_yaml(study_path)
    base = study_path.resolve().parent
    for k in STUDY_PATHS:
        if study.get(k):
            study[k] = str((base / study[k]).resolve())
    files: dict[str, dict] = {"study": study}
    for dotted, value in overrides.items():
        head, _, rest = dotted.partition(".")
        if head in LINKED and rest:
            if head not in files:
                files[head] = _linked(study[head], head)
            _assign(files[head], rest, value)
        else:
            _assign(study, dotted, value)
    models = {"study": StudySpec, "controller": ControllerSpec, "gait": GaitSpec}
    for kind, data in files.items():
        validate(models[kind], data, f"{where} ({kind} with {', '.join(overrides) or 'no overrides'})")
    return files


def _linked(path: str, kind: str) -> dict:
    data = read_yaml(path)
    if kind == "gait" and data.get("robot"):  # a gait names its robot relative to itself
        data["robot"] = str((Path(path).parent / data["robot"]).resolve())
    return data


def _assign(data: dict, dotted: str, value: Any) -> None:
    *parents, last = dotted.split(".")
    for p in parents:
        data = data.setdefault(p, {})
        if not isinstance(data, dict):
            raise ConfigError("batch", dotted, f"{p!r} is not a mapping")
    data[last] = copy.deepcopy(value)


def _key(command: str, inputs: dict, refs: dict, options: dict, upstream: list[str]) -> str:
    """Content hash of everything a run reads: the derived specs, the bytes of every file
    they name, the option files, the referenced files and the upstream runs' keys."""
    files = set()
    for data in inputs.values():
        files |= {data[k] for k in STUDY_PATHS if isinstance(data.get(k), str)}
    files |= {v for k, v in refs.items() if k.endswith("_file")} | set(refs.get("compare_files", []))
    files |= {options[k] for k in OPTION_FILES if k in options}
    digest = {p: hashlib.sha256(Path(p).read_bytes()).hexdigest() if Path(p).is_file() else None
              for p in sorted(files)}
    text = json.dumps({"version": __version__, "command": command, "inputs": inputs, "options": options,
                       "refs": refs, "files": digest, "upstream": upstream}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
