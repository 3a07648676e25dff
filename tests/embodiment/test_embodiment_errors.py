"""Bad input: a specific EmbodimentError from the API, one line and exit 2 from the CLI."""

import time

import pytest

from morphformer.cli import main
from morphformer.embodiment import load_embodiment
from morphformer.embodiment.errors import (
    DescriptionNotFoundError,
    JointLimitError,
    KinematicCycleError,
    NoMovableJointError,
    UnknownEmbodimentError,
    UnknownJointError,
    UnsafeXMLError,
)

BOMB_DOCTYPE = (
    '<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
    + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(9))
    + "]>"
)


def bad_inputs(make_urdf, tmp_path):
    """name -> (CLI arguments, expected exception type, text the message must contain)."""
    bomb = make_urdf([("a", "revolute", "base", "l1")], name="bomb", doctype=BOMB_DOCTYPE)
    bomb.write_text(bomb.read_text().replace('name="bomb"', 'name="&j;"'))
    cycle = make_urdf([("a", "revolute", "l1", "l2"), ("b", "revolute", "l2", "l1")], name="cycle")
    inf = make_urdf([("a", "revolute", "base", "l1", '<axis xyz="0 0 1"/><limit lower="-inf" upper="1"/>')], name="inf")
    fixed = make_urdf([("a", "fixed", "base", "l1")], name="fixed_only")
    return {
        "missing file": ([str(tmp_path / "nope.urdf")], DescriptionNotFoundError, "no such file"),
        "unknown built-in": (["pandaa"], UnknownEmbodimentError, "built-in"),
        "xml bomb": ([str(bomb)], UnsafeXMLError, "entities"),
        "cycle": ([str(cycle)], KinematicCycleError, "cycle"),
        "unknown action joint": (["panda", "--action-joints", "panda_joint1,elbow"], UnknownJointError, "panda_joint7"),
        "mimic as action joint": (["panda", "--action-joints", "panda_finger_joint2"], UnknownJointError, "mimics"),
        "non-finite limit": ([str(inf)], JointLimitError, "non-finite"),
        "no movable joint": ([str(fixed)], NoMovableJointError, "no movable joint"),
    }


CASES = [
    "missing file",
    "unknown built-in",
    "xml bomb",
    "cycle",
    "unknown action joint",
    "mimic as action joint",
    "non-finite limit",
    "no movable joint",
]


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_a_specific_error_type(case, make_urdf, tmp_path):
    argv, error, text = bad_inputs(make_urdf, tmp_path)[case]
    joints = argv[2].split(",") if len(argv) > 2 else None
    with pytest.raises(error, match=text):
        load_embodiment(argv[0], joints)


@pytest.mark.parametrize("case", CASES)
def test_bad_input_gives_one_line_and_exit_2_from_the_cli(case, make_urdf, tmp_path, capsys):
    argv, _, text = bad_inputs(make_urdf, tmp_path)[case]
    assert main(["embodiment", "show", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and text in err
    assert "Traceback" not in err


def test_xml_bomb_is_refused_fast(make_urdf):
    bomb = make_urdf([("a", "revolute", "base", "l1")], name="bomb", doctype=BOMB_DOCTYPE)
    bomb.write_text(
        bomb.read_text().replace('<link name="base">', '<link name="base">&j;')
    )  # in text, not an attribute
    start = time.perf_counter()
    with pytest.raises(UnsafeXMLError):
        load_embodiment(bomb)
    assert time.perf_counter() - start < 1.0
