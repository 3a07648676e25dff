"""Safe XML parsing: no entity expansion, no network, no DTD loading."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from lxml import etree

from morphformer.embodiment.errors import InvalidDescriptionError, UnsafeXMLError

_PARSER = etree.XMLParser(
    resolve_entities=False,
    no_network=True,
    load_dtd=False,
    dtd_validation=False,
    huge_tree=False,
    remove_comments=True,
)


def parse_xml(path: Path) -> etree._Element:
    """Parse `path` and return its root element; a DOCTYPE that declares entities is refused.

    Robot descriptions never need entities; refusing them stops entity-expansion bombs before
    anything is expanded (lxml leaves the references unexpanded with `resolve_entities=False`).
    """
    unsafe = UnsafeXMLError(
        f"{path}: the DOCTYPE declares XML entities, which robot descriptions never need (and which "
        "can expand into gigabytes); remove the <!DOCTYPE ...> block"
    )
    try:
        tree = etree.parse(str(path), _PARSER)
    except etree.XMLSyntaxError as err:
        if "entity" in str(err).lower():  # libxml2 stops amplification bombs itself
            raise unsafe from None
        raise InvalidDescriptionError(f"{path}: not well-formed XML ({err}); fix the file") from None
    except (OSError, UnicodeError) as err:  # libxml2 reports bad bytes for the declared encoding as a read error
        if "encoding" in str(err).lower() or isinstance(err, UnicodeError):
            raise InvalidDescriptionError(
                f"{path}: bytes that are not valid in the file's encoding (UTF-8 unless <?xml ... encoding=...?> says "
                f"otherwise; {str(err).splitlines()[0]}); save the file as UTF-8"
            ) from None
        raise InvalidDescriptionError(f"{path}: cannot be read ({str(err).splitlines()[0]})") from None
    dtd = tree.docinfo.internalDTD
    if dtd is not None and any(True for _ in dtd.iterentities()):
        raise unsafe
    return tree.getroot()


# Attributes that hold names or paths, never numbers (a joint may be named "inf").
TEXT_ATTRIBUTES = frozenset(
    [
        "name",
        "joint",
        "joint1",
        "joint2",
        "link",
        "body",
        "body1",
        "body2",
        "site",
        "geom",
        "tendon",
        "actuator",
        "class",
        "childclass",
        "file",
        "filename",
        "mesh",
        "material",
        "texture",
        "hfield",
        "type",
        "model",
        "version",
        "target",
        "prefix",
        "objtype",
        "objname",
        "refname",
        "camera",
        "mode",
    ]
)
FLOAT32_MAX = float(np.finfo(np.float32).max)


def _numbers(text: str) -> list[float] | None:
    """The attribute's numbers, or None when it is not a list of numbers (text, a name)."""
    try:
        return [float(t) for t in text.split()]
    except ValueError:
        return None


def check_numbers(root: etree._Element, path: Path) -> None:
    """Every numeric attribute of a URDF or MJCF (`xyz`, `rpy`, `pos`, `range`, `mass`, ...) is
    finite and within float32 (what MuJoCo and the model compute in); text attributes are skipped."""
    for element in root.iter(tag=etree.Element):
        for key, text in element.attrib.items():
            if key in TEXT_ATTRIBUTES:
                continue
            values = _numbers(text)
            if values and not all(math.isfinite(v) and abs(v) <= FLOAT32_MAX for v in values):
                name = element.get("name")
                where = f"<{element.tag}{f' name={name!r}' if name else ''}> (line {element.sourceline})"
                raise InvalidDescriptionError(
                    f"{path}: {where} {key}={text[:80]!r}: every number must be finite and within float32 "
                    f"(|x| <= {FLOAT32_MAX:.4g}); fix the value"
                )
