"""The 3-D scene of a tab (viser): the rocket, the two propellants side by side, and the
Moon with the ascent arc, the target orbit and a flight-time marker.

Scenes (z up in all):

- rocket and compare views: metres, nozzle exit at z = 0 (:mod:`explorer.mesh`);
- Moon view: 1 scene unit = :data:`MOON_UNIT_M` = 10 km, Moon centre at the origin, in
  the trajectory's Moon-centred inertial frame (the launch site on +x; the target orbit
  ring and phase colours are the ones rerun draws, :mod:`explorer.shapes`,
  :mod:`explorer.style`). 10 km units keep the whole Moon inside viser's default camera
  far plane (1000 units).

Scene names are hierarchical (``/rocket/chamber/grain``); :attr:`SceneView.handles`
maps each name this view added to its handle.
"""
from __future__ import annotations

import numpy as np

from model.mission import Mission

from ..shapes import target_orbit_ring
from ..style import phase_colors
from .view import ViewData

__all__ = ["COMPARE_SPACING_M", "MOON_UNIT_M", "SceneView", "VIEWS"]

#: metres per scene unit in the Moon view (see module docstring)
MOON_UNIT_M = 1.0e4
#: distance between the two rockets of the compare view [m]
COMPARE_SPACING_M = 1.5
#: points of the target orbit ring
RING_POINTS = 257

#: the views of the "View" dropdown
VIEWS = ("Rocket", "Compare propellants", "Moon & ascent")
ROCKET, COMPARE, MOON = VIEWS


class SceneView:
    """The scene objects of one tab and how a :class:`ViewData` is drawn into them."""

    def __init__(self, scene, mission: Mission, client=None):
        self.scene, self.mission, self.client = scene, mission, client
        self.handles: dict[str, object] = {}
        self._rocket_key = None
        sc = scene
        R = mission.R_moon / MOON_UNIT_M
        self.h_rocket = sc.add_frame("/rocket", show_axes=False)
        self.h_compare = sc.add_frame("/compare", show_axes=False, visible=False)
        self.h_moon = sc.add_frame("/moon", show_axes=False, visible=False)
        sc.add_icosphere("/moon/surface", radius=R, color=(150, 150, 150), subdivisions=4,
                         cast_shadow=False, receive_shadow=False)
        self.set_mission(mission)
        self.h_marker = sc.add_icosphere("/moon/marker", radius=2.0, color=(255, 255, 0), position=(R, 0.0, 0.0),
                                         cast_shadow=False, receive_shadow=False)
        self.h_marker_label = sc.add_label("/moon/marker/label", "t = 0 s", position=(0.0, 0.0, 3.0))
        if client is not None:
            self.set_camera(ROCKET)

    def set_mission(self, mission: Mission) -> None:
        """(Re)draw the target orbit ring and its label for ``mission``."""
        self.mission = mission
        ring = target_orbit_ring(mission, RING_POINTS) / MOON_UNIT_M
        self.scene.add_line_segments("/moon/target_orbit", points=np.stack([ring[:-1], ring[1:]], axis=1),
                                     colors=(255, 255, 255), thickness=1.5, thickness_units="screen")
        # the label where the ring crosses -y (a quarter turn from the launch site)
        q = ring[(len(ring) - 1) * 3 // 4]
        self.scene.add_label("/moon/target_orbit/label", f"target orbit {mission.orbit_label()}",
                             position=tuple(float(c) for c in q))

    # ------------------------------------------------------------------ views, camera
    def show(self, view: str) -> None:
        """Make ``view``'s objects visible (and the others' hidden)."""
        self.h_rocket.visible = view == ROCKET
        self.h_compare.visible = view == COMPARE
        self.h_moon.visible = view == MOON

    def set_camera(self, view: str, vd: ViewData | None = None, current: ViewData | None = None) -> None:
        if self.client is None:
            return
        cam = self.client.camera
        if view == MOON:
            R = self.mission.R_moon / MOON_UNIT_M
            # nearly top-down on the orbit plane, so the whole arc and the target ring show
            cam.position, cam.look_at, cam.up_direction = (0.0, -0.6 * R, 3.0 * R), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
            return
        shown = vd or current
        g = shown.geometry if shown is not None else None
        L = float(g.L_tot) if g is not None else 4.0
        x0 = 0.0 if view == ROCKET else 0.5 * COMPARE_SPACING_M
        # looking into the cut-away quadrant (x > 0, y < 0, azimuth 315 deg) from slightly above
        span = L if view == ROCKET else max(L, 1.2 * COMPARE_SPACING_M)
        cam.position = (x0 + 1.05 * span, -1.05 * span, 0.75 * span)
        cam.look_at = (x0, 0.0, 0.5 * L)
        cam.up_direction = (0.0, 0.0, 1.0)

    # ------------------------------------------------------------------ meshes
    def _put_mesh(self, path: str, mesh, name: str, transparent: bool, position=(0.0, 0.0, 0.0)) -> None:
        from explorer.mesh import component_color, component_group

        opacity = 0.35 if transparent and component_group(name) in ("case", "tank", "shroud") else None
        h = self.scene.add_mesh_simple(path, vertices=np.asarray(mesh.vertices, np.float32),
                                       faces=np.asarray(mesh.faces, np.uint32), color=component_color(name),
                                       opacity=opacity, side="double", position=position,
                                       flat_shading=False, cast_shadow=False, receive_shadow=False)
        self.handles[path] = h

    def _remove_missing(self, prefix: str, keep: set[str]) -> None:
        for path in [p for p in self.handles if p.startswith(prefix) and p not in keep]:
            try:
                self.handles.pop(path).remove()
            except Exception:  # already gone with its parent
                pass

    def draw_rocket(self, vd: ViewData, cutaway: bool, transparent: bool, labels: bool) -> None:
        from explorer.mesh import dimension_labels, dimension_lines

        # trajectory variables leave the motor alone: skip re-sending identical meshes
        key = (vd.geometry, vd.mesh_error, cutaway, transparent, labels)
        if key == self._rocket_key and vd.geometry is not None:
            return
        self._rocket_key = key
        keep = set()
        for name, mesh in vd.meshes.items():
            path = f"/rocket/{name}"
            self._put_mesh(path, mesh, name, transparent)
            keep.add(path)
        if vd.geometry is not None and labels:
            pts = np.array([[p0, p1] for _, p0, p1 in dimension_lines(vd.geometry)], dtype=np.float32)
            self.handles["/rocket/dimensions"] = self.scene.add_line_segments(
                "/rocket/dimensions", points=pts, colors=(20, 20, 20), thickness=2.0, thickness_units="screen")
            keep.add("/rocket/dimensions")
            for k, (text, pos) in enumerate(dimension_labels(vd.geometry)):
                p = f"/rocket/dimensions_label_{k}"
                self.handles[p] = self.scene.add_label(p, text, position=pos, anchor="center-left")
                keep.add(p)
        if vd.mesh_error:
            p = "/rocket/error"
            self.handles[p] = self.scene.add_label(p, f"cannot draw this motor: {vd.mesh_error}", position=(0, 0, 1))
            keep.add(p)
        self._remove_missing("/rocket/", keep)

    def draw_compare(self, views: list[ViewData], labels_by_propellant: dict[str, str], transparent: bool) -> None:
        """Both propellants side by side (Fig. 16), :data:`COMPARE_SPACING_M` apart."""
        keep = set()
        for k, v in enumerate(views):
            x = k * COMPARE_SPACING_M
            p = v.design.propellant
            for name, mesh in v.meshes.items():
                path = f"/compare/{p}/{name}"
                self._put_mesh(path, mesh, name, transparent, position=(x, 0.0, 0.0))
                keep.add(path)
            g = v.geometry
            txt = labels_by_propellant[p] + (f"\nL_tot = {g.L_tot:.3f} m, D_tot = {g.D_tot:.3f} m" if g is not None else "")
            lp = f"/compare/{p}/label"
            top = (g.L_tot + 0.8) if g is not None else 1.0
            self.handles[lp] = self.scene.add_label(lp, txt, position=(x, 0.0, top), anchor="bottom-center")
            keep.add(lp)
        self._remove_missing("/compare/", keep)

    # ------------------------------------------------------------------ Moon view
    def draw_moon(self, vd: ViewData) -> None:
        """The flown arc, one colour per phase."""
        h = vd.history
        path = "/moon/arc"
        if h is None or len(h["t"]) < 2:
            if path in self.handles:
                self.handles[path].visible = False
            self.h_marker.visible = False
            return
        r = np.asarray(h["r"], float) / MOON_UNIT_M
        seg = np.stack([r[:-1], r[1:]], axis=1).astype(np.float32)
        cols = np.repeat(phase_colors(h["phase"][1:])[:, None, :], 2, axis=1)
        self.handles[path] = self.scene.add_line_segments(path, points=seg, colors=cols, thickness=3.0,
                                                          thickness_units="screen")
        self.h_marker.visible = True

    def place_marker(self, state: dict, text: str) -> None:
        """Move the flight-time marker to ``state`` (:func:`explorer.app.view.flight_state_at`)."""
        self.h_marker.position = tuple(float(v) for v in np.asarray(state["r"]) / MOON_UNIT_M)
        self.h_marker_label.text = text
