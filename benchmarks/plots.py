"""Plots for the benchmarks (matplotlib, the ``bench`` extra; the ptzcal package never imports this).

Benchmarks call :func:`line_plot`; matplotlib is imported inside it, so importing this module is free
and a machine without matplotlib still runs every benchmark (the plot is skipped and ``None`` returned).
PNGs are written atomically into ``benchmarks/results/``.

Example::

    from benchmarks import plots
    png = plots.line_plot("estimate_rmse_vs_noise",
                          [{"x": noise, "y": rmse, "label": "refined"},
                           {"x": noise, "y": crlb, "label": "CRLB", "style": "k--"}],
                          xlabel="pixel noise sigma (px)", ylabel="RMSE of fx (px)", logx=True, logy=True)
"""

from __future__ import annotations

from pathlib import Path

from .common import RESULTS


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def line_plot(name: str, series: list[dict], *, xlabel: str, ylabel: str, title: str = "",
              logx: bool = False, logy: bool = False, hlines: list[dict] | None = None,
              size: tuple[float, float] = (6.4, 4.2)) -> str | None:
    """Draw lines ``series`` ({x, y, label[, style][, marker]}) into ``benchmarks/results/<name>.png``.

    ``hlines``: horizontal reference lines ({y, label[, style]}), e.g. a target ratio. Returns the PNG
    path relative to the project root (what a result's ``plots`` list holds), or None without matplotlib.
    """
    plt = _pyplot()
    if plt is None:
        return None
    from ptzcal.io.atomic import atomic_path

    fig, ax = plt.subplots(figsize=size, dpi=110)
    try:
        for s in series:
            style = s.get("style", "-o")
            ax.plot(s["x"], s["y"], style, label=s.get("label"), markersize=4, linewidth=1.4)
        for h in hlines or []:
            ax.axhline(h["y"], linestyle=h.get("style", ":"), color=h.get("color", "gray"), label=h.get("label"))
        if logx:
            ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if title:
            ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        if any(s.get("label") for s in series) or hlines:
            ax.legend(fontsize=8)
        fig.tight_layout()
        RESULTS.mkdir(parents=True, exist_ok=True)
        path = RESULTS / f"{name}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return str(path.relative_to(RESULTS.parent.parent))


def plot_path(rel: str) -> Path:
    """Absolute path of a plot path as stored in a result (relative to the project root)."""
    return RESULTS.parent.parent / rel
