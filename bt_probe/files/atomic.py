"""Writing files and directories whole or not at all.

Everything bt_probe writes for a user (run directories, summaries, datasets, models, drawings,
palettes) goes through here: the content is written beside its target under a hidden
temporary name and renamed into place, so a crash, a full disk or a Ctrl-C never leaves half
a file where a finished one is expected.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from bt_probe.errors import RunError


@contextlib.contextmanager
def replacing(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """A temporary path beside `path`; renamed onto `path` when the block succeeds, deleted
    when it raises. For writers that want a file name (skops, matplotlib, csv).

    `suffix` keeps an extension some writers look at (e.g. ".png" for savefig)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=suffix + ".tmp", dir=target.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _keep_umask_mode(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write `data` to `path` at once."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` (UTF-8) to `path` at once."""
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def json_text(data: Any) -> str:
    """The one JSON layout of bt_probe's files: two-space indent and a final newline."""
    return json.dumps(data, indent=2) + "\n"


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write `data` as JSON to `path` at once."""
    return write_text(path, json_text(data))


@contextlib.contextmanager
def directory(out: str | os.PathLike[str]) -> Iterator[Path]:
    """Build a directory in a temporary sibling, then put it in place of `out`.

    The block fills the yielded directory; on success it replaces `out` (an earlier `out` is
    moved aside first and removed after), on failure it is removed and `out` is untouched."""
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    _keep_umask_mode(tmp, directory=True)
    try:
        yield tmp
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            target.rename(old)
            tmp.rename(target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def claim_dir(out: Path, marker: str, what: str, force: bool) -> None:
    """Refuse to write `out` unless it is new or empty, or `force` is given and it holds an
    earlier result (it has the file `marker`); a directory of anything else is never replaced.

    Raises RunError with one line that says what to do."""
    if out.exists() and not out.is_dir():
        raise RunError(f"{out}: exists and is not a directory")
    if not out.is_dir() or not any(out.iterdir()):
        return
    if not (out / marker).exists():
        raise RunError(
            f"{out}: not empty and not a bt_probe {what} directory; choose another --out"
        )
    if not force:
        raise RunError(
            f"{out}: holds an earlier {what}; give --force to replace it, or another --out"
        )


def _keep_umask_mode(path: Path, directory: bool = False) -> None:
    """mkstemp/mkdtemp make private files; what we write is as public as the umask allows."""
    umask = os.umask(0)
    os.umask(umask)
    path.chmod((0o777 if directory else 0o666) & ~umask)
