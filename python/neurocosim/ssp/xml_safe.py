"""Hardened XML parsing for .ssd/.ssv/.ssm (and nothing else).

lxml with ``resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False`` and a
resolver that refuses every external reference; on top of that any DOCTYPE (and so any entity
declaration: "billion laughs", external entities such as ``file:///etc/passwd``) is refused with
`UnsafeXMLError` - SSP files never need one. The raw bytes are checked before lxml sees them, the
parsed document once more (catches encodings the byte scan cannot read, e.g. UTF-16).
"""
from __future__ import annotations

import codecs
from pathlib import Path
from typing import Optional, Union

from lxml import etree

from .errors import UnsafeXMLError, XMLSyntaxError

#: largest XML file accepted (an SSD of a big system is a few hundred kB)
MAX_XML_BYTES = 64 * 1024 * 1024

_REFUSED_MARKUP = (b"<!DOCTYPE", b"<!ENTITY")


class _RefuseAll(etree.Resolver):
    """Resolves nothing: an external reference raises instead of being fetched."""

    def resolve(self, url, pubid, context):  # noqa: D401 - lxml API
        raise UnsafeXMLError(f"external reference {url!r} refused")


def make_parser(resolver: Optional[etree.Resolver] = None) -> etree.XMLParser:
    """A fresh hardened parser (lxml parsers are not thread-safe, so one per parse).

    External references go to `resolver` (default: one that refuses all of them).
    """
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             huge_tree=False, dtd_validation=False, attribute_defaults=False,
                             remove_comments=False, remove_pis=False, strip_cdata=False)
    parser.resolvers.add(resolver or _RefuseAll())
    return parser


def _decoded_head(data: bytes) -> bytes:
    """The bytes to scan for DOCTYPE/ENTITY: UTF-16/32 input re-encoded as UTF-8."""
    for bom, enc in ((codecs.BOM_UTF32_LE, "utf-32-le"), (codecs.BOM_UTF32_BE, "utf-32-be"),
                     (codecs.BOM_UTF16_LE, "utf-16-le"), (codecs.BOM_UTF16_BE, "utf-16-be")):
        if data.startswith(bom):
            return data[len(bom):].decode(enc, "replace").encode("utf-8")
    if data[:4] in (b"<\x00?\x00", b"\x00<\x00?"):
        enc = "utf-16-le" if data[:1] == b"<" else "utf-16-be"
        return data.decode(enc, "replace").encode("utf-8")
    return data


def parse_xml(data: bytes, file: str) -> etree._ElementTree:
    """Parse `data` (the contents of `file`, used in messages) with the hardened parser."""
    if len(data) > MAX_XML_BYTES:
        raise UnsafeXMLError(f"file is {len(data)} bytes, more than the {MAX_XML_BYTES} accepted "
                             f"for an SSP XML file", file=file)
    scan = _decoded_head(data)
    for marker in _REFUSED_MARKUP:
        pos = scan.find(marker)
        if pos >= 0:
            line = scan.count(b"\n", 0, pos) + 1
            raise UnsafeXMLError(
                f"{marker.decode()[2:]} declaration refused: SSP files must not contain a DOCTYPE or "
                f"entity declarations (entity expansion and external entities are not allowed)",
                file=file, line=line)
    try:
        root = etree.fromstring(data, make_parser())
    except UnsafeXMLError as exc:
        exc.file = file
        raise
    except etree.XMLSyntaxError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else None
        raise XMLSyntaxError(f"not well-formed XML: {exc.msg}", file=file, line=line) from None
    tree = root.getroottree()
    if tree.docinfo.internalDTD is not None or tree.docinfo.externalDTD is not None \
            or tree.docinfo.doctype:
        raise UnsafeXMLError("DOCTYPE refused: SSP files must not contain a DOCTYPE or entity "
                             "declarations", file=file)
    for node in root.iter(etree.Entity):
        raise UnsafeXMLError(f"entity reference {node.text!r} refused", file=file,
                             line=node.sourceline)
    return tree


def parse_xml_file(path: Union[str, Path], display_name: Optional[str] = None) -> etree._ElementTree:
    """Read and parse an XML file; `display_name` (default: the path) names it in messages."""
    path = Path(path)
    name = display_name or str(path)
    size = path.stat().st_size
    if size > MAX_XML_BYTES:
        raise UnsafeXMLError(f"file is {size} bytes, more than the {MAX_XML_BYTES} accepted for "
                             f"an SSP XML file", file=name)
    return parse_xml(path.read_bytes(), name)
