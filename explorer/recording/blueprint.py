"""The default layout of an optimisation recording (rerun blueprint), kept apart from
the logging code (explorer/recording/streamer.py)."""
from __future__ import annotations

from typing import Sequence

import rerun.blueprint as rrb

__all__ = ["DEFAULT_CLOUD_AXES", "default_blueprint"]

#: Design variables of the particle-cloud projection (x, y, z of ``particles/*``).
DEFAULT_CLOUD_AXES = ("L_g", "mdot_ox0", "t_1")


def default_blueprint(cloud_axes: Sequence[str] = DEFAULT_CLOUD_AXES) -> rrb.Blueprint:
    """The first layout of a recording: 3-D ascent scene and particle cloud, convergence
    time series, motor histories of the best design and the best design as markdown."""
    ax = ", ".join(cloud_axes)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="scene", name="best ascent arc (km)"),
                rrb.Spatial3DView(origin="particles", name=f"particles: {ax} (scaled 0-1)"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="convergence/cost", contents="$origin/best", name="best cost"),
                rrb.TimeSeriesView(origin="convergence/lambda", name="best lambda = m_u / m_0"),
                rrb.TimeSeriesView(origin="convergence/feasible_share", name="feasible share of the batch"),
                rrb.TimeSeriesView(origin="convergence/errors", name="log10(terminal error / tolerance)"),
            ),
            rrb.Vertical(
                rrb.TextDocumentView(origin="best/design", name="best design"),
                rrb.Spatial2DView(origin="motor", name="motor histories of the best design"),
                row_shares=[1, 1],
            ),
            column_shares=[4, 3, 3],
        ),
        rrb.TimePanel(timeline="iteration"),
        collapse_panels=False,
    )
