"""The design a tab shows and how it changes: opening designs, bounds, the exact-entry
parser, the propellant switch, and :class:`DesignState` (current design, undo history,
the last design per propellant). No GUI here: the session wires these to widgets."""
from __future__ import annotations

import math
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

from model.design import DESIGN_SPACE, Design
from model.presets import get_preset, preset_names
from model.propellants import PROPELLANTS

__all__ = ["DesignState", "UNDO_MERGE_S", "clip_to_bounds", "default_design", "parse_value",
           "saved_session_designs", "switch_propellant"]

#: undo: consecutive changes of one variable within this many seconds are one undo step (a drag)
UNDO_MERGE_S = 1.5
#: undo steps kept per tab
UNDO_DEPTH = 200


def default_design(propellant: str) -> tuple[Design, str]:
    """The design the explorer opens on: our shipped optimum (``ours-<propellant>``) when
    present, else the paper's Table 4 vector (which misses the orbit in our model)."""
    if propellant not in PROPELLANTS:
        raise ValueError(f"propellant = {propellant!r} is not known; allowed: {', '.join(PROPELLANTS)}")
    names = preset_names()
    for name in (f"ours-{propellant}", f"paper-{propellant}"):
        if name in names:
            return get_preset(name), name
    raise ValueError(f"no preset for propellant = {propellant!r}")  # pragma: no cover


def saved_session_designs(root: Path | str = "sessions", limit: int = 20) -> dict[str, Design]:
    """Best designs of saved optimisation sessions under ``root``: ``<root>/<name>.json``
    (what the optimiser's session recorder writes, issue 6) and ``<root>/<run>/result.json``
    or ``best.json`` (what ``lunar-ascent optimize`` writes), whenever
    :meth:`model.design.Design.load` reads them (a design, or an object with a ``"design"``
    key). Unreadable files and sessions without a design yet are skipped; the ``limit`` most
    recent are kept. Keys: ``"session <name>"``."""
    root = Path(root)
    if not root.is_dir():
        return {}
    files = []
    for p in root.iterdir():
        if p.is_file() and p.suffix == ".json":
            files.append((p.stem, p))
        elif p.is_dir():
            for fname in ("best.json", "result.json"):
                if (p / fname).is_file():
                    files.append((p.name, p / fname))
                    break
    files.sort(key=lambda nf: nf[1].stat().st_mtime)
    out: dict[str, Design] = {}
    for name, f in files[-limit:]:
        try:
            out[f"session {name}"] = Design.load(f)
        except (ValueError, OSError, TypeError):
            continue
    return out


def clip_to_bounds(design: Design, mission=None) -> Design:
    """``design`` with every variable clipped into its bounds (those of ``mission``, default
    Table 3; non-finite -> mid-range)."""
    lo, hi = DESIGN_SPACE.bounds(design.propellant, mission)
    x = design.to_array()
    x = np.where(np.isfinite(x), np.clip(x, lo, hi), 0.5 * (lo + hi))
    return Design.from_array(x, design.propellant)


def switch_propellant(design: Design, propellant: str) -> Design:
    """Same design for another propellant: every variable kept except ``a``, which keeps its
    relative position in the propellant's range (the two `a` ranges barely overlap)."""
    if propellant not in PROPELLANTS:
        raise ValueError(f"propellant = {propellant!r} is not known; allowed: {', '.join(PROPELLANTS)}")
    lo0, hi0 = PROPELLANTS[design.propellant].a_bounds
    lo1, hi1 = PROPELLANTS[propellant].a_bounds
    u = min(max((design.a - lo0) / (hi0 - lo0), 0.0), 1.0)
    d = design.to_dict()
    d.update(propellant=propellant, a=lo1 + u * (hi1 - lo1))
    return clip_to_bounds(Design.from_dict(d))


def parse_value(name: str, text: str, propellant: str) -> float:
    """Exact-entry parser: ``text`` as a number for variable ``name``, within its bounds.

    Raises ValueError naming the variable, the value and the allowed range."""
    i = DESIGN_SPACE.index(name)
    lo, hi = DESIGN_SPACE.bounds(propellant)
    unit = DESIGN_SPACE.variables[i].unit
    try:
        v = float(str(text).strip())
    except ValueError:
        raise ValueError(f"{name} = {text!r} is not a number; allowed: [{lo[i]:g}, {hi[i]:g}] {unit}") from None
    if not math.isfinite(v) or v < lo[i] or v > hi[i]:
        raise ValueError(f"{name} = {text.strip()} {unit} is outside its bounds [{lo[i]:g}, {hi[i]:g}]"
                         + (f" for propellant {propellant}" if name == "a" else ""))
    return v


class DesignState:
    """The design of one tab, thread-safe: current design and its label, the design it
    opened on, the last design used for each propellant, and an undo stack in which a
    drag (changes of one variable within :data:`UNDO_MERGE_S`) is one step."""

    def __init__(self, design: Design, label: str = ""):
        self.lock = threading.RLock()
        self.design: Design = clip_to_bounds(design)
        self.label = label
        self.start = self.design
        self.by_propellant: dict[str, Design] = {self.design.propellant: self.design}
        self.undo_stack: deque[tuple[Design, str | None, float]] = deque(maxlen=UNDO_DEPTH)
        self.mission = None  #: whose design-space bounds apply (None: Table 3; the Mission panel sets it)

    def _push_undo(self, name: str | None) -> None:
        now = time.monotonic()
        if name is not None and self.undo_stack:
            _, last_name, last_t = self.undo_stack[-1]
            if last_name == name and now - last_t < UNDO_MERGE_S:
                self.undo_stack[-1] = (self.undo_stack[-1][0], name, now)  # one drag = one undo step
                return
        self.undo_stack.append((self.design, name, now))

    def _set(self, design: Design, label: str) -> None:
        self.design = design
        self.by_propellant[design.propellant] = design
        self.label = label

    def set_variable(self, name: str, value: float) -> bool:
        """Set one variable (``value`` already inside its bounds); False if nothing changed."""
        with self.lock:
            if value == getattr(self.design, name):
                return False
            self._push_undo(name)
            self._set(self.design.replace(**{name: value}), "edited")
        return True

    def set_design(self, design: Design, label: str = "", undoable: bool = True) -> Design:
        """Replace the whole design (clipped into its bounds); returns what was set."""
        design = clip_to_bounds(design, self.mission)
        with self.lock:
            if undoable:
                self._push_undo(None)
            self._set(design, label)
        return design

    def undo(self) -> bool:
        """Go back one step; False when there is nothing to undo."""
        with self.lock:
            if not self.undo_stack:
                return False
            prev, _, _ = self.undo_stack.pop()
            self._set(prev, "undo")
        return True

    def design_for(self, propellant: str) -> Design:
        """The last design this tab used for ``propellant`` (else that propellant's default)."""
        with self.lock:
            d = self.by_propellant.get(propellant)
        return d if d is not None else default_design(propellant)[0]
