"""Compiled CasADi functions, cached on disk by a hash of their generated C.

CasADi's own ``jit`` writes its temporaries into the working directory and
recompiles on every run; this keeps everything under the cache directory, so a
second run loads the shared library instead of calling gcc again.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

import casadi as cs
import numpy as np


def cache_dir() -> Path:
    """Root of bipedctl's caches (orbits, compiled code): ``$BIPEDCTL_CACHE`` or ~/.cache/bipedctl."""
    return Path(os.environ.get("BIPEDCTL_CACHE", Path.home() / ".cache" / "bipedctl"))


def compiled(f: cs.Function, flags: tuple[str, ...] = ("-O1",)) -> cs.Function:
    """``f`` as a gcc-compiled external function with the same signature."""
    name = f.name()
    gen = cs.CodeGenerator(name, {"with_header": False})
    gen.add(f)
    source = gen.dump()
    key = hashlib.sha256(source.encode() + " ".join(flags).encode()).hexdigest()[:16]
    folder = cache_dir() / "codegen"
    lib = folder / f"{name}_{key}.so"
    if not lib.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src, out = Path(tmp) / f"{name}.c", Path(tmp) / f"{name}.so"
            src.write_text(source)
            subprocess.run(["gcc", "-shared", "-fPIC", *flags, "-o", str(out), str(src), "-lm"],
                           check=True, capture_output=True)
            os.replace(out, lib)  # atomic: a concurrent run sees a whole library or none
    return cs.external(name, str(lib))


class Buffered:
    """``f`` called through CasADi's copy-free buffer interface: for a hot loop, where a
    plain ``f(x)`` spends ~35 µs per call building and reading DM objects (0.5 µs here).
    Dense inputs and outputs only; ``__call__`` returns fresh arrays."""

    def __init__(self, f: cs.Function) -> None:
        self._buf, self._eval = f.buffer()
        self._args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._res = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        for dst, src in zip(self._args, args, strict=True):
            dst[:] = src
        self._eval()
        return [r.copy() for r in self._res]
