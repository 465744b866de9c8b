"""A small, hostile-input-safe XML reader for tree files.

Tree files come from users and from the internet, so they stay data: the stdlib expat parser
is driven with handlers that make any DOCTYPE, entity, notation or external-entity reference
an error the moment it is seen, before anything is expanded or fetched (billion laughs,
external entities pointing at local files, parameter entities). Files over `MAX_BYTES` are
refused before parsing, and so are elements nested deeper than `MAX_DEPTH` (the loader walks
trees recursively).

The result is a tiny element tree of our own (`Element`): tag, attributes in document order,
children, text, and the file and line each element starts on, so every later error can say
`file:line: message`.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.parsers import expat

from bt_probe.errors import BtProbeError

#: Tree files larger than this are refused before parsing.
MAX_BYTES = 1_000_000
#: Elements nested deeper than this are refused while parsing.
MAX_DEPTH = 200


class TreeError(BtProbeError):
    """A problem with a tree file, rendered exactly as `file:line: message`."""

    def __init__(self, file: str | os.PathLike[str], line: int, message: str) -> None:
        self.file = str(file)
        self.line = int(line)
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.message}"

    def __reduce__(
        self,
    ) -> tuple[
        type[TreeError], tuple[str, int, str]
    ]:  # keep pickling/copying working with the 3-argument constructor
        return (type(self), (self.file, self.line, self.message))

    def key(self) -> tuple[str, int, str]:
        return (self.file, self.line, self.message)


@dataclass
class Element:
    """One XML element: tag, attributes (document order), children, text, source location."""

    tag: str
    attrs: dict[str, str]
    line: int
    file: str
    children: list[Element] = field(default_factory=list)
    text: str = ""

    def get(self, name: str, default: str | None = None) -> str | None:
        return self.attrs.get(name, default)

    def iter(self) -> Iterator[Element]:
        """This element and every descendant, depth first, in document order."""
        yield self
        for child in self.children:
            yield from child.iter()


def read_bytes(path: str | os.PathLike[str], shown: str | None = None) -> bytes:
    """The bytes of a regular file no larger than `MAX_BYTES`, or a TreeError (line 1)."""
    where = shown if shown is not None else str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise TreeError(where, 1, "no such file") from None
    except OSError as e:
        raise TreeError(where, 1, f"cannot read: {e.strerror or e}") from None
    if stat.S_ISDIR(st.st_mode):
        raise TreeError(where, 1, "is a directory, not a tree file")
    if not stat.S_ISREG(st.st_mode):
        raise TreeError(where, 1, "not a regular file")
    if st.st_size > MAX_BYTES:
        raise TreeError(
            where, 1, f"file is {st.st_size} bytes, larger than the {MAX_BYTES}-byte limit"
        )
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise TreeError(where, 1, f"cannot read: {e.strerror or e}") from None
    if len(data) > MAX_BYTES:  # grew between stat and read
        raise TreeError(where, 1, f"file is larger than the {MAX_BYTES}-byte limit")
    return data


def parse_bytes(data: bytes, file: str) -> Element:
    """Parse `data` (the contents of `file`) into an `Element` tree, or raise TreeError."""
    if len(data) > MAX_BYTES:
        raise TreeError(file, 1, f"file is larger than the {MAX_BYTES}-byte limit")
    parser = expat.ParserCreate()
    # Never read external DTD subsets or parameter entities, whatever the document says.
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    parser.ordered_attributes = True
    parser.buffer_text = True

    root: list[Element] = []
    stack: list[Element] = []

    def refuse(what: str) -> Any:
        def handler(*_args: object) -> None:
            raise TreeError(
                file,
                parser.CurrentLineNumber,
                f"{what} are refused: tree files may not use DTDs or entities",
            )

        return handler

    def start(tag: str, attrs: list[str]) -> None:
        line = parser.CurrentLineNumber
        if len(stack) >= MAX_DEPTH:
            raise TreeError(file, line, f"elements are nested deeper than {MAX_DEPTH} levels")
        el = Element(tag, dict(zip(attrs[::2], attrs[1::2], strict=True)), line, file)
        if stack:
            stack[-1].children.append(el)
        else:
            root.append(el)
        stack.append(el)

    def end(_tag: str) -> None:
        el = stack.pop()
        el.text = el.text.strip()

    def text(data: str) -> None:
        if stack:
            stack[-1].text += data

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.StartDoctypeDeclHandler = refuse("DOCTYPE declarations")
    parser.EntityDeclHandler = refuse("entity declarations")
    parser.UnparsedEntityDeclHandler = refuse("entity declarations")
    parser.NotationDeclHandler = refuse("notation declarations")
    parser.ExternalEntityRefHandler = refuse("external entity references")
    parser.SkippedEntityHandler = refuse("entity references")
    parser.ElementDeclHandler = refuse("DTD declarations")
    parser.AttlistDeclHandler = refuse("DTD declarations")
    try:
        parser.Parse(data, True)
    except expat.ExpatError as e:
        message = expat.ErrorString(e.code)
        codes = expat.errors.codes
        if e.code == codes[expat.errors.XML_ERROR_NO_ELEMENTS]:
            if not stack:
                raise TreeError(file, e.lineno, "not an XML tree file: no root element") from None
            el = stack[-1]
            message = f"the file ends inside <{el.tag}> opened on line {el.line}"
            raise TreeError(file, e.lineno, f"XML syntax error: {message}") from None
        if e.code == codes[expat.errors.XML_ERROR_TAG_MISMATCH] and stack:
            el = stack[-1]
            message = f"closing tag does not match <{el.tag}> opened on line {el.line}"
            raise TreeError(file, e.lineno, f"XML syntax error: {message}") from None
        raise TreeError(
            file, e.lineno, f"XML syntax error: {message} (column {e.offset + 1})"
        ) from None
    except RecursionError:  # pragma: no cover - MAX_DEPTH keeps us well below the limit
        raise TreeError(file, parser.CurrentLineNumber, "elements nested too deeply") from None
    except ValueError as e:  # e.g. an encoding expat cannot handle
        raise TreeError(file, 1, f"XML syntax error: {e}") from None
    if not root:
        raise TreeError(file, 1, "not an XML tree file: no root element")
    return root[0]


def parse_file(path: str | os.PathLike[str], shown: str | None = None) -> Element:
    """Read (size-limited) and parse one tree file; errors name it as `shown` (or the path)."""
    where = shown if shown is not None else str(Path(path))
    return parse_bytes(read_bytes(path, where), where)
