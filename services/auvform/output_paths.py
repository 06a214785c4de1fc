"""Where a verb writes (`--out`, `--plots`, `--csv`, `--plot`): checked before any work starts, so a
file where a folder is wanted (or the reverse) is a one-line error naming the option (exit 2), not
a traceback after the work and not half-written output."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from auvform.errors import AuvsimError, ConfigError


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


def make_output_folder(folder: Path, flag: str) -> Path:
    """`folder`, created with its parents if need be; ConfigError (naming `flag`) if it cannot be."""
    check_output_folder(folder, flag)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(flag, f"cannot create {folder}: {exc.strerror or exc}") from None
    return folder


def check_output_file(path: Path, flag: str) -> None:
    """Raise ConfigError (naming `flag`) unless a file could be written at `path`."""
    if path.is_dir():
        raise ConfigError(flag, f"{path} is a folder: give a file name")
    check_output_folder(path.parent, flag, target=path)


@contextlib.contextmanager
def output_folder(folder: Path, flag: str) -> Iterator[Path]:
    """`folder`, made with its parents if need be (`make_output_folder`) for the block to write into;
    if the block fails, the folders made here are removed again (those still empty)."""
    made = [p for p in (folder, *folder.parents) if not p.exists()]
    make_output_folder(folder, flag)
    try:
        yield folder
    except BaseException:
        for p in made:  # the deepest first
            with contextlib.suppress(OSError):
                p.rmdir()
        raise


@contextlib.contextmanager
def staged_output(folder: Path, flag: str) -> Iterator[Path]:
    """A fresh hidden folder inside `folder` (made if need be) for the block to write its files into;
    they are moved into `folder` when the block succeeds, and none of them is left when it fails
    half way (a full disk), with an OSError turned into an AuvsimError naming `flag` and `folder` (a
    folder that cannot be written at all: a ConfigError)."""
    with output_folder(folder, flag):
        try:
            stage = Path(tempfile.mkdtemp(prefix=".writing-", dir=folder))
        except OSError as exc:
            raise ConfigError(flag, f"cannot write into {folder}: {exc.strerror or exc}") from None
        try:
            yield stage
            for item in sorted(stage.iterdir()):
                os.replace(item, folder / item.name)
        except OSError as exc:
            raise AuvsimError(f"{flag}: cannot write into {folder}: {exc.strerror or exc}") from None
        finally:
            shutil.rmtree(stage, ignore_errors=True)


@contextlib.contextmanager
def staged_file(path: Path, flag: str) -> Iterator[Path]:
    """A temporary file beside `path` (its folder made if need be) for the block to write; it becomes
    `path` when the block succeeds and is removed when it fails. A file that cannot be made there is a
    ConfigError, a write that fails an AuvsimError, both naming `flag` and `path`. It keeps `path`'s
    suffix (matplotlib reads the format there)."""
    with output_folder(path.parent, flag):
        try:
            fd, name = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
        except OSError as exc:
            raise ConfigError(flag, f"cannot write {path}: {exc.strerror or exc}") from None
        os.close(fd)
        stage = Path(name)
        try:
            yield stage
            os.replace(stage, path)
        except OSError as exc:
            raise AuvsimError(f"{flag}: cannot write {path}: {exc.strerror or exc}") from None
        finally:
            with contextlib.suppress(FileNotFoundError):
                stage.unlink()
