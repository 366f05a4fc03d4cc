"""Malformed and implausible robot descriptions (URDF, DH TOML, in-memory Chain).

Every malformed case raises irb.ModelError whose message names the link or joint at fault;
implausible-but-usable ones load with an irb.ModelWarning naming the link and fail only
under strict=True. The well-formed bases load cleanly (so each case fails for its reason).
"""

from __future__ import annotations

import dataclasses
import re
import warnings

import numpy as np
import pytest
from support.figures import count
from support.paths import DATA

import irb140_fast as irb
from irb140_fast.description import load_dh, load_urdf
from irb140_fast.model import make_joint, validate_chain
from irb140_fast.robot import DEFAULT_URDF

URDF = DEFAULT_URDF.read_text()
TOML = (DATA / "scara_modified.toml").read_text()

_CYCLE = ('<link name="c1"/><link name="c2"/>'
          '<joint name="jc1" type="fixed"><parent link="c1"/><child link="c2"/></joint>'
          '<joint name="jc2" type="fixed"><parent link="c2"/><child link="c1"/></joint>')


def _urdf(old: str, new: str) -> str:
    assert old in URDF, old
    return URDF.replace(old, new, 1)


def _add(xml: str) -> str:
    return _urdf('<link name="tool0"/>', '<link name="tool0"/>' + xml)


# (case, text, regex the message must match: it names the joint or link)
MALFORMED_URDF = [
    ("loop: two parents", _add('<joint name="j_loop" type="fixed"><parent link="link_5"/>'
                               '<child link="link_2"/></joint>'),
     r"link 'link_2' has two parent joints \('j_loop', 'joint_2'\)"),
    ("loop: self", _urdf('<parent link="link_5"/><child link="link_6"/>',
                         '<parent link="link_6"/><child link="link_6"/>'), r"loop.*'link_6'"),
    ("loop: detached cycle", _add(_CYCLE), r"kinematic loop through link 'c[12]'"),
    ("two roots", _add('<link name="orphan"/>'), r"root link.*'orphan'"),
    ("negative mass", _urdf('<mass value="15.99"/>', '<mass value="-15.99"/>'),
     r"link 'link_2': negative mass"),
    ("inertia not PSD", _urdf('ixx="0.3286"', 'ixx="-0.3286"'),
     r"link 'link_2': inertia tensor is not positive semi-definite"),
    ("unknown joint type", _urdf('name="joint_3" type="revolute"', 'name="joint_3" type="screw"'),
     r"joint 'joint_3': unknown joint type 'screw'"),
    ("floating joint", _urdf('name="joint_3" type="revolute"',
                             'name="joint_3" type="floating"'),
     r"joint 'joint_3': joint type 'floating' is not supported"),
    ("planar joint", _urdf('name="joint_3" type="revolute"', 'name="joint_3" type="planar"'),
     r"joint 'joint_3': joint type 'planar' is not supported"),
    ("joint type missing", _urdf('name="joint_3" type="revolute"', 'name="joint_3"'),
     r"joint 'joint_3': unknown joint type None"),
    ("duplicate joint name", _urdf('name="joint_3"', 'name="joint_2"'),
     r"duplicate joint names \['joint_2'\]"),
    ("duplicate link name", _add('<link name="link_2"/>'), r"duplicate link name 'link_2'"),
    ("NaN origin", _urdf('xyz="0.141 0 0"', 'xyz="0.141 nan 0"'),
     r"joint 'joint_5' origin xyz: contains NaN"),
    ("inf origin", _urdf('xyz="0.141 0 0"', 'xyz="0.141 inf 0"'),
     r"joint 'joint_5' origin xyz: contains NaN or inf"),
    ("NaN mass", _urdf('<mass value="15.99"/>', '<mass value="nan"/>'),
     r"link 'link_2' mass: value is NaN"),
    ("inf mass", _urdf('<mass value="15.99"/>', '<mass value="inf"/>'),
     r"link 'link_2': mass is infinite"),
    ("NaN inertia", _urdf('ixx="0.3286"', 'ixx="NaN"'), r"link 'link_2' inertia: ixx is NaN"),
    ("NaN limit", _urdf('lower="-2.00712864"', 'lower="nan"'), r"joint 'joint_5': lower is NaN"),
    ("NaN axis", _urdf('<axis xyz="1 0 0"/>', '<axis xyz="nan 0 0"/>'),
     r"joint 'joint_4' axis: contains NaN"),
    ("zero axis", _urdf('<axis xyz="1 0 0"/>', '<axis xyz="0 0 0"/>'),
     r"joint 'joint_4': axis is the zero vector"),
    ("revolute without limit", _urdf('<limit lower="-2.00712864" upper="2.00712864" '
                                     'effort="40" velocity="6.2832"/>', ''),
     r"joint 'joint_5': a revolute joint needs a <limit>"),
    ("lower > upper", _urdf('lower="-2.00712864" upper="2.00712864"', 'lower="2" upper="-2"'),
     r"joint 'joint_5' \(link 'link_5'\): lower limit 2.0 > upper limit -2.0"),
    ("unknown link", _urdf('<child link="link_6"/>', '<child link="link_7"/>'),
     r"joint 'joint_6': refers to unknown link 'link_7'"),
    ("no parent element", _urdf('<parent link="link_5"/>', ''),
     r"joint 'joint_6': needs <parent"),
    ("joint without name", _urdf('<joint name="joint_3" ', '<joint '),
     r"<joint> element without a 'name'"),
    ("mass not a number", _urdf('<mass value="15.99"/>', '<mass value="heavy"/>'),
     r"link 'link_2' mass: value='heavy' is not a number"),
    ("origin with 2 numbers", _urdf('xyz="0.141 0 0"', 'xyz="0.141 0"'),
     r"joint 'joint_5' origin xyz: expected 3 numbers"),
    ("no movable joint", '<robot name="r"><link name="a"/><link name="tool0"/><joint name="f" '
     'type="fixed"><parent link="a"/><child link="tool0"/></joint></robot>',
     r"no movable joint between the root and the tool link"),
    ("no links", '<robot name="r"></robot>', r"no <link> elements"),
    ("truncated XML", URDF[:700], r"malformed URDF XML"),
    ("wrong root element", '<robt name="x"><link name="a"/></robt>', r"root element is <robt>"),
]


def _toml(old: str, new: str) -> str:
    assert old in TOML, old
    return TOML.replace(old, new, 1)


def _drop_key(key: str, link: int = 2) -> str:
    parts = TOML.split("[[link]]")
    parts[link] = "\n".join(ln for ln in parts[link].splitlines()
                            if not re.match(rf"^{key}\s*=", ln)) + "\n"
    return "[[link]]".join(parts)


MALFORMED_TOML = [
    ("negative mass", _toml("mass = 5.0", "mass = -5.0"), r"link 'link2': negative mass"),
    ("inertia not PSD", _toml("inertia = [0.01, 0.05, 0.055", "inertia = [-0.01, 0.05, 0.055"),
     r"link 'link2': inertia tensor is not positive semi-definite"),
    ("unknown joint type", _toml('joint = "prismatic"', 'joint = "helical"'),
     r"link 3: unknown joint type 'helical'"),
    ("floating joint", _toml('joint = "prismatic"', 'joint = "floating"'),
     r"link 3: unknown joint type 'floating'"),
    ("duplicate names", _toml('name = "elbow"', 'name = "shoulder"'),
     r"duplicate joint names \['shoulder'\]"),
    ("NaN", _toml("a = 0.35", "a = nan"), r"link 2: a: is NaN"),
    ("inf", _toml("a = 0.35", "a = inf"), r"link 2: a: is infinite"),
    ("NaN in com", _toml("com = [0.12, -0.01, 0.02]", "com = [0.12, nan, 0.02]"),
     r"link 2: com: is NaN"),
    ("NaN gravity", _toml("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, nan]"),
     r"gravity: is NaN"),
    ("huge integer", _toml("a = 0.35", "a = 1" + "0" * 400), r"link 2: a: an integer of 401"),
    ("number as string", _toml("a = 0.35", 'a = "0.35"'), r"link 2: a: expected a number"),
    ("number as bool", _toml("a = 0.35", "a = true"), r"link 2: a: expected a number"),
    ("name not a string", _toml('name = "elbow"', "name = {x = 1}"),
     r"link 2: name: expected a non-empty string"),
    ("no convention", _toml('convention = "modified"\n', ""), r"'convention' must be"),
    ("unknown convention", _toml('convention = "modified"', 'convention = "craig"'),
     r"'convention' must be .* got 'craig'"),
    ("no links", TOML.split("[[link]]")[0], r"needs at least one \[\[link\]\]"),
    ("link not a table", 'convention = "standard"\nlink = [1, 2]\n', r"link 1: expected a table"),
    ("unknown key", _toml("a = 0.35", "a = 0.35\nlength = 2"), r"link 2: unknown key.*'length'"),
    ("d on a prismatic joint", _toml("theta = 0.0", "d = 0.0"), r"link 3: a prismatic joint's d"),
    ("theta on a revolute joint", _toml("d = 0.05", "theta = 0.05"),
     r"link 2: a revolute joint's theta"),
    ("qlim of 3", _toml("qlim = [-2.5, 2.5]", "qlim = [-2.5, 0, 2.5]"),
     r"link 1: qlim: expected a list of 2"),
    ("qlim reversed", _toml("qlim = [-2.5, 2.5]", "qlim = [2.5, -2.5]"),
     r"joint 'shoulder' \(link 'link1'\): lower limit 2.5 > upper limit -2.5"),
    ("inertia of 3", _toml("inertia = [0.01, 0.05, 0.055, -0.001, 0.0005, 0.002]",
                           "inertia = [0.01, 0.05, 0.055]"),
     r"link 2: inertia: expected a list of 6"),
    ("gravity of 2", _toml("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]"),
     r"gravity: expected a list of 3"),
    ("negative armature", _toml("armature = 0.2", "armature = -0.2"),
     r"joint 'elbow' \(link 'link2'\): armature = -0.2 is negative"),
    ("NaN velocity limit", _toml("coulomb = 0.4", "coulomb = 0.4\nvelocity_limit = nan"),
     r"link 2: velocity_limit: is NaN"),
    ("malformed TOML", TOML + "\n[[link]\n", r"malformed TOML"),
] + [(f"missing key {key!r}", _drop_key(key), rf"link 2: missing key\(s\) \['{key}'\]")
     for key in ("joint", "a", "alpha", "qlim", "mass", "com", "inertia")]


def test_bases_are_well_formed():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_urdf(URDF).n == 6
        assert load_dh(TOML).n == 4


@pytest.mark.parametrize("case, text, message", MALFORMED_URDF, ids=[c[0] for c in MALFORMED_URDF])
@pytest.mark.parametrize("strict", [False, True])
def test_malformed_urdf(case, text, message, strict):
    count("malformed descriptions tried", int(not strict))  # each case once
    with pytest.raises(irb.ModelError, match=message):
        load_urdf(text, strict=strict)


@pytest.mark.parametrize("case, text, message", MALFORMED_TOML, ids=[c[0] for c in MALFORMED_TOML])
@pytest.mark.parametrize("strict", [False, True])
def test_malformed_toml(case, text, message, strict):
    count("malformed descriptions tried", int(not strict))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning on the way to the error
        with pytest.raises(irb.ModelError, match=message):
            load_dh(text, strict=strict)


def test_malformed_files_through_the_robot_constructors(tmp_path):
    """Robot.from_urdf / from_dh report the same errors for files (and missing files)."""
    bad = tmp_path / "bad.urdf"
    bad.write_text(_urdf('<mass value="15.99"/>', '<mass value="-15.99"/>'))
    with pytest.raises(irb.ModelError, match=r"link 'link_2': negative mass"):
        irb.Robot.from_urdf(bad)
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text(_drop_key("inertia"))
    with pytest.raises(irb.ModelError, match=r"bad.toml: link 2: missing key\(s\) \['inertia'\]"):
        irb.Robot.from_dh(bad_toml)
    with pytest.raises(irb.ModelError, match=r"cannot read URDF .*missing.urdf"):
        irb.Robot.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(irb.ModelError, match=r"cannot read DH table .*missing.toml"):
        irb.Robot.from_dh(tmp_path / "missing.toml")
    with pytest.raises(irb.ModelError, match=r"cannot read URDF .*null byte"):
        irb.Robot.from_urdf("robot\x00.urdf")
    count("malformed descriptions tried", 5)


# In-memory chains: what neither file format can express ------------------------------------

def _chain_with(**fields):
    base = load_dh(TOML)
    joints = list(base.joints)
    j = joints[1]
    kw = {f.name: getattr(j, f.name) for f in dataclasses.fields(j)}
    kw.update(fields)
    joints[1] = make_joint(**kw)
    return dataclasses.replace(base, joints=tuple(joints))


MALFORMED_CHAINS = [
    ("asymmetric inertia", {"inertia": [[0.01, 0.002, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.055]]},
     r"link 'link2': inertia tensor is not symmetric"),
    ("non-unit axis", {"axis": [0.0, 0.0, 2.0]}, r"joint 'elbow' \(link 'link2'\): axis"),
    ("improper rotation", {"rotation": np.diag([1.0, 1.0, -1.0])},
     r"joint 'elbow' \(link 'link2'\): rotation is not a proper rotation"),
    ("unknown type", {"type": "screw"}, r"joint 'elbow' \(link 'link2'\): unknown joint type"),
    ("NaN com", {"com": [0.0, np.nan, 0.0]}, r"joint 'elbow' \(link 'link2'\): centre of mass"),
    ("negative mass", {"mass": -1.0}, r"link 'link2': negative mass"),
    ("NaN offset", {"offset": np.nan}, r"joint 'elbow' \(link 'link2'\): offset is NaN"),
]


@pytest.mark.parametrize("case, fields, message", MALFORMED_CHAINS,
                         ids=[c[0] for c in MALFORMED_CHAINS])
def test_malformed_chain(case, fields, message):
    count("malformed descriptions tried")
    chain = _chain_with(**fields)
    with pytest.raises(irb.ModelError, match=message):
        validate_chain(chain)
    with pytest.raises(irb.ModelError, match=message):
        irb.Robot.from_chain(chain)  # validated before any code is generated


def test_duplicate_names_and_empty_chain():
    base = load_dh(TOML)
    twin = dataclasses.replace(base.joints[1], name=base.joints[0].name)
    with pytest.raises(irb.ModelError, match=r"duplicate joint names \['shoulder'\]"):
        validate_chain(dataclasses.replace(base, joints=(base.joints[0], twin)))
    with pytest.raises(irb.ModelError, match=r"no movable joints"):
        validate_chain(dataclasses.replace(base, joints=()))
    count("malformed descriptions tried", 2)


# Implausible but usable ------------------------------------------------------------------------

IMPLAUSIBLE = [
    ("urdf", "triangle inequality",
     _urdf('ixx="0.3286" ixy="0.0010" ixz="-0.0038" iyy="0.2775"',
           'ixx="0.9" ixy="0" ixz="0" iyy="0.2775"'),
     r"link 'link_2': principal moments .* violate the triangle inequality"),
    ("urdf", "massless link with inertia", _urdf('<mass value="15.99"/>', '<mass value="0"/>'),
     r"link 'link_2': massless link with rotational inertia"),
    ("toml", "triangle inequality",
     _toml("inertia = [0.01, 0.05, 0.055", "inertia = [0.01, 0.05, 0.1"),
     r"link 'link2': principal moments .* violate the triangle inequality"),
    ("toml", "massless link with inertia", _toml("mass = 5.0", "mass = 0.0"),
     r"link 'link2': massless link with rotational inertia"),
]


@pytest.mark.parametrize("kind, case, text, message", IMPLAUSIBLE,
                         ids=[f"{c[0]}-{c[1]}" for c in IMPLAUSIBLE])
def test_implausible_warns_and_fails_under_strict(kind, case, text, message):
    load = load_urdf if kind == "urdf" else load_dh
    with pytest.warns(irb.ModelWarning, match=message):
        chain = load(text)
    assert chain.n in (4, 6)
    with pytest.raises(irb.ModelError, match=message + r".*rejected because strict=True"):
        load(text, strict=True)
    count("implausible descriptions tried")


def test_classic_puma_model_warns_per_link():
    """The published PUMA 560 set lumps the rotor into a massless link 1 (and link 3's
    moments break the triangle inequality): it loads, with one warning per problem."""
    with pytest.warns(irb.ModelWarning) as record:
        load_dh(DATA / "puma560_standard.toml")
    messages = sorted(str(w.message) for w in record)
    assert len(messages) == 3
    assert "link 'link1': massless link with rotational inertia" in messages[0]
    assert "link 'link1': principal moments" in messages[1]
    assert "link 'link3': principal moments" in messages[2]
    with pytest.raises(irb.ModelError, match=r"link 'link1'.*strict=True"):
        irb.Robot.from_dh(DATA / "puma560_standard.toml", strict=True)


def test_packaged_descriptions_load_without_warnings():
    from irb140_fast.robot import DATA as PACKAGE_DATA

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_urdf(DEFAULT_URDF, strict=True).n == 6
        assert load_dh(PACKAGE_DATA / "irb140_paper_dh.toml", strict=True).n == 6
