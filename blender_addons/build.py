"""Zip the add-on for Blender's Preferences > Add-ons > Install from Disk.

    python -m blender_addons.build [OUT_DIR]   # writes OUT_DIR/hamgen_people.zip (default dist/)
"""

from __future__ import annotations

import os
import sys
import tempfile
import zipfile
from pathlib import Path

ADDON = Path(__file__).resolve().parent / "hamgen_people"


def build_zip(out_dir: str | Path) -> Path:
    """The add-on folder as ``hamgen_people/...`` inside a zip, written atomically."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / "hamgen_people.zip"
    fd, tmp = tempfile.mkstemp(prefix=".hamgen_people.", suffix=".zip.tmp", dir=out_dir)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(ADDON.rglob("*.py")):
                zf.write(path, Path("hamgen_people") / path.relative_to(ADDON))
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


if __name__ == "__main__":
    print(build_zip(sys.argv[1] if len(sys.argv) > 1 else "dist"))
