"""lunar-ascent numerical model (no UI imports).

Data flows one way: design -> motor (propellants, ballistics, structures) ->
trajectory -> cost.  Everything is SI inside; the paper's bar and mm/s appear only
inside the correlations that demand them (regression Eq. 3, erosion Eq. 10).
"""
from pathlib import Path
import os

#: Folder with the data the program ships (CEA tables, presets, example optima).
ASSETS_DIR = Path(os.environ.get("LUNAR_ASCENT_ASSETS", Path(__file__).resolve().parent.parent / "assets"))
