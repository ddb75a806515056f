"""Figures (matplotlib is imported here, only when a figure is asked for)."""

from __future__ import annotations

import numpy as np

__all__ = ["viscometer_figure", "pyplot", "save_figure"]


def pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - backend already fixed by the user
            pass
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig_or_ax, path):
    """Save a figure (or the figure of an Axes) atomically to *path* as PNG, close it, return the Path."""
    from pathlib import Path

    from multiscale.results import atomic_path

    fig = getattr(fig_or_ax, "figure", fig_or_ax)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    pyplot().close(fig)
    return Path(path)


def viscometer_figure(res, ax=None):
    """Left: simulated vs exact u*(y*) at several times (Fig. 12/16). Right: mid-plane u*(t).

    Parameters
    ----------
    res : ViscometerResult
    ax : Axes or pair of Axes, optional

    Returns
    -------
    list of Axes
    """
    plt = pyplot()
    if ax is None:
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
        axes = list(axes)
    else:
        axes = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
    t, ys, us = res.t, res.y_star, res.u_star
    a = axes[0]
    if len(t):
        fo = np.clip(t - res.lag_time, 0, None) * res.nu_fit / res.gap ** 2 if np.isfinite(res.nu_fit) else t / t[-1]
        targets = [0.01, 0.03, 0.0947, 0.2, 0.4, fo[-1]]
        colors = plt.cm.viridis(np.linspace(0, 0.9, len(targets)))
        for c, target in zip(colors, targets):
            i = int(np.argmin(np.abs(fo - target)))
            a.plot(us[i], ys, "o", ms=3.5, color=c, label=f"Fo = {fo[i]:.3g}")
            yy = np.linspace(0, 1, 200)
            ts = max(fo[i], 0.0)
            a.plot(res.solution(np.full_like(yy, ts), yy), yy, "-", color=c, lw=1)
    a.set_xlabel("u* = u / U0")
    a.set_ylabel(getattr(res.solution, "y_label", "y*"))
    a.invert_yaxis()
    a.set_title(f"{res.framework}: profiles (points) vs exact (lines)")
    a.legend(fontsize=7, loc="lower right")
    if len(axes) > 1:
        b = axes[1]
        if len(t):
            half = getattr(res.solution, "half_point", 0.5)
            umid = np.array([np.interp(half, ys, row) for row in us])
            b.plot(t, umid, ".", ms=3, label=f"simulated u*(y*={half:g})")
            tt = np.linspace(0, t[-1], 400)
            fo = np.clip(tt - res.lag_time, 0, None) * res.nu_fit / res.gap ** 2
            b.plot(tt, res.solution(fo, np.full_like(fo, half)), "-", label=f"exact, nu_fit = {res.nu_fit:.4g}")
            if np.isfinite(res.t_half):
                b.axvline(res.t_half, ls=":", color="k", lw=0.8)
                b.axhline(0.25 if half == 0.5 else float(res.solution(1e3, half)) / 2, ls=":", color="k", lw=0.8)
        b.set_xlabel(f"t ({res.extra.get('time_unit', 's')})")
        b.set_ylabel("mid-plane u*")
        b.set_title(f"nu_half = {res.nu_half:.4g}, nu_fit = {res.nu_fit:.4g} ± {res.nu_fit_stderr:.2g}")
        b.legend(fontsize=7)
    axes[0].figure.tight_layout()
    return axes
