"""``bipedctl batch``: the exponential design (and optionally H2 after it) of many studies,
one folder each, and one summary; for CI and parameter sweeps."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated

import typer

from bipedctl.bmi.iterate import SUCCESS
from bipedctl.cli.common import console, handles_bad_input, write_json, write_page
from bipedctl.cli.design import run_design
from bipedctl.config.errors import ConfigError
from bipedctl.config.study import load_study


@handles_bad_input
def batch(studies: Annotated[list[Path], typer.Argument(help="Study YAML files.")],
          out: Annotated[Path, typer.Option("--out")] = Path("out/batch"),
          h2: Annotated[bool, typer.Option(help="Run the H2 design after each converged exp design.")] = False,
          ) -> None:
    """Run `design exp` (and `design h2` with --h2) on every study; DIR/summary.json lists
    status, spectral radius and H2 norm per study. Exit 1 if any design did not converge."""
    names = []
    for path in studies:  # validate every input before any work: bad input writes nothing
        spec, _ = load_study(path)
        if spec.name in names:
            raise ConfigError(str(path), "name", f"two studies are named {spec.name!r}")
        names.append(spec.name)
    rows = []
    for path, name in zip(studies, names, strict=True):
        for kind in ("exp", "h2") if h2 else ("exp",):
            if kind == "h2" and rows[-1]["status"] not in SUCCESS:
                break
            folder = out / f"{name}-{kind}"
            console.rule(f"{name}: design {kind}")
            t0 = time.perf_counter()
            start = out / f"{name}-exp" / "controller.yaml" if kind == "h2" else None
            try:
                run_design(kind, path, folder, start, {}, False)
            except typer.Exit as stop:
                if stop.exit_code not in (0, 1):
                    raise
            rep = json.loads((folder / "report.json").read_text())
            rows.append({"study": name, "kind": kind, "status": rep["status"], "reason": rep["reason"],
                         "iterations": len(rep["iterations"]),
                         "initial_spectral_radius": rep["initial"]["spectral_radius"],
                         "spectral_radius": rep["final"]["spectral_radius"],
                         "h2_norm": rep["final"]["h2_norm"], "seconds": time.perf_counter() - t0,
                         "folder": str(folder)})
    write_json(out / "summary.json", {"designs": rows})
    write_page(out)
    for r in rows:
        h2 = "—" if r["h2_norm"] is None else f"{r['h2_norm']:.4g}"  # null: not finite (unstable)
        console.print(f"{r['study']:<32} {r['kind']:<4} {r['status']:<14} ρ {r['initial_spectral_radius']:.4g} → "
                      f"{r['spectral_radius']:.4g}  H2 {h2}  {r['seconds']:.0f} s", highlight=False)
    if any(r["status"] not in SUCCESS for r in rows):
        raise typer.Exit(1)
