"""The text templates of every generated file, and the provenance fields their banners share.

``template(name)`` loads ``<name>`` (a :class:`string.Template`) from this folder;
``provenance(chain, prefix)`` is the fill every banner (``robot.*.in``, ``ik.*.in``) uses.
"""

from __future__ import annotations

import string
from pathlib import Path

import sympy as sp

from irb140_fast.model import Chain

from .. import GENERATOR_VERSION

HERE = Path(__file__).parent


def template(name: str) -> string.Template:
    """The template file ``name`` (e.g. ``"kernel.c.in"``) of this folder."""
    return string.Template((HERE / name).read_text())


def provenance(chain: Chain, prefix: str) -> dict[str, str]:
    """Banner fields: C prefix (and upper case), robot name, source file, chain hash, tools."""
    return dict(prefix=prefix, PREFIX=prefix.upper(), name=chain.name,
                source=Path(chain.source).name if chain.source else "<memory>",
                hash=chain.content_hash(), version=GENERATOR_VERSION, sympy=sp.__version__)
