"""The manual's build steps (docs/_ext/dmgrasp_docs.py): the command-line reference holds
every command and option of the parser, the API reference every public module and name,
and the docstrings' plain-text conventions are read as written."""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
docs = importlib.import_module("dmgrasp_docs")


def _parsers(parser: argparse.ArgumentParser, prog: str = "dmgrasp"):
    yield prog, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{prog} {name}")


def test_the_cli_reference_has_every_command_and_option(tmp_path):
    build_parser, where = docs.find_build_parser()
    assert where.startswith("planner.cli")
    docs.cli_page(tmp_path / "cli.rst")
    text = (tmp_path / "cli.rst").read_text()
    programs = re.findall(r"^\.\. program:: (.+)$", text, flags=re.M)
    found = dict(_parsers(build_parser()))
    assert set(programs) == set(found) and len(found) > 10
    for prog, parser in found.items():
        block = text.split(f".. program:: {prog}\n", 1)[1].split(".. program::", 1)[0]
        options = re.findall(r"^\.\. option:: (.+)$", block, flags=re.M)
        for action in parser._actions:
            if action.help == argparse.SUPPRESS or isinstance(action, argparse._SubParsersAction):
                continue
            first = action.option_strings[0] if action.option_strings else None
            if first is None:
                assert any(not o.startswith("-") for o in options), (prog, action.dest)
            else:
                assert any(o.split(",")[0].split()[0] == first for o in options), (prog, first)


def test_the_api_reference_has_every_public_module_and_name(tmp_path):
    modules = docs.api_pages(tmp_path)
    public = set()
    for path in (ROOT / "planner").rglob("*.py"):
        parts = list(path.with_suffix("").relative_to(ROOT).parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if not any(part.startswith("_") for part in parts[1:]):
            public.add(".".join(parts))
    assert public <= set(modules), sorted(public - set(modules))
    index = docs.ApiIndex(modules)
    for m in modules:
        page = (tmp_path / f"{m}.rst").read_text()
        assert f".. automodule:: {m}" in page
        for name in index.names[m]:  # described here, or a link to where it is
            assert (f"{m}.{name}\n" in page or f":py:obj:`{name} <" in page
                    or f":py:mod:`{name} <" in page), (m, name)


def test_re_exported_names_resolve_to_their_description(tmp_path):
    docs.api_pages(tmp_path)
    assert docs.ALIASES["planner.GraspAnalysis"] == "planner.analysis.GraspAnalysis"
    assert docs.ALIASES["planner.full_search"] == "planner.search.full.full_search"
    page = (tmp_path / "planner.analysis.rst").read_text()
    assert ".. autoclass:: planner.analysis.GraspAnalysis" in page


def test_plain_text_conventions():
    lines = ["Torques |τ_j| ≤ τ_max,j and ``|x|`` literally; balancing forces f_•.",
             "name: a field whose text",
             "    goes on below it;",
             "other: the next one.",
             "",
             "A literal block::",
             "",
             "    |a| stays",
             "",
             "===== =====",
             "a     |b|",
             "===== =====",
             "",
             "- a list item",
             "  continued"]
    out = docs.plain_text(lines)
    assert out[0] == r"Torques \|τ_j\| ≤ τ_max,j and ``|x|`` literally; balancing forces f\_•."
    assert out[1:4] == ["name: a field whose text", "goes on below it;", "other: the next one."]
    assert out[7] == "    |a| stays"  # literal
    assert out[10] == "a     |b|"  # table cells keep their columns
    assert out[13:] == ["- a list item", "  continued"]
    wrapped = ["the forces (:func:`~planner.trajectory.forces.", "    forces_along`) at f_I"]
    assert docs.plain_text(wrapped) == [  # a role wrapped after a dot is one target again
        "the forces (:func:`~planner.trajectory.forces.forces_along`) at f_I"]


def test_field_sections_are_read_as_written():
    one_name = ["Summary.", "", "Parameters", "----------",
                'objective: "wbar" or "wG".',
                'solver: "auto" (default: the interior point;',
                "    sqpmethod without a C compiler).",
                "", "A paragraph after the section."]
    out = docs.numpy_sections(one_name)
    assert out[2:9] == ["Parameters", "----------", "objective", '    "wbar" or "wG".',
                        "solver", '    "auto" (default: the interior point;',
                        "    sqpmethod without a C compiler)."]
    assert out[-3:] == ["", "", "A paragraph after the section."]  # two blanks end it
    several = ["Attributes", "----------",
               "status, method: see the module docstring;",
               "    method is basis or full.",
               "vertices (V, p), halfspaces_A (F, p): A x ≤ b,",
               "unit rows.",
               "", "Raises", "------", "InvalidInputError", "    For a bad number."]
    out = docs.numpy_sections(several)
    assert out[:6] == [".. rubric:: Attributes", "",
                       "- **status, method** — see the module docstring;",
                       "  method is basis or full.",
                       "- **vertices (V, p), halfspaces_A (F, p)** — A x ≤ b,",
                       "  unit rows."]
    assert out[-4:] == ["Raises", "------", "InvalidInputError", "    For a bad number."]
