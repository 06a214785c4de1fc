"""Where a verb writes (`--out`, `--plots`, `--csv`, `--plot`): checked before any work starts, so a
file where a folder is wanted (or the reverse) is a one-line error naming the option (exit 2), not
a traceback after the work and not half-written output."""

from __future__ import annotations

import os
from pathlib import Path

from auvform.errors import ConfigError


def check_output_folder(folder: Path, flag: str, *, target: Path | None = None) -> None:
    """Raise ConfigError (naming `flag`) unless `folder` is a writable folder or could be made one
    (`target`: what is to be written there, for the message; default the folder itself)."""
    target = folder if target is None else target
    for p in (folder, *folder.parents):
        if p.exists():
            if not p.is_dir():
                raise ConfigError(flag, f"{p} is a file, not a folder" if p == target
                                  else f"cannot create {target}: {p} is a file, not a folder")
            if not os.access(p, os.W_OK | os.X_OK):
                raise ConfigError(flag, f"cannot write into {p}: permission denied")
            return


def check_output_file(path: Path, flag: str) -> None:
    """Raise ConfigError (naming `flag`) unless a file could be written at `path`."""
    if path.is_dir():
        raise ConfigError(flag, f"{path} is a folder: give a file name")
    check_output_folder(path.parent, flag, target=path)
