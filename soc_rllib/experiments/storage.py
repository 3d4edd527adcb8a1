"""Where experiments live: a local path, or a URI (``s3://``, ``gs://``, ...) read through pyarrow, as Tune does.

Tune writes an experiment to ``storage_path/NAME`` through
``pyarrow.fs.FileSystem.from_uri``; the runner and the report reach the same
place the same way. A URI's query (``?endpoint_override=...&scheme=http``) is
kept when a name is appended to it, since pyarrow reads the filesystem's
options from there.

The report reads only small files: for a URI, the experiment's spec, each
trial's ``params.json`` and ``result.json`` and the names of its checkpoint
directories are copied into a local directory (not the checkpoints, which may
hold replay buffers), the report is built there and its files are uploaded
next to the trials.
"""

from __future__ import annotations

import contextlib
import re
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path, PurePosixPath
from urllib.parse import urlsplit, urlunsplit

import pyarrow.fs as pafs


def is_uri(location: str | Path) -> bool:
    """A ``scheme://`` location (Windows drive letters are one character, never a scheme here)."""
    return isinstance(location, str) and len(urlsplit(location).scheme) > 1 and "://" in location


def resolve(storage: str | Path) -> str:
    """A local path made absolute (``~`` expanded), or the URI unchanged."""
    return storage if is_uri(storage) else str(Path(storage).expanduser().resolve())


def join(location: str, *parts: str) -> str:
    """``location/part/...``, the URI's query kept at its end."""
    if not is_uri(location):
        return str(Path(location, *parts))
    url = urlsplit(location)
    return urlunsplit(url._replace(path=str(PurePosixPath(url.path or "/", *parts))))


def safe_label(label: str) -> str:
    """A file-name-safe form of a label (trial directories, figures): runs of other characters than
    ``A-Za-z0-9._-`` become ``_``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", label).strip("_") or "unnamed"


def display(location: str) -> str:
    """The location without a URI's credentials (``s3://KEY:SECRET@bucket``) and query."""
    if not is_uri(location):
        return location
    url = urlsplit(location)
    return urlunsplit(url._replace(netloc=url.netloc.rpartition("@")[2], query=""))


def filesystem(location: str) -> tuple[pafs.FileSystem, str]:
    """The pyarrow filesystem of ``location`` and the path within it."""
    if is_uri(location):
        return pafs.FileSystem.from_uri(location)
    return pafs.LocalFileSystem(), location


def exists(location: str) -> bool:
    fs, path = filesystem(location)
    return fs.get_file_info(path).type != pafs.FileType.NotFound


def read_text(location: str) -> str:
    fs, path = filesystem(location)
    with fs.open_input_stream(path) as stream:
        return stream.read().decode("utf-8")


def write_text(location: str, text: str) -> None:
    """Writes a file, creating its directory (object stores have none to create)."""
    fs, path = filesystem(location)
    fs.create_dir(str(PurePosixPath(path).parent), recursive=True)
    with fs.open_output_stream(path) as stream:
        stream.write(text.encode("utf-8"))


@contextlib.contextmanager
def local_mirror(location: str, files: Iterable[str], directories: str) -> Iterator[Path]:
    """A local directory holding the files of ``location`` named ``files`` and the empty dirs matching ``directories``.

    ``directories`` is a glob on the last path component (``checkpoint_*``): those
    directories are created empty, their contents left where they are. A local
    ``location`` is yielded as it is.
    """
    if not is_uri(location):
        yield Path(location)
        return
    fs, root = filesystem(location)
    wanted = set(files)
    with tempfile.TemporaryDirectory(prefix="soc_rllib_report_") as scratch:
        mirror = Path(scratch) / PurePosixPath(root).name
        mirror.mkdir()
        for info in fs.get_file_info(pafs.FileSelector(root, recursive=True, allow_not_found=True)):
            relative = PurePosixPath(info.path).relative_to(PurePosixPath(root))
            if info.type == pafs.FileType.Directory and relative.match(directories):
                (mirror / relative).mkdir(parents=True, exist_ok=True)
            elif info.type == pafs.FileType.File and relative.name in wanted:
                (mirror / relative).parent.mkdir(parents=True, exist_ok=True)
                pafs.copy_files(info.path, str(mirror / relative), source_filesystem=fs)
        yield mirror


def upload(paths: Iterable[Path], mirror: Path, location: str) -> list[str]:
    """Copies files of ``mirror`` to the same place below ``location``; returns where they went."""
    fs, root = filesystem(location)
    uploaded = []
    for path in paths:
        relative = path.relative_to(mirror).as_posix()
        pafs.copy_files(str(path), f"{root}/{relative}", destination_filesystem=fs)
        uploaded.append(join(display(location), relative))
    return uploaded
