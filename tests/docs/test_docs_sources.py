"""The documentation's sources cover what they promise: every public entry point in the API reference
with a Parameters section, every article equation 1-17 beside a cross-reference to its code."""

import importlib
import inspect
import re
from pathlib import Path

import pytest

import evenergy

DOCS = Path(__file__).resolve().parents[2] / "docs"
PUBLIC = [n for n in evenergy.__all__ if n != "__version__"]


def _parameters_section(doc: str) -> list[str]:
    """Parameter names listed under a numpydoc ``Parameters`` heading (empty when there is none)."""
    m = re.search(r"^Parameters\n-{3,}\n(.*?)(?:\n\S[^\n]*\n-{3,}\n|\Z)", doc, re.M | re.S)
    if not m:
        return []
    return re.findall(r"^(\*{0,2}\w[\w, ]*?)\s*(?::|$)", m.group(1), re.M)


@pytest.mark.parametrize("name", PUBLIC)
def test_every_public_entry_point_has_a_parameters_section(name):
    obj = getattr(evenergy, name)
    doc = inspect.getdoc(obj) or ""
    assert _parameters_section(doc), f"evenergy.{name}: its docstring has no numpydoc Parameters section"


def test_the_parameters_check_tells_a_missing_section():
    assert _parameters_section("Summary.\n\nReturns\n-------\nint\n    a number\n") == []
    assert _parameters_section("Summary.\n\nParameters\n----------\nx : int\n    a number\n") == ["x"]


def test_api_reference_lists_exactly_the_public_names():
    text = (DOCS / "api.rst").read_text()
    listed = re.findall(r"^   (\w+)$", text, re.M)
    assert sorted(listed) == sorted(PUBLIC)


def test_every_article_equation_is_linked_to_code():
    text = (DOCS / "model.rst").read_text()
    blocks = re.split(r"^\*\*Eq\. ", text, flags=re.M)[1:]
    seen = {}
    for b in blocks:
        nums = [int(x) for x in re.findall(r"(\d+)\*\*", b.split("\n", 1)[0])]
        refs = re.findall(r":(?:func|class):`([\w.]+)`", b)
        for n in nums:
            seen[n] = refs
    assert sorted(seen) == list(range(1, 18)), f"equations documented: {sorted(seen)}"
    for n, refs in seen.items():
        assert refs, f"eq. {n}: no :func: or :class: reference to its code"
        for ref in refs:  # each target exists, so that the page and the code cannot drift apart
            mod, _, attr = ref.rpartition(".")
            owner = importlib.import_module(mod) if mod != "evenergy" else evenergy
            assert hasattr(owner, attr), f"eq. {n}: {ref} does not exist"
