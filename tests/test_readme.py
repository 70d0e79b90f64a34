"""Every public name the README uses exists under that name and is not a deprecated alias.

The README shows only current names (renamed ones keep working for a release, with a
``DeprecationWarning``); this test resolves each ``ja.…`` attribute chain in the README's text,
the deprecation warning turned into an error, so a rename that forgets the README fails here.
"""

import re
import warnings
from pathlib import Path

import pytest

import jaxaero as ja

README = Path(__file__).resolve().parent.parent / "README.md"
NAMES = sorted(set(re.findall(r"\bja\.([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)",
                              README.read_text(encoding="utf-8"))))  # fmt: skip


def test_the_readme_names_something():
    assert len(NAMES) > 10  # the pattern still matches the README's style


@pytest.mark.parametrize("name", NAMES)
def test_readme_name_resolves_without_deprecation(name):
    obj = ja
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        for part in name.split("."):
            assert hasattr(obj, part), f"README names ja.{name}, but {part!r} does not exist"
            obj = getattr(obj, part)
