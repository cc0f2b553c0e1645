"""The design explorer (``lunar-ascent explore``): a viser web app around the coupled model.

* :mod:`~explorer.app.server` - :class:`ExplorerApp`, the server with one session per tab;
* :mod:`~explorer.app.session` - :class:`ExplorerSession`, one tab's widgets and wiring;
* :mod:`~explorer.app.state` - the design, undo, bounds; :mod:`~explorer.app.worker` - the
  latest-wins redraw thread; :mod:`~explorer.app.view` - a design evaluated for the screen;
* :mod:`~explorer.app.scene` - the 3-D scene; :mod:`~explorer.app.readouts` - text panels;
  :mod:`~explorer.app.charts` - the table of chart specs;
* :mod:`~explorer.app.optimise_panel` - the "Optimise" tab (runs, live rerun view).
"""
from .server import ExplorerApp, serve
from .session import ExplorerSession
from .view import compute_view

__all__ = ["ExplorerApp", "ExplorerSession", "compute_view", "serve"]
