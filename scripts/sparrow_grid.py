"""Sparrow-grid baseline on one instance; see hybridnest/sparrow_grid.py.

    python scripts/sparrow_grid.py INSTANCE --budget 60s [--cores 2] [--seed 0] [--out FILE.json]
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from hybridnest.sparrow_grid import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
