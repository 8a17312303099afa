"""Resolving the URIs an SSD references (component sources, .ssv and .ssm files) to files.

Relative URIs resolve against the directory of the SSD (``sourceBase="SSD"``, RFC 3986,
percent-decoded). Inside an SSP (an archive or an unpacked SSP directory: ``contained``) a
reference must stay inside that directory: absolute paths, ``file:`` URIs and ``..`` that leaves
it are refused with `UnsafeArchiveError`. A plain .ssd on disk may reference anything local
(relative, absolute, ``file:``). Network URIs (http, https, ...) are not fetched.
"""
from __future__ import annotations

import os
import re
from pathlib import Path, PurePosixPath
from typing import Optional
from urllib.parse import unquote, urlsplit

from .errors import UnsafeArchiveError, UnsupportedFeatureError

_WINDOWS_DRIVE = re.compile(r"^[A-Za-z]:[\\/]")


def resolve_uri(uri: str, base_dir: Path, contained: bool, file: Optional[str] = None,
                element: Optional[str] = None, line: Optional[int] = None) -> Path:
    """The local file `uri` names (it need not exist); raises on unsafe or unsupported URIs."""
    parts = urlsplit(uri)
    scheme = parts.scheme.lower()
    if _WINDOWS_DRIVE.match(uri):
        scheme = ""
    if scheme not in ("", "file"):
        raise UnsupportedFeatureError(
            f"URI {uri!r}: only relative references and file: URIs are supported (no network access)",
            file=file, element=element, line=line)
    if scheme == "file" or parts.query or parts.fragment:
        if contained:
            raise UnsafeArchiveError(
                f"URI {uri!r} refused: a reference inside an SSP must be a relative path within it",
                file=file, element=element, line=line)
        if parts.query or parts.fragment:
            raise UnsupportedFeatureError(f"URI {uri!r}: queries and fragments are not supported",
                                          file=file, element=element, line=line)
        if parts.netloc not in ("", "localhost"):
            raise UnsupportedFeatureError(f"URI {uri!r}: remote file URIs are not supported",
                                          file=file, element=element, line=line)
        return Path(unquote(parts.path))
    path_text = unquote(uri)
    if contained:
        if "\\" in path_text or _WINDOWS_DRIVE.match(path_text) or path_text.startswith("/"):
            raise UnsafeArchiveError(
                f"URI {uri!r} refused: a reference inside an SSP must be a relative path within it",
                file=file, element=element, line=line)
        rel = PurePosixPath(path_text)
        target = (base_dir / Path(*rel.parts)) if rel.parts else base_dir
        root = base_dir.resolve()
        resolved = Path(os.path.normpath(str(target)))
        try:
            resolved.relative_to(Path(os.path.normpath(str(base_dir))))
        except ValueError:
            raise UnsafeArchiveError(f"URI {uri!r} refused: it points outside the SSP",
                                     file=file, element=element, line=line) from None
        # symlinks inside an unpacked directory must not lead out either
        if target.exists():
            try:
                target.resolve().relative_to(root)
            except ValueError:
                raise UnsafeArchiveError(f"URI {uri!r} refused: it resolves outside the SSP "
                                         f"(symbolic link)", file=file, element=element,
                                         line=line) from None
        return resolved
    p = Path(path_text)
    return p if p.is_absolute() else Path(os.path.normpath(str(base_dir / p)))


def display(path: Path, base_dir: Optional[Path]) -> str:
    """`path` relative to `base_dir` when inside it (for messages), else as is."""
    if base_dir is not None:
        try:
            return Path(path).relative_to(base_dir).as_posix()
        except ValueError:
            pass
    return str(path)
