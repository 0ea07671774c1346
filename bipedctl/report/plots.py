"""Plots written next to the reports (matplotlib, no display)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MARKERS = "oxs^Dv"


def save_png(fig, path: Path, dpi: int, **kwargs) -> None:
    """Save a figure as a 256-colour PNG: plots have few colours, and the palette image is
    3-4× smaller than matplotlib's RGBA (results/ stays small) with no visible change."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, **kwargs)
    buf.seek(0)
    Image.open(buf).convert("RGB").quantize(colors=256).save(path, optimize=True)


def eigenvalue_plot(path: Path, sets: dict[str, np.ndarray], target: float | None = None,
                    initial: str | None = "initial") -> plt.Figure:
    """Left: the unit circle with every set but ``initial`` at a scale where they are legible
    (and the target radius); right: |λ| on a log axis against arg λ for all sets, so that an
    initial ρ of 91 and a designed 0.67 read on one picture. The legend sits below the axes."""
    inner = {k: v for k, v in sets.items() if k != initial} or sets
    reach = max([1.0, *(float(np.abs(v).max()) for v in inner.values() if v.size)])
    lim = 1.12 * min(reach, 3.0)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.8), gridspec_kw={"width_ratios": [1, 1.25]})
    t = np.linspace(0, 2 * np.pi, 400)
    handles = [ax.plot(np.cos(t), np.sin(t), "k-", lw=0.8, label="unit circle")[0]]
    if target is not None:
        handles.append(ax.plot(target * np.cos(t), target * np.sin(t), "g--", lw=0.8,
                               label=f"target ρ = {target:g}")[0])
        ax2.axhline(target, color="g", ls="--", lw=0.8)
    ax2.axhline(1.0, color="k", lw=0.8)
    for (label, ev), mk in zip(sets.items(), MARKERS, strict=False):
        ev = np.asarray(ev)
        shown = ev[np.abs(ev) <= lim] if label in inner else ev[:0]
        rho = f"ρ = {np.abs(ev).max():.4g}" if ev.size else "no finite model"
        h = ax.plot(shown.real, shown.imag, mk, mfc="none", label=f"{label} ({rho})")[0]
        ax2.semilogy(np.degrees(np.angle(ev)), np.maximum(np.abs(ev), 1e-6), mk, mfc="none", color=h.get_color())
        handles.append(h)
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), xlabel="Re λ", ylabel="Im λ", title="eigenvalues of A")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax2.set(xlim=(-185, 185), xlabel="arg λ [deg]", ylabel="|λ| (log)", title="all eigenvalues, log modulus")
    ax2.grid(alpha=0.3, which="both")
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 4), frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    save_png(fig, path, 120)
    plt.close(fig)
    return fig


def design_progress_plot(path: Path, records: list[dict], target: float | None = None,
                         initial: dict | None = None) -> plt.Figure:
    """ρ, the H2 norm (where finite), ‖Δξ‖ and the trust-region weight w per accepted
    iteration (iteration 0: ``initial``'s ρ and H2; log axes where the range needs them);
    each point marked by its step's solver status (filled: solved to optimality, open:
    anything else, e.g. Ipopt's iteration cap)."""
    start = [initial or {}]
    series = [("ρ(A)", [r.get("spectral_radius") for r in start + records]),
              ("H2 norm", [r.get("h2_norm") for r in start + records]),
              ("‖Δξ‖", [None] + [r["step_norm"] for r in records]),
              ("w", [None] + [r.get("w") for r in records])]
    ok = np.array([True] + [str(r.get("solver_status", "")).startswith(("Solve_Succeeded", "BFGS"))
                            for r in records])
    fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    x = np.arange(len(records) + 1)
    for ax, (label, ys) in zip(axes, series, strict=True):
        y = np.array([np.nan if v is None else v for v in ys], dtype=float)
        y[~np.isfinite(y) | (y <= 0)] = np.nan
        ax.plot(x, y, "-", color="0.6", lw=0.8)
        ax.plot(x[ok], y[ok], "o", color="C0", label="solved")
        ax.plot(x[~ok], y[~ok], "o", mfc="none", color="C3", label="not at optimality")
        finite = y[np.isfinite(y)]
        if finite.size and finite.max() / finite.min() > 10:
            ax.set_yscale("log")
        if label == "ρ(A)":
            ax.axhline(1.0, color="k", lw=0.8)
            if target is not None:
                ax.axhline(target, color="g", ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("iteration")
    axes[-1].xaxis.get_major_locator().set_params(integer=True)
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)
    return fig


def gains_plot(path: Path, blocks: list[tuple[str, np.ndarray, np.ndarray, list[str], list[str], bool]]) -> None:
    """Each parameter block (title, initial, designed, row labels, column labels, free) as
    two annotated heat maps side by side on one colour scale; frozen blocks hatched."""
    rows = len(blocks)
    fig, axes = plt.subplots(rows, 2, figsize=(12, 1.0 + 2.6 * rows), squeeze=False, layout="constrained")
    for (title, before, after, rlab, clab, free), pair in zip(blocks, axes, strict=True):
        vmax = max(float(np.abs(before).max()), float(np.abs(after).max()), 1e-12)
        for ax, mat, which in ((pair[0], before, "initial"), (pair[1], after, "designed")):
            im = ax.imshow(mat, cmap="RdBu_r", vmin=-vmax, vmax=vmax, aspect="auto")
            for (i, j), v in np.ndenumerate(mat):
                ax.text(j, i, f"{v:.2g}", ha="center", va="center", fontsize=7,
                        color="white" if abs(v) > 0.6 * vmax else "black")
            if not free:
                ax.add_patch(plt.Rectangle((-0.5, -0.5), mat.shape[1], mat.shape[0], fill=False,
                                           hatch="//", edgecolor="0.4", lw=0))
            ax.set_xticks(range(mat.shape[1]), clab, rotation=30, ha="right", fontsize=7)
            ax.set_yticks(range(mat.shape[0]), rlab, fontsize=7)
            ax.set_title(f"{title}, {which}" + ("" if free else " (frozen)"), fontsize=9)
        fig.colorbar(im, ax=pair, fraction=0.03)
    save_png(fig, path, 100)  # constrained layout fits it: no second, "tight" draw
    plt.close(fig)


def gait_plots(path: Path, theta: np.ndarray, q: np.ndarray, names: list[str], u: np.ndarray,
               actuators: list[str], t: np.ndarray, swing_height: np.ndarray,
               normal_force: np.ndarray, friction_ratio: np.ndarray) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for i, nm in enumerate(names):
        axes[0, 0].plot(theta, np.degrees(q[i]), label=nm)
    axes[0, 0].set_xlabel("θ [rad]")
    axes[0, 0].set_ylabel("joint angle [deg]")
    axes[0, 0].legend(fontsize=6)
    for j, nm in enumerate(actuators):
        axes[0, 1].plot(theta, u[:, j], label=nm)
    axes[0, 1].set_xlabel("θ [rad]")
    axes[0, 1].set_ylabel("u* [N m]")
    axes[0, 1].legend(fontsize=6)
    axes[1, 0].plot(t, swing_height * 100)
    axes[1, 0].set_xlabel("t [s]")
    axes[1, 0].set_ylabel("swing-foot height [cm]")
    axes[1, 1].plot(t, normal_force, label="normal force [N]")
    ax2 = axes[1, 1].twinx()
    ax2.plot(t, friction_ratio, "r", label="friction ratio")
    axes[1, 1].set_xlabel("t [s]")
    axes[1, 1].set_ylabel("normal force [N]")
    ax2.set_ylabel("|F_t| / F_n")
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)


def simulation_plot(path: Path, model, results: dict, names_of: dict[str, str]) -> None:
    """Phase portraits of the torso angles and the swing hip roll over every step of the
    first walk (the paper's Figs. 4, 6, 7) and the COM-velocity deviation per stride of
    every walk (Fig. 5); ``results`` maps a label to its SimulationResult."""
    from bipedctl.model.legs import leg

    names, n = model.coordinates, model.n
    swing_roll = leg(model.spec, "left").hip_roll
    wanted = [r.name for r in model.spec.base.rotation] + ([swing_roll.name] if swing_roll else [])
    r = results["controller"]
    fig, axes = plt.subplots(1, len(wanted) + 1, figsize=(4 * (len(wanted) + 1), 3.6))
    for ax, c in zip(axes, wanted, strict=False):
        i = names.index(c)
        for x in r.states:
            ax.plot(np.degrees(x[i]), np.degrees(x[n + i]), lw=0.6)
        ax.set_xlabel(f"{c} [deg]")
        ax.set_ylabel("rate [deg/s]")
    for label, res in results.items():
        axes[-1].semilogy(res.com_velocity_deviation + 1e-16, label=names_of.get(label, label))
    axes[-1].set_xlabel("stride")
    axes[-1].set_ylabel("‖v_com − v_com*‖ [m/s]")
    axes[-1].legend()
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)
