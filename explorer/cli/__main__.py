"""``python -m explorer.cli ...`` is ``lunar-ascent ...``."""
import sys

from explorer.cli import main

sys.exit(main())
