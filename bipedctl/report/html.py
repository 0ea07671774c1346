"""One self-contained HTML page per output folder: its figures (embedded PNG), a summary
table from its JSON report, the inputs' hashes and the command line. No network: no
external scripts, styles, fonts or images."""

from __future__ import annotations

import base64
import json
from html import escape
from pathlib import Path

REPORTS = ("report.json", "summary.json", "robustness.json")  # the first found is the folder's
FIGURE_ORDER = ("eigenvalues", "progress", "gains", "gait", "simulation", "robustness")
STYLE = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}
th{background:#f2f2f2;text-align:left}img{max-width:100%;border:1px solid #eee}code{font-size:90%}
.bad{color:#b00}.good{color:#070}"""


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if v is None:
        return "—"
    return str(v)


def _scalars(data: dict, prefix: str = "", depth: int = 2) -> list[tuple[str, str]]:
    """The report's scalar fields (nested dicts to ``depth``), skipping bulky lists."""
    rows = []
    for k, v in data.items():
        key = f"{prefix}{k}"
        if k == "provenance":
            continue
        if isinstance(v, dict) and depth > 1:
            rows += _scalars(v, f"{key}.", depth - 1)
        elif isinstance(v, str | int | float | bool) or v is None:
            rows.append((key, _fmt(v)))
    return rows


KEY_FIELDS = ("study", "status", "reason", "initial.spectral_radius", "final.spectral_radius",
              "initial.h2_norm", "final.h2_norm", "seconds", "fixed_point_residual", "model", "steps",
              "controller.reason", "controller.steps", "compare.reason", "compare.steps",
              "metrics.step_length", "metrics.speed", "metrics.cmt", "metrics.solver_status",
              "worst_fall_rate", "wall_seconds")


def _counts(data: dict) -> list[tuple[str, str]]:
    out = []
    if isinstance(data.get("iterations"), list):
        out.append(("iterations", str(len(data["iterations"]))))
    if isinstance(data.get("cells"), dict):
        out.append(("cells", str(len(data["cells"]))))
    return out


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell}</td>" for cell in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _robustness_table(data: dict) -> str:
    ctrls = data.get("controllers") or []
    names = [c if isinstance(c, str) else c.get("name", str(c)) for c in ctrls]
    rows = []
    for cell, per in data.get("cells", {}).items():
        row = [escape(cell)]
        for name in names or list(per):
            r = per.get(name, {})
            rate = r.get("fall_rate")
            cls = "good" if rate == 0 else "bad"
            row.append(f'<span class="{cls}">{_fmt(rate)}</span> ({_fmt(r.get("mean_steps"))} steps)')
        rows.append(row)
    return "<h2>Fall rate per cell</h2>" + _table(["cell", *(names or [])], rows)


def _batch_table(folder: Path, data: dict) -> str:
    rows = []
    for r in data.get("designs", []):
        run = Path(r.get("folder", ""))
        page = run / "report.html"
        link = (f'<a href="{escape(str(page.relative_to(folder)) if page.is_relative_to(folder) else page.name)}">'
                f'{escape(run.name)}</a>' if page.is_file() else escape(run.name))
        rows.append([link, escape(str(r.get("kind"))), escape(str(r.get("status"))),
                     _fmt(r.get("initial_spectral_radius")), _fmt(r.get("spectral_radius")), _fmt(r.get("h2_norm"))])
    return "<h2>Runs</h2>" + _table(["run", "kind", "status", "ρ initial", "ρ final", "H2"], rows)


def _figures(folder: Path) -> str:
    def rank(p: Path) -> tuple[int, str]:
        return next((i for i, k in enumerate(FIGURE_ORDER) if p.stem.startswith(k)), 99), p.name

    pngs = sorted((p for p in folder.glob("*.png") if not p.stem.startswith("page")), key=rank)
    out = []
    for p in pngs:
        data = base64.b64encode(p.read_bytes()).decode()
        out.append(f'<h3>{escape(p.name)}</h3><img alt="{escape(p.stem)}" src="data:image/png;base64,{data}">')
    return "".join(out)


def report_page(folder: Path) -> str:
    """The page of ``folder`` (a gait, analyze, design, simulate, robustness or batch output)."""
    name = next((n for n in REPORTS if (folder / n).is_file()), None)
    data = json.loads((folder / name).read_text()) if name else {}
    title = f"bipedctl: {folder.name}"
    parts = [f"<h1>{escape(title)}</h1>"]
    if name == "robustness.json":
        parts.append(_robustness_table(data))
    if "designs" in data:
        parts.append(_batch_table(folder, data))
    rows = _scalars(data)
    key = [r for r in rows if r[0] in KEY_FIELDS] + _counts(data)
    if key:
        cells = [[escape(k), f"<b>{escape(v)}</b>"] for k, v in key]
        parts.append("<h2>Result</h2>" + _table(["quantity", "value"], cells))
    parts.append("<h2>Figures</h2>" + (_figures(folder) or "<p>none</p>"))
    if rows:
        parts.append(f"<details><summary>every field of {escape(name)}</summary>"
                     + _table(["field", "value"], [[escape(k), escape(v)] for k, v in rows]) + "</details>")
    prov = data.get("provenance", {})
    if prov:
        inputs = [[escape(k), f"<code>{escape(str(v))}</code>"] for k, v in prov.get("inputs", {}).items()]
        parts.append("<h2>Inputs (content hashes)</h2>" + _table(["file", "sha256[:16]"], inputs))
        if prov.get("command"):
            parts.append(f"<h2>Command</h2><p><code>{escape(' '.join(prov['command']))}</code></p>")
        pk = [[escape(k), escape(str(v))] for k, v in prov.get("packages", {}).items()]
        parts.append("<h2>Versions</h2>" + _table(["package", "version"],
                                                 [["bipedctl", escape(str(prov.get("bipedctl")))], *pk]))
    body = "\n".join(parts)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>'
            f"<style>{STYLE}</style></head><body>\n{body}\n</body></html>\n")
