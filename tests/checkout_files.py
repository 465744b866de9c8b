"""The files of the git checkout that a build would see: tracked, or new and not ignored."""

from __future__ import annotations

import subprocess
from pathlib import Path


def checkout_files(root: Path) -> list[str]:
    """Paths (relative to `root`) git tracks or would add, sorted; no build output, venv or runs."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=root,
        capture_output=True,
        check=True,
    ).stdout.decode()
    return [
        name for name in sorted(set(filter(None, listed.split("\0")))) if (root / name).is_file()
    ]
