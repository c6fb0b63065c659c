"""Publication figures of results and parameter sweeps (matplotlib, headless).

Every figure is saved twice, as PNG (``DPI`` = 150 dots per inch, exact pixel size
``FIGSIZE_* × DPI``) and as vector PDF (TrueType fonts embedded), each atomically through
:func:`shellfriction.io.atomic_path`. A ``path`` argument is the file name without suffix (a
``.png`` / ``.pdf`` suffix is stripped), and every function returns the written paths
``[png, pdf]``.

Figures are built with :class:`matplotlib.figure.Figure` directly (Agg for PNG, the PDF backend
for PDF), never through ``pyplot``: nothing is registered in pyplot's figure manager (so nothing
stays open and nothing needs closing), no GUI backend is ever touched, and the process-wide
backend is left alone — this works on a headless machine and inside a notebook alike. The style
(:data:`STYLE`) is applied with ``matplotlib.rc_context`` only while a figure is built and saved.

matplotlib is the optional extra ``shellfriction[plot]``; it is imported when a function is
called.

Notation: x² = θ (rad) is the angular coordinate along the contact curve, x³ (m) the distance
along its outward normal; u² (rad) is the contravariant tangential displacement, u³ (m) the
normal one, (y, z) (m) the physical cross-section.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .io import atomic_path, package_version

__all__ = ["DPI", "STYLE", "FIGSIZE_FIELDS", "FIGSIZE_CONTACT", "FIGSIZE_SWEEP", "plot_fields",
           "plot_contact", "plot_sweep", "plot_result"]

DPI = 150
#: figure sizes in inches (width, height); PNG pixel size = round(size * DPI)
FIGSIZE_FIELDS = (6.4, 6.4)
FIGSIZE_CONTACT = (6.4, 5.0)
FIGSIZE_SWEEP = (6.4, 4.0)

STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "figure.titlesize": 10,
    "lines.linewidth": 1.3,
    "lines.markersize": 3.5,
    "axes.linewidth": 0.8,
    "pdf.fonttype": 42,       # embed TrueType: text stays text in the PDF
    "ps.fonttype": 42,
    "savefig.dpi": DPI,
    "image.cmap": "viridis",
}

_SHADE = "#f4a582"            # limiting-equilibrium shading
_MODEL_LABEL = {"shell": "Model A (shell)", "two-body": "Model B (two-body)"}
_PARAM_UNITS = {"a": "m", "b": "m", "L": "m", "h": "m", "E": "Pa", "E_bar": "Pa",
                "tau_0": "N/m²", "tau_max": "N/m²", "f0_3": "N/m³", "epsilon": "m",
                "nu": "–", "nu_bar": "–", "nu_F": "–", "N2": "–", "N3": "–", "N3_body": "–",
                "delta_tau": "–", "delta_b": "–", "delta_h": "–", "delta_E": "–",
                "delta_nu": "–"}


def _mpl():
    try:
        import matplotlib
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError("plotting needs matplotlib: install shellfriction[plot]  "
                          "(pip install 'shellfriction[plot]')") from exc
    return matplotlib, Figure


def _base(path) -> Path:
    p = Path(path)
    return p.with_suffix("") if p.suffix.lower() in (".png", ".pdf") else p


def _new_figure(figsize):
    _, Figure = _mpl()
    return Figure(figsize=figsize, dpi=DPI, layout="constrained")


def _save(fig, path) -> list[Path]:
    """Save ``fig`` as <path>.png (DPI) and <path>.pdf atomically; free the figure."""
    base = _base(path)
    png, pdf = Path(f"{base}.png"), Path(f"{base}.pdf")
    soft = f"shellfriction {package_version()}"
    try:
        with atomic_path(png) as tmp:
            fig.savefig(tmp, format="png", dpi=DPI, metadata={"Software": soft})
        with atomic_path(pdf) as tmp:
            fig.savefig(tmp, format="pdf", metadata={"Creator": soft})
    finally:
        fig.clear()
    return [png, pdf]


def _model_label(result) -> str:
    return _MODEL_LABEL.get(result.model, str(result.model))


def _norm_and_cmap(arrays):
    """Symmetric diverging colours for a signed field, sequential for a one-signed one."""
    from matplotlib.colors import Normalize

    vals = np.concatenate([np.asarray(a, float).ravel() for a in arrays])
    vals = vals[np.isfinite(vals)]
    lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 0.0)
    if lo < 0 < hi:
        m = max(-lo, hi)
        return Normalize(-m, m), "RdBu_r"
    if lo == hi:                                    # constant (e.g. zero) field
        d = abs(lo) * 1e-3 or 1.0
        return Normalize(lo - d, hi + d), "viridis"
    return Normalize(lo, hi), "viridis"


def _pi_ticks(ax, x):
    """Ticks at multiples of π/4 on an angular x axis."""
    lo, hi = float(np.min(x)), float(np.max(x))
    names = {-4: "−π", -3: "−3π/4", -2: "−π/2", -1: "−π/4", 0: "0", 1: "π/4", 2: "π/2",
             3: "3π/4", 4: "π"}
    ks = [k for k in range(-4, 5) if lo - 1e-9 <= k * math.pi / 4 <= hi + 1e-9]
    if len(ks) >= 3:
        ax.set_xticks([k * math.pi / 4 for k in ks], [names[k] for k in ks])


# ========================================================================== field on section
def plot_fields(result, path) -> list[Path]:
    """u² (rad) and u³ (m) of the foundation over the physical cross-section (y, z), one panel
    and one colourbar each (Gouraud-shaded on the nodes); for Model B the overlying body's v²,
    v³ are drawn on the same panels (outside the contact curve) with the same colour scale.
    The contact curve is drawn in black. Returns ``[png, pdf]``."""
    matplotlib, _ = _mpl()
    body = result.body
    with matplotlib.rc_context(STYLE):
        fig = _new_figure(FIGSIZE_FIELDS)
        axes = fig.subplots(2, 1, sharex=True)
        Y, Z = np.asarray(result.X[0]), np.asarray(result.X[1])
        comps = [(0, "2", "rad", "tangential (contravariant)"), (1, "3", "m", "normal")]
        for ax, (k, idx, unit, what) in zip(axes, comps):
            fields = [np.asarray(result.u[k])]
            if body is not None:
                fields.append(np.asarray(body["v"][k]))
            norm, cmap = _norm_and_cmap(fields)
            mesh = ax.pcolormesh(Y, Z, fields[0], shading="gouraud", norm=norm, cmap=cmap)
            if body is not None:
                BX = np.asarray(body["X"])
                ax.pcolormesh(BX[0], BX[1], fields[1], shading="gouraud", norm=norm, cmap=cmap)
                label = f"$u^{idx}$ (foundation), $v^{idx}$ (body)  [{unit}]"
                title = f"{what} displacement: foundation and body"
            else:
                label = f"$u^{idx}$  [{unit}]"
                title = f"{what} displacement $u^{idx}$ of the foundation"
            ax.plot(Y[:, -1], Z[:, -1], color="k", lw=0.7)
            cb = fig.colorbar(mesh, ax=ax, shrink=0.9, pad=0.02)
            cb.set_label(label)
            cb.formatter.set_powerlimits((-2, 3))
            cb.update_ticks()
            ax.set_aspect("equal")
            ax.set_title(title)
            ax.set_ylabel("$z$ (m)")
        axes[-1].set_xlabel("$y$ (m)")
        fig.suptitle(f"{_model_label(result)}: displacement on the cross-section "
                     "($x^2 = \\theta$ along the contact curve)")
        return _save(fig, path)


# ============================================================================ contact curve
def _spans(x2, intervals):
    """Shaded extent of each limiting interval: its nodes ± half a grid step (clipped)."""
    x2 = np.asarray(x2, float)
    half = 0.5 * float(np.median(np.diff(x2))) if len(x2) > 1 else 0.0
    lo, hi = float(x2.min()), float(x2.max())
    return [(max(a - half, lo), min(b + half, hi)) for a, b in intervals]


def plot_contact(result, path) -> list[Path]:
    """u² (rad) and u³ (m) along the contact curve against x² = θ (two stacked axes), the
    limiting-equilibrium intervals (``result.limiting_intervals()``, each node ± half a grid
    step) shaded; the bonded (unconstrained) solution dashed if ``u_bonded`` is present and, for
    Model B, the body's trace v², v³ at x³ = 0 dotted. Returns ``[png, pdf]``."""
    matplotlib, _ = _mpl()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    c = result.contact
    x2 = np.asarray(c["x2"], float)
    state = np.asarray(c["state"])
    spans = _spans(x2, result.limiting_intervals())
    with matplotlib.rc_context(STYLE):
        fig = _new_figure(FIGSIZE_CONTACT)
        axes = fig.subplots(2, 1, sharex=True)
        for ax, (k, idx, unit) in zip(axes, [(0, "2", "rad"), (1, "3", "m")]):
            for a, b in spans:
                ax.axvspan(a, b, color=_SHADE, alpha=0.45, lw=0, zorder=0)
            ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
            y = np.asarray(c[f"u{idx}"], float)
            ax.plot(x2, y, color="C0", zorder=3)
            ax.plot(x2[state == 0], y[state == 0], "o", color="C0", mfc="white", zorder=4)
            ax.plot(x2[state == 1], y[state == 1], "o", color="C3", zorder=4)
            if result.u_bonded is not None:
                ax.plot(result.x2, np.asarray(result.u_bonded[k])[:, -1], "--", color="0.25",
                        lw=1.0, zorder=2)
            if result.body is not None:
                ax.plot(result.x2, np.asarray(result.body["v"][k])[:, 0], ":", color="C2",
                        lw=1.4, zorder=2)
            ax.set_ylabel(f"$u^{idx}$ ({unit})")
            ax.yaxis.get_major_formatter().set_powerlimits((-2, 3))
            ax.set_xlim(x2.min(), x2.max())
        axes[-1].set_xlabel("$x^2 = \\theta$ (rad)")
        _pi_ticks(axes[-1], x2)
        handles = [
            Line2D([], [], color="C0", label="solution on $x^3 = 0$"),
            Line2D([], [], ls="none", marker="o", color="C0", mfc="white", label="bonded"),
            Line2D([], [], ls="none", marker="o", color="C3", label="limiting equilibrium"),
            Patch(facecolor=_SHADE, alpha=0.45, label="limiting-equilibrium interval"),
        ]
        if result.u_bonded is not None:
            handles.append(Line2D([], [], ls="--", color="0.25", lw=1.0,
                                  label="bonded solution (no friction limit)"))
        if result.body is not None:
            handles.append(Line2D([], [], ls=":", color="C2", lw=1.4,
                                  label="body trace $v^2, v^3$"))
        fig.legend(handles=handles, loc="outside lower center", ncols=3, frameon=False)
        fig.suptitle(f"{_model_label(result)}: displacement along the contact curve")
        return _save(fig, path)


# ==================================================================================== sweeps
def _to_float(v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def _sweep_columns(table, param):
    """(values, rel_u2, rel_u3) as float arrays (None / failed -> NaN) from a dict of lists, a
    list of row dicts or a DataFrame-like object with ``to_dict``."""
    if hasattr(table, "to_dict") and not isinstance(table, dict):
        table = table.to_dict(orient="list")
    xkeys = ("values", "value", param)
    if isinstance(table, dict):
        xk = next((k for k in xkeys if k in table), None)
        if xk is None:
            raise ValueError(f"sweep table needs a 'values' (or {param!r}) column")
        xs = list(table[xk])
        cols = [list(table.get(k, [None] * len(xs))) for k in ("rel_u2", "rel_u3")]
    else:
        rows = list(table)
        xs, cols = [], [[], []]
        for r in rows:
            if r is None:
                continue
            xk = next((k for k in xkeys if k in r), None)
            xs.append(r.get(xk) if xk else None)
            cols[0].append(r.get("rel_u2"))
            cols[1].append(r.get("rel_u3"))
    for col in cols:
        if len(col) != len(xs):
            raise ValueError(f"sweep columns differ in length: {len(xs)} values, {len(col)} "
                             "errors")
    return (np.array([_to_float(v) for v in xs]),
            *(np.array([_to_float(v) for v in col]) for col in cols))


def plot_sweep(table, path, param: str, log: bool = False, *, logy="auto",
               xlabel: str | None = None, title: str | None = None) -> list[Path]:
    """Relative errors in u² and u³ against a swept parameter.

    ``table``: ``{"values": [...], "rel_u2": [...], "rel_u3": [...]}`` (the x column may also be
    named ``value`` or after ``param``), or a list of such row dicts, or a DataFrame. Entries
    that are None, NaN or not numbers (failed runs) are skipped, per curve. ``log``: logarithmic
    x axis (non-positive values skipped). ``logy``: True / False / "auto" (logarithmic when the
    positive errors span more than one decade; then zero errors are skipped). Returns
    ``[png, pdf]``.
    """
    matplotlib, _ = _mpl()
    x, e2, e3 = _sweep_columns(table, param)
    ok_x = np.isfinite(x) & ((x > 0) if log else True)
    series = [(e2, "$u^2$", "o-", "C0"), (e3, "$u^3$", "s-", "C3")]
    if logy == "auto":
        pos = np.concatenate([e[ok_x & np.isfinite(e) & (e > 0)] for e, *_ in series])
        logy = pos.size >= 2 and pos.max() > 10.0 * pos.min()
    with matplotlib.rc_context(STYLE):
        fig = _new_figure(FIGSIZE_SWEEP)
        ax = fig.subplots()
        n_plotted = 0
        for e, name, fmt, col in series:
            ok = ok_x & np.isfinite(e) & ((e > 0) if logy else True)
            if ok.any():
                order = np.argsort(x[ok])
                ax.plot(x[ok][order], e[ok][order], fmt, color=col,
                        label=f"relative error in {name}")
                n_plotted += 1
        if log:
            ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        if n_plotted:
            ax.legend(frameon=False)
        else:
            ax.text(0.5, 0.5, "no successful runs to show", transform=ax.transAxes,
                    ha="center", va="center", color="0.4")
        unit = _PARAM_UNITS.get(param)
        ax.set_xlabel(xlabel or (f"{param} ({unit})" if unit else param))
        ax.set_ylabel("relative error (–)")
        ax.grid(True, which="major", color="0.9", lw=0.6)
        n_fail = int(np.sum(~ok_x | (~np.isfinite(e2) & ~np.isfinite(e3))))
        ttl = title or f"Sweep over {param}"
        if n_fail:
            ttl += f"  ({n_fail} of {len(x)} runs missing or failed)"
        ax.set_title(ttl)
        return _save(fig, path)


# ==================================================================================== bundle
def plot_result(result, outdir) -> list[Path]:
    """Write ``<model>_fields.png/.pdf`` and ``<model>_contact.png/.pdf`` into ``outdir``
    (created if needed); returns the four paths."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    stem = str(result.model)
    return (plot_fields(result, outdir / f"{stem}_fields")
            + plot_contact(result, outdir / f"{stem}_contact"))
