"""SSP archives: deterministic packing and safe unpacking.

`pack_ssp` zips a directory (``SystemStructure.ssd`` at its root, ``resources/`` beside it):
entries sorted by path, fixed timestamps (2026-01-01, as the FMU builder), fixed permissions,
deflate - the same directory gives the same bytes. Symbolic links in the directory are refused.

`unpack_ssp` checks the whole archive before writing anything and refuses, with
`UnsafeArchiveError`: absolute entry names (``/x``, ``C:\\x``, ``\\\\server``), ``..``
components, backslashes, symbolic links, duplicate names, encrypted entries, entries that would
resolve outside the target directory (zip slip), and - with `ArchiveTooLargeError` - archives
whose declared uncompressed size exceeds `max_size` (default 1 GiB) or that have more than
`max_entries` entries. While extracting, the bytes actually inflated are counted too, so an
entry that lies about its size is stopped at the limit (and the partial output removed).
"""
from __future__ import annotations

import os
import re
import shutil
import stat
import zipfile
from pathlib import Path, PurePosixPath
from typing import List, Union

from .errors import ArchiveTooLargeError, UnsafeArchiveError

ZIP_DATE = (2026, 1, 1, 0, 0, 0)
SSD_NAME = "SystemStructure.ssd"
DEFAULT_MAX_SIZE = 1 << 30          # 1 GiB uncompressed
DEFAULT_MAX_ENTRIES = 100_000
_CHUNK = 1 << 20
_DRIVE = re.compile(r"^[A-Za-z]:")


def pack_ssp(directory: Union[str, Path], path: Union[str, Path]) -> Path:
    """Zip `directory` into the .ssp `path` deterministically; returns `path`."""
    directory = Path(directory)
    path = Path(path)
    if not (directory / SSD_NAME).is_file():
        raise UnsafeArchiveError(f"{SSD_NAME} is missing at the root of {directory}",
                                 file=str(directory))
    files: List[Path] = []
    for root, dirs, names in os.walk(directory, followlinks=False):
        for n in list(dirs) + names:
            p = Path(root) / n
            if p.is_symlink():
                raise UnsafeArchiveError(f"symbolic link {p.relative_to(directory).as_posix()!r} "
                                         f"refused: an SSP holds regular files only",
                                         file=str(directory))
        files += [Path(root) / n for n in names]
    out = path.resolve()
    entries = sorted((p.relative_to(directory).as_posix(), p) for p in files
                     if p.resolve() != out and not p.name.endswith(".ssp.tmp"))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, p in entries:
            info = zipfile.ZipInfo(name, ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (stat.S_IFREG | 0o644) << 16
            info.create_system = 3                      # unix, so the mode bits are read back
            with open(p, "rb") as src, zf.open(info, "w") as dst:
                shutil.copyfileobj(src, dst, _CHUNK)
    os.replace(tmp, path)
    return path


def _check_name(info: zipfile.ZipInfo, archive: str) -> PurePosixPath:
    name = info.filename
    what = f"entry {name!r}"
    if not name or "\x00" in name:
        raise UnsafeArchiveError(f"{what} refused: empty name or NUL character", file=archive)
    if "\\" in name:
        raise UnsafeArchiveError(f"{what} refused: backslash in the name (a Windows path "
                                 f"separator could leave the target directory)", file=archive)
    if name.startswith("/") or _DRIVE.match(name):
        raise UnsafeArchiveError(f"{what} refused: absolute path", file=archive)
    parts = PurePosixPath(name).parts
    if ".." in parts:
        raise UnsafeArchiveError(f"{what} refused: '..' component (path traversal, 'zip slip')",
                                 file=archive)
    mode = info.external_attr >> 16
    if stat.S_ISLNK(mode):
        raise UnsafeArchiveError(f"{what} refused: symbolic link", file=archive)
    if stat.S_IFMT(mode) not in (0, stat.S_IFREG, stat.S_IFDIR):
        raise UnsafeArchiveError(f"{what} refused: not a regular file or directory (mode {mode:o})",
                                 file=archive)
    if info.flag_bits & 0x1:
        raise UnsafeArchiveError(f"{what} refused: encrypted", file=archive)
    return PurePosixPath(name)


def check_archive(path: Union[str, Path], max_size: int = DEFAULT_MAX_SIZE,
                  max_entries: int = DEFAULT_MAX_ENTRIES) -> List[zipfile.ZipInfo]:
    """Check every entry of the archive (nothing is written); return the entries."""
    archive = str(path)
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise UnsafeArchiveError(f"not a zip archive: {exc}", file=archive) from None
    with zf:
        infos = zf.infolist()
    if len(infos) > max_entries:
        raise ArchiveTooLargeError(f"{len(infos)} entries, more than the {max_entries} allowed",
                                   file=archive)
    total = 0
    seen = set()
    for info in infos:
        p = _check_name(info, archive)
        key = p.as_posix().rstrip("/")
        if key in seen:
            raise UnsafeArchiveError(f"entry {info.filename!r} refused: duplicate name",
                                     file=archive)
        seen.add(key)
        total += info.file_size
        if total > max_size:
            raise ArchiveTooLargeError(
                f"unpacks to more than {max_size} bytes (limit max_size; declared sizes add up to "
                f"{sum(i.file_size for i in infos)} bytes): refused as a possible zip bomb",
                file=archive)
    return infos


def unpack_ssp(path: Union[str, Path], directory: Union[str, Path],
               max_size: int = DEFAULT_MAX_SIZE, max_entries: int = DEFAULT_MAX_ENTRIES) -> Path:
    """Extract the .ssp (or any zip) `path` into `directory` safely; returns `directory`.

    The directory is created if needed. Nothing is written unless every entry passes the checks.
    """
    archive = str(path)
    infos = check_archive(path, max_size, max_entries)
    directory = Path(directory)
    created = not directory.exists()
    directory.mkdir(parents=True, exist_ok=True)
    root = directory.resolve()
    targets = []
    for info in infos:
        target = root.joinpath(*PurePosixPath(info.filename).parts)
        resolved = Path(os.path.normpath(target))
        if resolved != root and root not in resolved.parents:
            raise UnsafeArchiveError(f"entry {info.filename!r} refused: it would be written outside "
                                     f"{root} ('zip slip')", file=archive)
        targets.append((info, resolved))
    written = 0
    try:
        with zipfile.ZipFile(path) as zf:
            for info, target in targets:
                # a symlink planted earlier in the target directory must not be followed
                for parent in [target] + list(target.parents):
                    if parent == root:
                        break
                    if parent.is_symlink():
                        raise UnsafeArchiveError(f"entry {info.filename!r} refused: the target "
                                                 f"path contains a symbolic link", file=archive)
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                entry_bytes = 0
                with zf.open(info) as src, open(target, "wb") as dst:
                    while True:
                        chunk = src.read(_CHUNK)
                        if not chunk:
                            break
                        entry_bytes += len(chunk)
                        written += len(chunk)
                        if written > max_size or entry_bytes > info.file_size:
                            raise ArchiveTooLargeError(
                                f"entry {info.filename!r} inflates beyond its declared size or the "
                                f"{max_size}-byte limit: refused as a possible zip bomb", file=archive)
                        dst.write(chunk)
    except BaseException:
        if created:
            shutil.rmtree(directory, ignore_errors=True)
        raise
    return directory


def list_entries(path: Union[str, Path]) -> List[str]:
    """The entry names of an archive, in archive order."""
    with zipfile.ZipFile(path) as zf:
        return zf.namelist()
