"""Put the repository's root on ``sys.path``, so that ``python tools/NAME.py`` can import
``tools.*`` as ``python -m tools.NAME`` would."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
