"""Safe XML parsing: no entity expansion, no network, no DTD loading."""

from __future__ import annotations

from pathlib import Path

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
