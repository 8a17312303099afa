"""Validation against the SSP 1.0 XML schemas that ship with fmpy (``fmpy/ssp/schema/``).

The XSDs import each other (``SystemStructureCommon.xsd``); those imports are resolved inside the
schema directory only, never over the network. SSP 1.0's XSD 1.0 schemas embed ParameterSets
and ParameterMappings in an SSD through ``xs:any processContents="lax"``, which an XSD 1.0
validator skips; `validate` therefore also checks every inline ``ssv:ParameterSet`` and
``ssm:ParameterMapping`` against its own schema.
"""
from __future__ import annotations

import copy
import functools
import os
from pathlib import Path
from typing import Dict, List

from lxml import etree

from .errors import SchemaValidationError, UnsafeXMLError
from .xml_safe import make_parser

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}

#: root element (Clark notation) -> schema file
SCHEMA_OF_ROOT: Dict[str, str] = {
    f"{{{NS['ssd']}}}SystemStructureDescription": "SystemStructureDescription.xsd",
    f"{{{NS['ssv']}}}ParameterSet": "SystemStructureParameterValues.xsd",
    f"{{{NS['ssm']}}}ParameterMapping": "SystemStructureParameterMapping.xsd",
}


def schema_dir() -> Path:
    """fmpy's directory of SSP 1.0 XSDs."""
    import fmpy

    d = Path(os.path.dirname(fmpy.__file__)) / "ssp" / "schema"
    if not (d / "SystemStructureDescription.xsd").is_file():
        raise FileNotFoundError(f"the SSP 1.0 XSDs are not in {d} (fmpy installation changed?)")
    return d


class _LocalSchemaResolver(etree.Resolver):
    """Resolves xs:import/xs:include to files inside the schema directory; refuses all else."""

    def __init__(self, root: Path):
        super().__init__()
        self.root = root.resolve()

    def resolve(self, url, pubid, context):
        if "://" in url and not url.startswith("file://"):
            raise UnsafeXMLError(f"schema import {url!r} refused: only local schema files are used")
        path = Path(url[len("file://"):] if url.startswith("file://") else url)
        if not path.is_absolute():
            path = self.root / path
        path = path.resolve()
        if path.parent != self.root or not path.is_file():
            raise UnsafeXMLError(f"schema import {url!r} refused: not a file in {self.root}")
        return self.resolve_filename(str(path), context)


@functools.lru_cache(maxsize=None)
def load_schema(name: str) -> etree.XMLSchema:
    """The compiled XSD `name` (e.g. "SystemStructureDescription.xsd"), cached."""
    root = schema_dir()
    parser = make_parser(_LocalSchemaResolver(root))
    doc = etree.parse(str(root / name), parser)
    return etree.XMLSchema(doc)


def _check(element: etree._Element, schema_name: str, file: str, what: str) -> None:
    schema = load_schema(schema_name)
    doc = element.getroottree() if element.getparent() is None \
        else etree.ElementTree(copy.deepcopy(element))
    if schema.validate(doc):
        return
    errors: List[str] = []
    for e in schema.error_log:
        errors.append(f"line {e.line}: {e.message}" if e.line else e.message)
    first_line = schema.error_log[0].line if len(schema.error_log) else None
    msg = f"{what} is not valid against the SSP 1.0 schema {schema_name}:\n    " + \
        "\n    ".join(errors)
    raise SchemaValidationError(msg, file=file, line=first_line or None, errors=errors)


def validate(tree: etree._ElementTree, file: str) -> None:
    """Validate a parsed .ssd/.ssv/.ssm; raise `SchemaValidationError` naming `file` and the lines."""
    root = tree.getroot()
    schema_name = SCHEMA_OF_ROOT.get(root.tag)
    if schema_name is None:
        expected = ", ".join(t.split("}")[1] for t in SCHEMA_OF_ROOT)
        raise SchemaValidationError(
            f"root element {root.tag!r} is not an SSP 1.0 root ({expected} in the SSP 1.0 "
            f"namespaces)", file=file, line=root.sourceline)
    _check(root, schema_name, file, "the file")
    if schema_name == "SystemStructureDescription.xsd":
        for el in root.iterfind(".//ssd:ParameterValues/ssv:ParameterSet", NS):
            _check(el, "SystemStructureParameterValues.xsd", file,
                   f"the inline ssv:ParameterSet at line {el.sourceline}")
        for el in root.iterfind(".//ssd:ParameterMapping/ssm:ParameterMapping", NS):
            _check(el, "SystemStructureParameterMapping.xsd", file,
                   f"the inline ssm:ParameterMapping at line {el.sourceline}")
