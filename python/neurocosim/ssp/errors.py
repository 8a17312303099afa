"""The exceptions of `neurocosim.ssp`: every one a `ValueError` that names the file and element.

`SSPError` carries `file` (the .ssd/.ssv/.ssm/.ssp or FMU the problem is in), `element` (a short
path of the XML element or model object, e.g. ``Connection column.xD -> ctrl.xD``), `line` (the
source line when known) and `severity` ("error" or "warning"). ``str(exc)`` is
``"<file>, line <n>: <element>: <message>"``.

Three families:

* reading refuses and stops: `UnsafeXMLError` (DOCTYPE/entity declarations), `XMLSyntaxError`,
  `SchemaValidationError`, `UnsafeArchiveError` (zip slip, absolute paths, symlinks, zip bombs),
  `UnsupportedFeatureError`;
* the semantic checks collect problems (a list of these exception objects) and
  `neurocosim.ssp.read_ssp` raises them together as one `SSPValidationError`;
* `UnmatchedParameterWarning` is a problem of severity "warning" (SSP 1.0 says a parameter
  name that matches no variable is ignored; we report it).
"""
from __future__ import annotations

from typing import List, Optional, Sequence


class SSPError(ValueError):
    """Base class: a problem in an SSP file, with the file and element it is about."""

    severity = "error"

    def __init__(self, message: str, file: Optional[str] = None, element: Optional[str] = None,
                 line: Optional[int] = None):
        self.message = message
        self.file = None if file is None else str(file)
        self.element = element
        self.line = line
        super().__init__(self._format())

    def _format(self) -> str:
        where = []
        if self.file:
            where.append(self.file if self.line is None else f"{self.file}, line {self.line}")
        if self.element:
            where.append(self.element)
        return ": ".join(where + [self.message])

    def __str__(self) -> str:
        return self._format()


# ---- reading: these stop processing

class UnsafeXMLError(SSPError):
    """A DOCTYPE, entity declaration or entity reference: refused, never expanded or resolved."""


class XMLSyntaxError(SSPError):
    """Not well-formed XML."""


class SchemaValidationError(SSPError):
    """The file does not validate against the SSP 1.0 XSD; `errors` lists the schema messages."""

    def __init__(self, message: str, file: Optional[str] = None, element: Optional[str] = None,
                 line: Optional[int] = None, errors: Sequence[str] = ()):
        self.errors = list(errors)
        super().__init__(message, file, element, line)


class UnsafeArchiveError(SSPError):
    """An archive entry or resource path that could write or read outside the target directory."""


class ArchiveTooLargeError(UnsafeArchiveError):
    """The archive would unpack to more than the allowed number of bytes or entries."""


class UnsupportedFeatureError(SSPError):
    """An SSP feature this package does not implement (named in the message)."""


# ---- semantic problems (collected)

class SemanticError(SSPError):
    """Base of the problems found by the semantic checks."""


class DuplicateNameError(SemanticError):
    """Two elements, connectors, units, parameters ... with the same name where names must be unique."""


class UnknownElementError(SemanticError):
    """A connection names an element that does not exist in its system."""


class UnknownConnectorError(SemanticError):
    """A connection names a connector the element does not have, or a component connector that is
    not a variable of its FMU."""


class ConnectionKindError(SemanticError):
    """The connector kinds of a connection do not give one source and one target (SSP 1.0 5.3.5)."""


class MultipleSourcesError(SemanticError):
    """An input or parameter connector is the target of more than one connection."""


class CausalityMismatchError(SemanticError):
    """A component connector's kind does not match the causality of its FMU variable."""


class TypeMismatchError(SemanticError):
    """Connected connectors, a connector and its FMU variable, or a parameter and its target have
    different types."""


class UnitMismatchError(SemanticError):
    """Units of different dimension, or a unit without a definition, where a conversion is needed."""


class UnconnectedInputError(SemanticError):
    """An FMU input that is neither connected nor bound and has no start value."""


class BindingError(SemanticError):
    """A parameter binding that cannot be applied (variable not settable, bad value, output target)."""


class MissingResourceError(SemanticError):
    """A file the SSD references (FMU, .ssv, .ssm) is not there."""


class InvalidFMUError(SemanticError):
    """A component's FMU cannot be read (no or broken modelDescription.xml)."""


class UnmatchedParameterWarning(SemanticError):
    """A bound parameter name matches no variable or connector (ignored, as SSP 1.0 says)."""

    severity = "warning"


class SSPValidationError(SSPError):
    """Raised by `read_ssp(..., check=True)`: one or more semantic errors, all in `problems`."""

    def __init__(self, problems: Sequence[SSPError], file: Optional[str] = None):
        self.problems: List[SSPError] = list(problems)
        errors = [p for p in self.problems if p.severity == "error"]
        lines = "\n".join(f"  - {p}" for p in errors)
        super().__init__(f"{len(errors)} problem(s):\n{lines}", file=file)


def errors_only(problems: Sequence[SSPError]) -> List[SSPError]:
    """The problems of severity "error"."""
    return [p for p in problems if p.severity == "error"]
