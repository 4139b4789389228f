"""One policy for the files dsm-jax writes (CLI and library alike).

- Check every output before any solve: [`check_file`][] and [`check_folder`][] refuse an
  existing file (or a non-empty folder) unless `force`, and a path of the wrong kind (a
  folder where a file goes, a file where a folder goes). Messages name the output as the
  user gave it: a CLI flag (`--out`), a study key (`sweep.output`) or a Python argument.
- Write atomically: [`atomic_path`][] hands the writer a temporary name in the target's
  folder (with the target's suffix, so that writers that pick the format from it work) and
  renames it onto the target only when the writer returns; on an error or a
  `KeyboardInterrupt` the temporary file is removed and an existing target is untouched.

No JAX here: the CLI checks outputs before importing the solver.
"""

import contextlib
import os
import secrets
from collections.abc import Callable, Iterator
from pathlib import Path

from .._errors import ConfigError

#: How the refusal tells the user to overwrite, by default (the CLI flag).
FORCE_FLAG = "--force"


def check_file(path, force: bool, where: str, *, flag: str = FORCE_FLAG) -> Path:
    """Refuse `path` as an output file if it exists (unless `force`) or is a folder.

    `where` names the output in the user's terms (`"--out"`, `"sweep.output"`); `flag` is
    how to overwrite (`"--force"` on the command line, `"force=True"` in Python).
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{where} = {str(path)!r}: is a folder; give a file name")
    if path.exists() and not force:
        raise ConfigError(f"{where} = {str(path)!r}: the file exists; pass {flag} to overwrite it")
    return path


def check_folder(path, force: bool, where: str, *, flag: str = FORCE_FLAG) -> Path:
    """Refuse `path` as an output folder if it is a file, or a non-empty folder (unless `force`)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{where} = {str(path)!r}: is a file, not a folder; give a folder for the outputs")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise ConfigError(
            f"{where} = {str(path)!r}: the folder exists and is not empty; pass {flag} to overwrite its files"
        )
    return path


def check_plot(path, force: bool, where: str, *, flag: str = FORCE_FLAG) -> Path:
    """[`check_file`][] for a figure, and its suffix must be a format matplotlib writes."""
    path = check_file(path, force, where, flag=flag)
    if path.suffix:
        from matplotlib.backend_bases import FigureCanvasBase

        formats = FigureCanvasBase.get_supported_filetypes()
        if path.suffix[1:].lower() not in formats:
            raise ConfigError(
                f"{where} = {str(path)!r}: unknown image format {path.suffix!r} "
                f"(use one of {', '.join('.' + f for f in sorted(formats))})"
            )
    return path


def _temporary(path: Path) -> Path:
    """A new, empty file beside `path` with the same suffix (created exclusively, umask permissions)."""
    for _ in range(100):
        tmp = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")
        try:
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(f"{path}: no free temporary name beside it")


@contextlib.contextmanager
def atomic_path(path) -> Iterator[Path]:
    """Context manager: a temporary path to write, renamed onto `path` on success.

    Creates the parent folders. If the body raises (`KeyboardInterrupt` included), the
    temporary file is removed and `path` keeps its old contents (or stays absent).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_with(path, writer: Callable[[Path], object]) -> Path:
    """Call `writer(temporary_path)`, then rename the result onto `path` (see [`atomic_path`][])."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def write_text(path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically."""
    return write_with(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def save_figure(fig, path, **options) -> Path:
    """Save a matplotlib figure to `path` atomically; the format follows `path`'s suffix
    (`png` when it has none)."""
    path = Path(path)
    fmt = path.suffix[1:].lower() or "png"
    return write_with(path, lambda tmp: fig.savefig(tmp, format=fmt, **options))
