"""The explorer's charts as one table: each :class:`ChartSpec` names its title, axes,
series (label, colour, y scale) and the function that takes its data from a
:class:`~explorer.app.view.ViewData`. The session builds every chart from
:data:`CHARTS`; :func:`explorer.app.view.compute_view` fills the view's ``charts`` with
:func:`chart_data`, which the session pushes to them after each redraw.

Adding a chart: one :class:`ChartSpec` entry (and, if needed, a data function).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["CHARTS", "ChartSpec", "Series", "add_charts", "burn_series", "chart_data"]

#: uPlot aspect ratio (width / height) of every chart
ASPECT = 1.6


@dataclass(frozen=True)
class Series:
    """One y series: legend label, stroke colour, line width, y scale (axis) name."""

    label: str
    color: str
    width: float = 2.0
    scale: str = "y"


@dataclass(frozen=True)
class ChartSpec:
    """One chart. ``axes``: (scale name, axis label) of each y axis (the first on the left,
    a second on the right). ``data(view) -> (x, y1, y2, ...)`` in display units."""

    name: str
    title: str
    x_label: str
    series: tuple[Series, ...]
    axes: tuple[tuple[str, str], ...]
    data: Callable


def burn_series(ev) -> dict[str, np.ndarray]:
    """Motor histories of both burns of an :class:`model.evaluate.Evaluation` (design 0) on
    one burn-time axis [s] (burn 2 shifted by t_1)."""
    b1, b2 = ev.motor.ballistics.burn1, ev.motor.ballistics.burn2
    t1 = float(np.asarray(b1.duration).reshape(-1)[0])
    out = {"t": np.concatenate([b1.t[0], b2.t[0] + t1])}
    for k in ("thrust", "mdot_ox", "mdot_fu", "p_c", "D_t", "cstar", "of"):
        out[k] = np.concatenate([getattr(b1, k)[0], getattr(b2, k)[0]])
    return out


def _flight(view) -> tuple[np.ndarray, dict | None]:
    h = view.history
    return (np.asarray(h["t"], float), h) if h is not None else (np.array([0.0, 1.0]), None)


def _altitude(view):
    t, h = _flight(view)
    return (t, np.asarray(h["altitude"], float) / 1e3 if h is not None else np.zeros(2))


def _angles(view):
    t, h = _flight(view)
    if h is None:
        return (t, np.zeros(2), np.zeros(2))
    return (t, np.asarray(h["thrust_elevation_deg"], float), np.asarray(h["fpa_deg"], float))


def _burns(view) -> dict[str, np.ndarray]:
    """Motor histories of both burns, non-finite values drawn as 0."""
    return {k: np.nan_to_num(np.asarray(v, float), nan=0.0, posinf=0.0, neginf=0.0)
            for k, v in burn_series(view.evaluation).items()}


def _thrust(view):
    b = _burns(view)
    return (b["t"], b["thrust"] / 1e3, b["mdot_ox"] + b["mdot_fu"], b["mdot_ox"])


def _pressure(view):
    b = _burns(view)
    return (b["t"], b["p_c"] / 1e5, b["D_t"] * 1e3)


def _cstar(view):
    b = _burns(view)
    return (b["t"], b["cstar"], b["of"])


#: every chart of the Plots tab, in order
CHARTS: tuple[ChartSpec, ...] = (
    ChartSpec("altitude", "Altitude (Fig. 9)", "t [s]",
              (Series("altitude [km]", "#4a90d9"),), (("y", "km"),), _altitude),
    ChartSpec("angles", "Thrust elevation and flight-path angle (Figs. 11-12)", "t [s]",
              (Series("thrust elevation [deg]", "#e0503c"), Series("flight-path angle [deg]", "#3cb371")),
              (("y", "deg"),), _angles),
    ChartSpec("thrust", "Thrust and mass flow", "burn time [s]",
              (Series("thrust [kN]", "#e0503c", scale="F"), Series("total mdot [kg/s]", "#4a90d9", scale="m"),
               Series("mdot_ox [kg/s]", "#7fb3ea", 1.0, "m")),
              (("F", "kN"), ("m", "kg/s")), _thrust),
    ChartSpec("pressure", "Chamber pressure and throat diameter (Figs. 13-14)", "burn time [s]",
              (Series("p_c [bar]", "#d98c1a", scale="p"), Series("D_t [mm]", "#7a4fd1", scale="d")),
              (("p", "bar"), ("d", "mm")), _pressure),
    ChartSpec("cstar", "c* and O/F (Fig. 15)", "burn time [s]",
              (Series("c* [m/s]", "#2a9d8f", scale="c"), Series("O/F", "#e76f51", scale="o")),
              (("c", "m/s"), ("o", "O/F")), _cstar),
)


def chart_data(view) -> dict[str, tuple[np.ndarray, ...]]:
    """uPlot data (x first) of every chart for ``view``."""
    return {c.name: c.data(view) for c in CHARTS}


def add_charts(gui) -> dict:
    """Add every chart of :data:`CHARTS` to ``gui`` (viser's uPlot); returns name -> handle."""
    out = {}
    for c in CHARTS:
        empty = (np.array([0.0, 1.0]),) + tuple(np.zeros(2) for _ in c.series)
        series = ({"label": c.x_label},) + tuple(
            {"label": s.label, "stroke": s.color, "width": s.width, "scale": s.scale} for s in c.series)
        scales = {"x": {"time": False}, **{name: {"auto": True} for name, _ in c.axes}}
        axes = ({"label": c.x_label},) + tuple(
            {"label": label, "scale": name, **({"side": 1} if k else {})} for k, (name, label) in enumerate(c.axes))
        out[c.name] = gui.add_uplot(empty, series, title=c.title, scales=scales, axes=axes, aspect=ASPECT)
    return out
