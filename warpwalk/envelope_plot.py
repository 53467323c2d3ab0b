"""Heat maps of an envelope (``warpwalk envelope --plot``): one panel per liquid, desired speed x level,
colour = |speed error| over the window, falls marked with an X and their time, the others' speed
error and max stance slip written in them.

Drawn like ``warpwalk.plots``: a ``Figure`` on the Agg canvas at a fixed size, written atomically; the
function returns the data it plotted.
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .envelope import OUT_OF_REACH, Cell, is_beyond_gait, matrices
from .plots import DPI, save_figure

PANEL = (5.0, 4.0)  # inches per liquid panel: 500 x 400 px
COLUMNS = 3
ERROR_SCALE = (0.01, 100.0)  # % : the colour bar's range (log), errors outside are clipped to its ends
COLORMAP = "viridis"
NO_ERROR_COLOR = "0.85"  # grey: no speed measured (the walk fell before the window)


def envelope_plot_data(cells: list[Cell]) -> dict:
    """Per liquid (keys: its name) the matrices (speeds x levels) of the plot: ``error`` |speed error|
    [%] (NaN: not measured), ``slip`` max stance slip [mm], ``fell`` and ``meets`` (bool), ``fall_time``
    [s] (NaN: no fall), ``saturated`` [%] of the time some torque asked for exceeds its limit, ``friction`` the friction
    demand (``friction_demand``: >= 1 out of reach), ``gait`` the walk's gait friction demand
    (``gait_friction_demand``) and ``beyond_gait`` (bool, ``is_beyond_gait``); and ``liquids`` (name, density [kg/m^3], viscosity ratio), ``speeds`` [m/s], ``levels`` [m]."""
    m = matrices(cells)

    def each(f, dtype=float):
        return {name: np.vectorize(f, otypes=[dtype])(grid) for name, grid in m["cells"].items()}

    return {
        "liquids": [(c.liquid, c.density, c.viscosity) for c in m["liquids"]],
        "speeds": m["speeds"],
        "levels": m["levels"],
        "error": each(lambda c: 100 * abs(c.speed_error)),
        "slip": each(lambda c: 1000 * c.max_stance_slip_m),
        "fell": each(lambda c: c.fell, bool),
        "fall_time": each(lambda c: np.nan if c.fall_time is None else c.fall_time),
        "meets": each(lambda c: c.meets_target, bool),
        "saturated": each(lambda c: 100 * c.saturated_fraction),
        "friction": each(lambda c: c.friction_demand),
        "gait": each(lambda c: c.gait_friction_demand),
        "beyond_gait": each(is_beyond_gait, bool),
    }


def plot_envelope(cells: list[Cell], path, title: str, window: float) -> dict:
    """PNG of the envelope's heat maps at ``path``; ``window`` [s] names the speed window on the colour
    bar. A red frame marks a cell that walks but misses the target. Returns ``envelope_plot_data``."""
    d = envelope_plot_data(cells)
    n = len(d["liquids"])
    cols = min(n, COLUMNS)
    rows = -(-n // cols)
    fig = Figure(figsize=(PANEL[0] * cols, PANEL[1] * rows), dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    norm = LogNorm(*ERROR_SCALE, clip=True)
    for ax, (name, density, viscosity) in zip(axes, d["liquids"]):
        err, slip, fell, meets = (d[k][name] for k in ("error", "slip", "fell", "meets"))
        ax.set_facecolor(NO_ERROR_COLOR)
        image = ax.imshow(np.ma.masked_invalid(err), origin="lower", cmap=COLORMAP, norm=norm, aspect="auto")
        for (i, j), s in np.ndenumerate(slip):
            if fell[i, j]:
                ax.plot(j, i, "x", color="red", markersize=28, markeredgewidth=3)
                text = f"fell {d['fall_time'][name][i, j]:.1f} s"
                if np.isfinite(d["saturated"][name][i, j]):
                    text += f"\nlimit {d['saturated'][name][i, j]:.0f} %"
            else:
                if not meets[i, j]:
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="red", linewidth=2.5))
                text = f"{err[i, j]:.2f} %\n{s:.1f} mm"
            if d["friction"][name][i, j] >= OUT_OF_REACH:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//", edgecolor="white", linewidth=0))
                text += f"\nout of reach\nfriction x{d['friction'][name][i, j]:.2f}"
            elif d["beyond_gait"][name][i, j]:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="..", edgecolor="white", linewidth=0))
                text += f"\nbeyond gait\nfriction x{d['gait'][name][i, j]:.2f}"
            ax.text(j, i, text, ha="center", va="center", fontsize=8, color="white",
                    bbox=dict(boxstyle="round,pad=0.15", facecolor="black", alpha=0.45, linewidth=0))  # fmt: skip
        ax.set_xticks(range(len(d["levels"])), [f"{h:g}" for h in d["levels"]])
        ax.set_yticks(range(len(d["speeds"])), [f"{v:g}" for v in d["speeds"]])
        ax.set_xlabel("liquid level [m]")
        ax.set_ylabel("desired speed [m/s]")
        counts = f"{int(meets.sum())}/{meets.size} meet the target, {int(fell.sum())} falls"
        ax.set_title(f"{name}: \u03c1 {density:g} kg/m\u00b3, viscosity ratio {viscosity:g}\n{counts}", fontsize=10)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.colorbar(image, ax=axes[:n].tolist(), label=f"|speed error| over the last {window:g} s [%]", extend="both")
    fig.suptitle(f"{title}: |speed error| and max stance slip per cell\nX: fell (limit: % of the time a torque asked "
                 "for exceeds its limit); red frame: misses the target\nhatched: out of reach, the drag of the standing "
                 "pose at that speed needs more friction than the feet have;\ndotted: beyond the gait, its drag at the "
                 "desired speed (time-scaled) needs more friction than the feet have")  # fmt: skip
    save_figure(fig, path)
    return d
