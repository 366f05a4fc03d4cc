"""Fuzz the URDF and DH-TOML readers: any text gives a Chain or a ModelError, nothing else.

Mutations of real descriptions (deleted / duplicated spans, injected tokens, replaced
numbers) and randomly structured documents (link graphs with loops and branches, TOML tables
with wrong types). A per-example deadline turns a hang into a failure. Bounded example
counts keep the run to a few seconds; IRB140_FAST_FUZZ=K runs K examples per test.
"""

from __future__ import annotations

import math
import os
import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.figures import count
from support.paths import DATA
from support.random_robots import to_toml

import irb140_fast as irb
from irb140_fast.description import load_dh, load_urdf
from irb140_fast.robot import DEFAULT_URDF

EXAMPLES = int(os.environ.get("IRB140_FAST_FUZZ", "0"))
FUZZ = settings(max_examples=EXAMPLES or 150, deadline=2000, database=None,
                derandomize=not EXAMPLES, suppress_health_check=[HealthCheck.too_slow])

URDF = DEFAULT_URDF.read_text()
TOML = (DATA / "scara_modified.toml").read_text()
URDF_TOKENS = ["<", ">", "/>", '"', "=", " ", "nan", "inf", "-inf", "-1", "0", "1e400", "-0.5",
               "joint", "link", "<link name=\"x\"/>", 'type="floating"', 'type="fixed"',
               'type="continuous"', 'type="prismatic"', "<robot>", "</robot>", "<!--", "-->",
               "<inertial>", "</inertial>", '<mass value="-1"/>', "&amp;", "&bogus;", "\x00",
               "é", "<![CDATA[", "]]>", '<axis xyz="0 0 0"/>', 'xyz="1 2"', "rpy", "tool0"]
TOML_TOKENS = ["[", "]", "[[link]]", "=", '"', ",", "\n", " ", "nan", "inf", "-inf", "1e400",
               "-1", "0", "true", "{}", "[]", '"revolute"', '"prismatic"', '"x"', "joint",
               "mass", "inertia", "qlim", "com", "a", "alpha", "d", "theta", "offset", "#",
               "1" + "0" * 30, "0x10", "1979-05-27", "'''", '"""', "\\"]


def _loads_or_model_error(load, text: str) -> None:
    count("fuzz examples")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ModelWarning (and numpy's) are allowed
        try:
            chain = load(text)
        except irb.ModelError:
            return
    assert chain.n >= 1
    chain.content_hash()  # a loaded chain is complete enough to key the cache


@st.composite
def mutated(draw, base: str, tokens: list[str]) -> str:
    text = base
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["delete", "duplicate", "insert", "replace_number"]))
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 200)))
        if op == "delete":
            text = text[:i] + text[j:]
        elif op == "duplicate":
            text = text[:j] + text[i:j] + text[j:]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(tokens)) + text[i:]
        else:  # replace the first number at or after i
            k = next((m for m in range(i, len(text)) if text[m].isdigit()), None)
            if k is not None:
                end = k
                while end < len(text) and (text[end].isdigit() or text[end] in ".e-"):
                    end += 1
                text = text[:k] + draw(st.sampled_from(tokens)) + text[end:]
    return text


@FUZZ
@given(text=mutated(URDF, URDF_TOKENS))
def test_mutated_urdf(text):
    _loads_or_model_error(load_urdf, text)


@FUZZ
@given(text=mutated(TOML, TOML_TOKENS))
def test_mutated_toml(text):
    _loads_or_model_error(load_dh, text)


# Random structure -------------------------------------------------------------------------

LINKS = ["base", "l1", "l2", "l3", "l4", "tool0"]
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-3, 3).map(str), st.sampled_from(["", "x", "1 2", "1e999", "-0"]))


GOOD_NUMBER = st.floats(-2, 2).map(repr)


@st.composite
def urdf_graphs(draw) -> str:
    """Links and joints over a small name set: chains, trees, loops, orphans. Half the
    examples start from a valid chain base → l1 → … → tool0 and add a few random joints."""
    valid = draw(st.booleans())
    number = GOOD_NUMBER if valid else NUMBER_TEXT
    if valid:
        links = LINKS[: draw(st.integers(2, len(LINKS)))]
        edges = [(a, b) for a, b in zip(links, links[1:], strict=False)]
    else:
        links = draw(st.lists(st.sampled_from(LINKS), min_size=1, max_size=7))
        edges = []
    edges += [(draw(st.sampled_from(LINKS)), draw(st.sampled_from(LINKS)))
              for _ in range(draw(st.integers(0, 2 if valid else 7)))]
    parts = []
    for name in links:
        inertial = ""
        if draw(st.booleans()):
            m = draw(st.floats(0, 5).map(repr) if valid else NUMBER_TEXT)
            ixx, iyy, izz = (draw(st.floats(0.1, 0.2).map(repr) if valid else NUMBER_TEXT)
                             for _ in range(3))
            inertial = (f'<inertial><mass value="{m}"/><inertia ixx="{ixx}" iyy="{iyy}" '
                        f'izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>')
        parts.append(f'<link name="{name}">{inertial}</link>')
    kinds = ["revolute", "prismatic", "continuous", "fixed"]
    for k, (parent, child) in enumerate(edges):
        kind = draw(st.sampled_from(kinds if valid else kinds + ["floating", "planar", ""]))
        axis = " ".join(draw(number) for _ in range(3))
        lo, hi = sorted([draw(st.floats(-3, 3)), draw(st.floats(-3, 3))]) if valid else (
            draw(NUMBER_TEXT), draw(NUMBER_TEXT))
        name = f"j{k}" if valid else draw(st.sampled_from([f"j{k}", "j0", ""]))
        parts.append(f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
                     f'<child link="{child}"/><origin xyz="{axis}" rpy="0 0 0"/>'
                     f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}"/></joint>')
    return '<robot name="fuzz">' + "".join(parts) + "</robot>"


@FUZZ
@given(text=urdf_graphs())
def test_random_urdf_graphs(text):
    _loads_or_model_error(load_urdf, text)


TOML_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**30), 10**30),
    st.booleans(), st.sampled_from(["revolute", "prismatic", "standard", "x", ""]),
    st.lists(st.one_of(st.floats(-10, 10), st.integers(-3, 3), st.just("a")), max_size=7))
LINK_KEYS = ["joint", "a", "alpha", "d", "theta", "offset", "qlim", "mass", "com", "inertia",
             "armature", "viscous", "coulomb", "velocity_limit", "effort_limit", "name", "zz"]


GOOD_ROW = {"joint": st.sampled_from(["revolute", "prismatic"]), "a": st.floats(-1, 1),
            "alpha": st.floats(-4, 4), "qlim": st.just([-1.0, 1.0]), "mass": st.floats(0, 5),
            "com": st.lists(st.floats(-1, 1), min_size=3, max_size=3),
            "inertia": st.tuples(st.floats(0.1, 0.2), st.floats(0.1, 0.2),
                                 st.floats(0.1, 0.2)).map(lambda t: [*t, 0.0, 0.0, 0.0])}


@st.composite
def toml_documents(draw) -> str:
    """Schema-shaped TOML with random keys, values and types (incl. missing keys). Half the
    examples are valid rows with one key dropped, retyped or added at random, or none."""
    doc: dict = {"name": draw(st.sampled_from(["r", "dup"])),
                 "convention": draw(st.sampled_from(["standard", "modified", "other"]))}
    if draw(st.booleans()):
        doc["gravity"] = draw(TOML_VALUES)
    rows = []
    for _ in range(draw(st.integers(0, 4))):
        if draw(st.booleans()):
            row = {k: draw(v) for k, v in GOOD_ROW.items()}
            change = draw(st.sampled_from([None, "drop", "retype"]))
            key = draw(st.sampled_from(LINK_KEYS))
            if change == "drop":
                row.pop(key, None)
            elif change == "retype":
                row[key] = draw(TOML_VALUES)
        else:
            keys = draw(st.lists(st.sampled_from(LINK_KEYS), unique=True,
                                 max_size=len(LINK_KEYS)))
            row = {k: draw(TOML_VALUES) for k in keys}
        rows.append(row)
    doc["link"] = rows  # an empty list writes no [[link]] table at all
    return to_toml(doc)


@FUZZ
@given(text=toml_documents())
def test_random_toml_documents(text):
    _loads_or_model_error(load_dh, text)


@FUZZ
@given(text=st.text(max_size=300))
def test_arbitrary_text(text):
    """Any string at all: read as XML, TOML, or a file name, never anything but ModelError."""
    _loads_or_model_error(load_urdf, text)
    _loads_or_model_error(load_dh, text)


def test_fuzz_strategies_reach_successful_loads():
    """The generators are not trivially broken: unmutated bases load."""
    assert load_urdf(URDF).n == 6 and load_dh(TOML).n == 4
    assert math.isfinite(load_dh(to_toml({"convention": "standard", "link": [{
        "joint": "revolute", "a": 0.1, "alpha": 0.0, "qlim": [-1.0, 1.0], "mass": 1.0,
        "com": [0.0, 0.0, 0.0], "inertia": [0.1, 0.1, 0.1, 0.0, 0.0, 0.0]}]})).joints[0].mass)
