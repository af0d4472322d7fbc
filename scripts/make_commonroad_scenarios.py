"""Write ohmdrive's own CommonRoad scenarios (src/ohmdrive/scenarios/commonroad/*.xml).

Usage: python scripts/make_commonroad_scenarios.py [FOLDER]   (needs ohmdrive[commonroad])
"""

from __future__ import annotations

import sys
from pathlib import Path

from ohmdrive.interop.commonroad.generate import write_all

if __name__ == "__main__":
    default = Path(__file__).resolve().parents[1] / "src/ohmdrive/scenarios/commonroad"
    for path in write_all(Path(sys.argv[1]) if len(sys.argv) > 1 else default):
        print(f"wrote {path} ({path.stat().st_size:,} bytes)")
