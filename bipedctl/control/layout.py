"""One parameter layout ξ with stable names, e.g. ``R.prosthesis.H_hat[1,2]``.

Per stance phase (R then L) and subsystem (spec order) come the family's two blocks, each
row by row: H_i then Ĥ_i (output_pd, (17)-(18)) or K_i1 then K_i2 (state_feedback, (16)).
Both families are written as one law on the raw errors e = (q − q_d(θ), ψ − ψ_d(θ)) and a
rate error ė: u = u*(θ) − K_q(ξ) e − K_v(ξ) ė, where
- output_pd: K_q = kp Y, K_v = kd Y with Y = blockdiag[H_i, Ĥ_i], and ė = de/dt;
- state_feedback: [K_q | K_v] are the columns of K_i1, K_i2 on positions and velocities, and
  ė = (q̇ − q̇_d(θ), ψ̇ − ψ̇_d(θ)) with q̇_d, ψ̇_d the orbit's velocities at θ.
K_q, K_v are block-structured by subsystem, which is the decentralization.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml
from pydantic import ValidationError

from bipedctl.config.controller import FAMILY_KINDS, ControllerSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import load_spec
from bipedctl.config.robot import Subsystem, partition_errors
from bipedctl.model.legs import RobotScale
from bipedctl.model.robot import STANCES, RobotModel


def load_controller(path: str | Path) -> ControllerSpec:
    return load_spec(ControllerSpec, path)


DEFAULT_GAINS = (200.0, 30.0)  # kp [N m/rad], kd [N m s/rad] of the shipped human biped


def resolved_gains(model: RobotModel, spec: ControllerSpec) -> ControllerSpec:
    """``spec`` with kp, kd left open filled in: the human defaults in the robot's units."""
    scale = RobotScale.of(model.spec)
    torque = scale.ratio("mgL")
    fill = {"kp": DEFAULT_GAINS[0] * torque, "kd": DEFAULT_GAINS[1] * torque * scale.ratio("t")}
    return spec.model_copy(update={k: v for k, v in fill.items() if getattr(spec, k) is None})


@dataclass(frozen=True)
class LocalSignals:
    """What subsystem i measures and drives: x_i = (q_i, q̇_i), ψ_i, and its actuators."""

    name: str
    coordinates: list[str]
    actuators: list[str]
    global_variables: list[str]


@dataclass(frozen=True)
class Block:
    phase: str
    subsystem: str
    kind: str  # "H", "H_hat", "K1" or "K2"
    shape: tuple[int, int]
    offset: int
    free: bool


@dataclass(frozen=True)
class Entry:
    """Where ξ_k acts: ∂K_q/∂ξ_k = wq e_row e_colᵀ and ∂K_v/∂ξ_k = wv e_row e_colᵀ."""

    phase: str
    row: int  # actuator
    col: int  # raw-error column: a coordinate, or n + a global variable
    wq: float
    wv: float


def _resolve(model: RobotModel, spec: ControllerSpec, file: str) -> list[LocalSignals]:
    """Each controller subsystem's signals (its own, or the robot's subsystem of that name),
    checked as a partition of the robot's coordinates and actuators."""
    robot_subs, groups = model.spec.subsystems, {}
    for name, sub in spec.subsystems.items():
        base = robot_subs.get(name)
        fields = {}
        for f in ("coordinates", "actuators", "global_variables"):
            val = getattr(sub, f)
            if val is None and base is None:
                raise ConfigError(file, f"subsystems.{name}", f"the robot has no subsystem {name!r} (it has "
                                  f"{sorted(robot_subs)}): give its coordinates and actuators")
            fields[f] = list(val if val is not None else getattr(base, f))
        groups[name] = Subsystem.model_construct(**fields)  # names are checked below
        kinds = FAMILY_KINDS[spec.family]
        for k, kind in enumerate(sub.free or ()):
            if kind not in kinds:
                raise ConfigError(file, f"subsystems.{name}.free[{k}]",
                                  f"{kind!r} is not a block of family {spec.family} (it has {list(kinds)})")
        for ph, blocks in sub.phases.items():
            for kind in FAMILY_KINDS["output_pd"] + FAMILY_KINDS["state_feedback"]:
                if getattr(blocks, kind) is not None and kind not in kinds:
                    raise ConfigError(file, f"subsystems.{name}.phases.{ph}.{kind}",
                                      f"{kind!r} is not a block of family {spec.family} (it has {list(kinds)})")
    errs, _, driver = partition_errors(groups, model.coordinates, set(model.actuators),
                                       model.global_variable_names)
    if errs:
        raise ConfigError(file, *errs[0])
    missing = [a for a in model.actuators if a not in driver]
    if missing:
        raise ConfigError(file, "subsystems", f"actuators driven by no subsystem: {missing}")
    return [LocalSignals(name, g.coordinates, g.actuators, g.global_variables) for name, g in groups.items()]


def _initial(spec: ControllerSpec, loc: LocalSignals) -> dict[str, np.ndarray]:
    """ξ⁰: the outputs are the actuated joints (shape variables), no global feedback."""
    m_i, n_i, v_i = len(loc.actuators), len(loc.coordinates), len(loc.global_variables)
    S = np.zeros((m_i, n_i))
    for a, act in enumerate(loc.actuators):
        S[a, loc.coordinates.index(act)] = 1.0
    if spec.family == "output_pd":
        return {"H": S, "H_hat": np.zeros((m_i, v_i))}
    return {"K1": np.hstack([spec.kp * S, spec.kd * S]), "K2": np.zeros((m_i, 2 * v_i))}


@dataclass
class ControllerLayout:
    model: RobotModel
    spec: ControllerSpec
    subsystems: list[LocalSignals]
    blocks: list[Block]
    xi0: np.ndarray
    # stride feedback M per phase ((n + nψ) × (2n + 2nψ), zero off the subsystems' own blocks;
    # bipedctl.control.stride); empty when the controller has none
    stride: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def build(cls, model: RobotModel, spec: ControllerSpec, file: str = "controller") -> ControllerLayout:
        spec = resolved_gains(model, spec)
        subsystems = _resolve(model, spec, file)
        kinds = FAMILY_KINDS[spec.family]
        blocks, values, off = [], [], 0
        for ph in STANCES:
            for loc in subsystems:
                sub = spec.subsystems[loc.name]
                mats = _initial(spec, loc)
                given = sub.phases.get(ph)
                free_kinds = kinds if sub.free is None else sub.free
                for kind in kinds:
                    val = getattr(given, kind) if given else None
                    if val is not None:
                        arr = np.array(val, dtype=float)
                        if arr.shape != mats[kind].shape:
                            raise ConfigError(file, f"subsystems.{loc.name}.phases.{ph}.{kind}",
                                              f"expected shape {mats[kind].shape}, got {arr.shape}")
                        mats[kind] = arr
                    shape = mats[kind].shape
                    if shape[0] * shape[1] == 0:
                        continue
                    free = kind in free_kinds and ph in sub.free_phases
                    blocks.append(Block(ph, loc.name, kind, shape, off, free))
                    values.append(mats[kind].ravel())
                    off += shape[0] * shape[1]
        layout = cls(model, spec, subsystems, blocks, np.concatenate(values))
        layout._entries = layout._map_entries()
        if spec.stride_feedback:
            layout.stride = layout._stride_from_spec(file)
        return layout

    # -- stride feedback (bipedctl.control.stride) ---------------------------------------
    def error_rows(self, loc: LocalSignals) -> list[int]:
        """Subsystem ``loc``'s rows of the raw errors e = (q − q_d, ψ − ψ_d)."""
        m, n = self.model, self.model.n
        return ([m.coordinates.index(c) for c in loc.coordinates]
                + [n + m.global_variable_names.index(g) for g in loc.global_variables])

    def signal_columns(self, loc: LocalSignals) -> list[int]:
        """Subsystem ``loc``'s columns of the start signals z = (q, q̇, ψ, ψ̇)."""
        m, n, ng = self.model, self.model.n, len(self.model.global_variable_names)
        own = [m.coordinates.index(c) for c in loc.coordinates]
        glob = [m.global_variable_names.index(g) for g in loc.global_variables]
        return own + [n + k for k in own] + [2 * n + g for g in glob] + [2 * n + ng + g for g in glob]

    def stride_shape(self) -> tuple[int, int]:
        n, ng = self.model.n, len(self.model.global_variable_names)
        return n + ng, 2 * (n + ng)

    def stride_pattern(self) -> np.ndarray:
        """Where M may be non-zero: each subsystem's errors from its own start signals."""
        mask = np.zeros(self.stride_shape(), dtype=bool)
        for loc in self.subsystems:
            mask[np.ix_(self.error_rows(loc), self.signal_columns(loc))] = True
        return mask

    def _stride_from_spec(self, file: str) -> dict[str, np.ndarray]:
        out = {}
        for ph in STANCES:
            M = np.zeros(self.stride_shape())
            for loc in self.subsystems:
                rows, cols = self.error_rows(loc), self.signal_columns(loc)
                given = self.spec.subsystems[loc.name].phases.get(ph)
                if given is None or given.stride is None:
                    continue
                arr = np.array(given.stride, dtype=float)
                if arr.shape != (len(rows), len(cols)):
                    raise ConfigError(file, f"subsystems.{loc.name}.phases.{ph}.stride",
                                      f"expected shape {(len(rows), len(cols))} (its errors × its start "
                                      f"signals q, q̇, ψ, ψ̇), got {arr.shape}")
                M[np.ix_(rows, cols)] = arr
            out[ph] = M
        return out

    def with_stride(self, stride: dict[str, np.ndarray]) -> ControllerLayout:
        """This layout with other stride matrices (which must keep the decentralized pattern)."""
        mask = self.stride_pattern()
        for ph, M in stride.items():
            if np.any(np.asarray(M)[~mask]):
                raise ValueError(f"stride matrix of phase {ph} reads another subsystem's signals")
        spec = self.spec.model_copy(update={"stride_feedback": True})
        new = replace(self, spec=spec, stride={ph: np.array(M, dtype=float) for ph, M in stride.items()})
        new._entries = self._entries
        return new

    def with_options(self, **options) -> ControllerLayout:
        """This layout with other law options (``impact_correction``, ``rate_gain_schedule``),
        checked as a controller file's are; ξ's layout is unchanged."""
        try:
            spec = ControllerSpec.model_validate({**self.spec.model_dump(), **options})
        except ValidationError as err:
            e = err.errors()[0]
            raise ConfigError("controller", ".".join(map(str, e["loc"])) or next(iter(options)), e["msg"]) from None
        new = replace(self, spec=spec)
        new._entries = self._entries
        return new

    @property
    def family(self) -> str:
        return self.spec.family

    @property
    def names(self) -> list[str]:
        return [f"{b.phase}.{b.subsystem}.{b.kind}[{i},{j}]"
                for b in self.blocks for i in range(b.shape[0]) for j in range(b.shape[1])]

    @property
    def free(self) -> np.ndarray:
        return np.array([b.offset + k for b in self.blocks if b.free
                         for k in range(b.shape[0] * b.shape[1])], dtype=int)

    def measured(self) -> set[str]:
        """Every coordinate and global variable some subsystem's law reads."""
        return {v for s in self.subsystems for v in (*s.coordinates, *s.global_variables)}

    def local(self, name: str) -> LocalSignals:
        return next(s for s in self.subsystems if s.name == name)

    def _map_entries(self) -> list[Entry]:
        model, n, gv = self.model, self.model.n, self.model.global_variable_names
        kp, kd = self.spec.kp, self.spec.kd
        out = []
        for b in self.blocks:
            loc = self.local(b.subsystem)
            cols = ([model.coordinates.index(c) for c in loc.coordinates] if b.kind in ("H", "K1")
                    else [n + gv.index(g) for g in loc.global_variables])
            for i in range(b.shape[0]):
                row = model.actuators.index(loc.actuators[i])
                for j in range(b.shape[1]):
                    if b.kind in ("H", "H_hat"):
                        out.append(Entry(b.phase, row, cols[j], kp, kd))
                    elif j < len(cols):
                        out.append(Entry(b.phase, row, cols[j], 1.0, 0.0))
                    else:
                        out.append(Entry(b.phase, row, cols[j - len(cols)], 0.0, 1.0))
        return out

    @property
    def parameter_scale(self) -> np.ndarray:
        """The natural unit of each ξ_k, in which a BMI step measures ‖Δξ‖: 1 for the
        dimensionless H_i, Ĥ_i; kp for a position gain and kd for a velocity gain of K_i1, K_i2."""
        return np.array([1.0 if self.family == "output_pd" else e.wq * self.spec.kp + e.wv * self.spec.kd
                         for e in self._entries])

    def entry(self, k: int) -> Entry:
        return self._entries[k]

    def gains(self, xi: np.ndarray, phase: str) -> tuple[np.ndarray, np.ndarray]:
        """K_q, K_v (m × (n + nψ)) of one stance phase: u_fb = −(K_q e + K_v ė)."""
        shape = (len(self.model.actuators), self.model.n + len(self.model.global_variable_names))
        Kq, Kv = np.zeros(shape), np.zeros(shape)
        for k, e in enumerate(self._entries):
            if e.phase == phase:
                Kq[e.row, e.col] += e.wq * xi[k]
                Kv[e.row, e.col] += e.wv * xi[k]
        return Kq, Kv

    def block_matrices(self, xi: np.ndarray) -> list[tuple[Block, np.ndarray, list[str], list[str]]]:
        """Every parameter block of ξ as (block, its matrix, row labels = actuators, column
        labels = the signals it multiplies), for pictures of the gains."""
        out = []
        for b in self.blocks:
            loc = self.local(b.subsystem)
            sig = loc.coordinates if b.kind in ("H", "K1") else loc.global_variables
            cols = (list(sig) if b.kind in ("H", "H_hat")
                    else [*sig, *(f"{c}_dot" for c in sig)])[: b.shape[1]]
            mat = np.asarray(xi[b.offset: b.offset + b.shape[0] * b.shape[1]], dtype=float).reshape(b.shape)
            out.append((b, mat, list(loc.actuators[: b.shape[0]]), cols))
        return out

    def named(self, xi: np.ndarray) -> dict[str, float]:
        return dict(zip(self.names, map(float, xi), strict=True))


def controller_yaml(layout: ControllerLayout, xi: np.ndarray) -> str:
    """The designed controller, accepted as input by analyze, simulate and design."""
    subs = {}
    for name, sub in layout.spec.subsystems.items():
        phases = {}
        for b in layout.blocks:
            if b.subsystem == name:
                val = xi[b.offset: b.offset + b.shape[0] * b.shape[1]].reshape(b.shape)
                phases.setdefault(b.phase, {})[b.kind] = val.tolist()
        if layout.stride:
            loc = layout.local(name)
            for ph, M in layout.stride.items():
                block = M[np.ix_(layout.error_rows(loc), layout.signal_columns(loc))]
                phases.setdefault(ph, {})["stride"] = block.tolist()
        given = sub.model_dump(include={"coordinates", "actuators", "global_variables", "free"},
                               exclude_none=True)
        subs[name] = {**given, "free_phases": list(sub.free_phases), "phases": phases}
    extra = layout.spec.model_dump(include={"impact_correction", "contact_guard", "rate_gain_schedule"},
                                   exclude_none=True)
    if layout.stride:
        extra["stride_feedback"] = True
    if layout.spec.reference_extension != "quadratic":  # files without the key mean quadratic
        extra["reference_extension"] = layout.spec.reference_extension
    return yaml.safe_dump({"family": layout.spec.family, "kp": layout.spec.kp,
                           "kd": layout.spec.kd, **extra, "subsystems": subs}, sort_keys=False)
