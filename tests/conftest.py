import os
from pathlib import Path

# One Anny cache for the whole project, built once (~790 MB, ~64 s the first time).
os.environ.setdefault("ANNY_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".cache" / "anny"))
