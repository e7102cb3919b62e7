"""The build steps of dmgrasp's manual (a local Sphinx extension, ``docs/conf.py``).

At ``builder-inited`` — before Sphinx reads a source — it writes into ``docs/_generated/``:

* ``api/``: one page per module of ``planner``, found by walking the package (nothing is
  listed by hand, so renamed or new modules appear by themselves).  A module's public
  names are its ``__all__`` where it has one, otherwise the classes and functions it
  defines; a name a package re-exports from a documented module is a link to that
  module's entry (each object is described once);
* ``cli.rst``: the command-line reference, from the CLI's own argparse parser
  (``build_parser`` in ``planner.cli`` or one of its submodules);
* ``examples/``: every ``examples/*.py`` run into its own folder (its printed output and
  the PNG/HTML files it writes are what the pages show), and ``examples.rst``, the
  gallery;
* ``notebooks/``: copies of ``notebooks/*.ipynb`` executed by nbclient (the committed
  notebooks have no outputs), which myst-nb renders without running a kernel itself.

Examples and notebooks are re-run only when their source, the package or the models
change (a content hash in ``_generated/stamps.json``).  Any failure stops the build.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import json
import os
import pkgutil
import re
import shutil
import subprocess
import sys
import textwrap
import time
from argparse import SUPPRESS, Action, ArgumentParser
from enum import Enum
from pathlib import Path

from sphinx.errors import ExtensionError
from sphinx.util import logging as sphinx_logging

LOG = sphinx_logging.getLogger(__name__)
ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "planner"
EXAMPLE_TIMEOUT = 300  # [s] one example
CELL_TIMEOUT = 600  # [s] one notebook cell


# ------------------------------------------------------------------ stamps (the cache)
def _digest(*paths: Path) -> str:
    h = hashlib.sha256()
    for base in paths:
        files = [base] if base.is_file() else sorted(
            p for p in base.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
        for p in files:
            h.update(str(p.relative_to(ROOT)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


class Stamps:
    """Content hashes of what was generated, so unchanged work is not redone."""

    def __init__(self, path: Path):
        self.path = path
        self.data = json.loads(path.read_text()) if path.exists() else {}

    def fresh(self, key: str, digest: str, *outputs: Path) -> bool:
        return self.data.get(key) == digest and all(p.exists() for p in outputs)

    def set(self, key: str, digest: str) -> None:
        self.data[key] = digest
        self.path.write_text(json.dumps(self.data, indent=1, sort_keys=True))


# ------------------------------------------------------------------ API reference
def discover(root: str = PACKAGE) -> list[str]:
    """Every importable public module of the package, packages first in tree order."""

    def fail(name):
        raise ExtensionError(f"dmgrasp_docs: cannot import {name} while walking {root}")

    pkg = importlib.import_module(root)
    names = [root]
    for info in pkgutil.walk_packages(pkg.__path__, root + ".", onerror=fail):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue  # private modules, __main__
        names.append(info.name)
    return sorted(names, key=lambda n: n.split("."))


def public_names(mod) -> list[str]:
    """A module's public API: ``__all__``, else the classes and functions it defines."""
    if hasattr(mod, "__all__"):
        return [str(n) for n in mod.__all__]
    return [n for n, v in vars(mod).items() if not n.startswith("_")
            and (inspect.isclass(v) or inspect.isfunction(v))
            and getattr(v, "__module__", None) == mod.__name__]


def _summary(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    first = doc.strip().split("\n\n")[0].replace("\n", " ").strip()
    return first


def _rst_escape(text: str) -> str:
    return re.sub(r"([\\`*_|\[\]<>:])", r"\\\1", text)


class ApiIndex:
    """Where every public object is described: (module, name) → canonical target."""

    def __init__(self, modules: list[str]):
        self.modules = {m: importlib.import_module(m) for m in modules}
        self.names = {m: public_names(mod) for m, mod in self.modules.items()}

    def obj(self, module: str, name: str):
        try:
            return getattr(self.modules[module], name)
        except AttributeError as exc:
            raise ExtensionError(f"dmgrasp_docs: {module}.__all__ lists {name!r}, which "
                                 f"it does not have") from exc

    def home(self, module: str, name: str) -> str | None:
        """The documented module an object re-exported by ``module`` is described in."""
        value = self.obj(module, name)
        if inspect.ismodule(value):
            return value.__name__ if value.__name__ in self.modules else None
        if not (inspect.isclass(value) or inspect.isfunction(value)):
            return None
        home = getattr(value, "__module__", None)
        qual = getattr(value, "__qualname__", "")
        if home == module or home not in self.modules or "." in qual:
            return None
        mod = self.modules[home]
        if getattr(mod, qual, None) is value and qual in self.names[home]:
            return home
        return None


def _directive(index: ApiIndex, module: str, name: str) -> str:
    value = index.obj(module, name)
    target = f"{module}.{name}"
    if inspect.isclass(value):
        if issubclass(value, BaseException):
            return f".. autoexception:: {target}\n   :members:\n   :show-inheritance:\n"
        if issubclass(value, Enum):
            return (f".. autoclass:: {target}\n   :members:\n   :undoc-members:\n"
                    "   :member-order: bysource\n")
        return f".. autoclass:: {target}\n   :members:\n   :show-inheritance:\n"
    if inspect.isfunction(value) or inspect.isbuiltin(value):
        return f".. autofunction:: {target}\n"
    opts = "" if len(repr(value)) <= 80 else "   :no-value:\n"
    return f".. autodata:: {target}\n{opts}"


def _write(path: Path, text: str) -> None:
    """Write ``text`` unless the file already holds it (Sphinx re-reads changed files only)."""
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _title(text: str, char: str = "=") -> str:
    return f"{text}\n{char * len(text)}\n"


ALIASES: dict[str, str] = {}  # a re-exported name → where it is described


def api_pages(out: Path) -> list[str]:
    """Write one page per module and the index; returns the documented modules."""
    modules = discover()
    index = ApiIndex(modules)
    out.mkdir(parents=True, exist_ok=True)
    for stale in set(out.glob("*.rst")) - {out / f"{m}.rst" for m in modules} - {out / "index.rst"}:
        stale.unlink()
    children: dict[str, list[str]] = {m: [] for m in modules}
    for m in modules[1:]:
        parent = m.rsplit(".", 1)[0]
        while parent not in children:  # a private package in between: attach higher
            parent = parent.rsplit(".", 1)[0]
        children[parent].append(m)
    for m in modules:
        mod = index.modules[m]
        parts = [_title(m), f".. automodule:: {m}\n   :no-members:\n"]
        links, entries = [], []
        for name in index.names[m]:
            home = index.home(m, name)
            if home is None:
                entries.append(_directive(index, m, name))
                continue
            value = index.obj(m, name)
            if inspect.ismodule(value):
                links.append((f":py:mod:`{name} <{home}>`", _summary(value)))
                ALIASES[f"{m}.{name}"] = home
            else:
                target = f"{home}.{value.__qualname__}"
                links.append((f":py:obj:`{name} <{target}>`", _summary(value)))
                ALIASES[f"{m}.{name}"] = target
        if links:
            parts.append(_title("Re-exported names", "-"))
            parts.append(f"Described in the modules where they are defined; "
                         f"``from {m} import …`` works for each of them.\n")
            parts.append(".. list-table::\n   :widths: 30 70\n")
            for ref, summary in links:
                parts.append(f"   * - {ref}\n     - {_rst_escape(summary)}")
            parts.append("")
        if entries:
            parts.append(_title("Public names" if links else "Contents", "-"))
            parts.extend(entries)
        if children[m]:
            parts.append(_title("Modules", "-"))
            parts.append(".. toctree::\n   :maxdepth: 1\n\n" + "\n".join(
                f"   {c}" for c in children[m]) + "\n")
        if mod.__doc__ is None:
            LOG.warning("dmgrasp_docs: module %s has no docstring", m)
        _write(out / f"{m}.rst", "\n".join(parts))
    rows = "\n".join(f"   * - :py:mod:`{m}`\n     - {_rst_escape(_summary(index.modules[m]))}"
                     for m in modules)
    _write(out / "index.rst",
        _title("API reference")
        + "\nGenerated at build time from the package itself: every public module of\n"
        "``planner`` (found by walking the package) with its public names — its\n"
        "``__all__`` where it has one, otherwise the classes and functions it defines.\n"
        "A name that a package re-exports links to the module where it is described.\n\n"
        ".. toctree::\n   :maxdepth: 1\n\n   planner\n\n"
        ".. list-table:: Every module\n   :widths: 35 65\n   :header-rows: 1\n\n"
        "   * - module\n     - what it holds\n" + rows + "\n")
    return modules


# ------------------------------------------------------------------ CLI reference
PARSER_MODULES = ("planner.cli", "planner.cli.main", "planner.cli.parser")


def find_build_parser():
    """The CLI's parser builder: ``build_parser`` of planner.cli or of a submodule."""
    tried = []
    for name in PARSER_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and name.startswith(exc.name):
                tried.append(name)
                continue
            raise
        fn = getattr(mod, "build_parser", None)
        if callable(fn):
            return fn, name
        tried.append(name)
    raise ExtensionError(f"dmgrasp_docs: no build_parser() in {', '.join(tried)}: the CLI "
                         "reference is built from the CLI's parser")


def _metavar(action: Action) -> str:
    if action.nargs == 0:
        return ""
    if action.metavar is not None:
        mv = action.metavar
    elif action.choices is not None:
        mv = "{" + ",".join(map(str, action.choices)) + "}"
    else:
        mv = action.dest.upper() if action.option_strings else action.dest
    if isinstance(mv, tuple):
        return " ".join(mv)
    n = action.nargs
    if n is None:
        return mv
    if n == "?":
        return f"[{mv}]"
    if n == "*":
        return f"[{mv} ...]"
    if n == "+":
        return f"{mv} [{mv} ...]"
    if isinstance(n, int):
        return " ".join([mv] * n)
    return mv


def _help(action: Action, prog: str) -> str:
    text = action.help or ""
    params = dict(vars(action), prog=prog)
    if params.get("choices") is not None:
        params["choices"] = ", ".join(map(str, params["choices"]))
    try:
        text = text % params
    except (KeyError, TypeError, ValueError):
        pass
    extra = []
    if action.choices is not None and action.metavar is not None:
        extra.append("choices: " + ", ".join(f"``{c}``" for c in action.choices))
    default = action.default
    if (action.option_strings and action.nargs != 0 and default not in (None, SUPPRESS)
            and "%(default)" not in (action.help or "")):
        shown = " ".join(map(str, default)) if isinstance(default, list | tuple) else default
        extra.append(f"default: ``{shown}``")
    text = _rst_escape(text.strip())
    if text and extra and not text.endswith((".", ";", ")")):
        text += "."
    return " ".join(filter(None, [text] + [e[0].upper() + e[1:] + "." for e in extra]))


def _subparsers(parser: ArgumentParser):
    for action in parser._actions:  # argparse keeps its actions here (no public API)
        if action.__class__.__name__ == "_SubParsersAction":
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield name, sub, helps.get(name)


def _command(parser: ArgumentParser, prog: str, summary: str | None, depth: int) -> str:
    chars = "=-~^"
    parts = [_title(prog, chars[min(depth, 3)])]
    if summary:
        parts.append(_rst_escape(summary[0].upper() + summary[1:]) + ".\n")
    usage = parser.format_usage().replace("usage: ", "", 1).strip()
    parts.append(".. code-block:: text\n\n" + textwrap.indent(usage, "   ") + "\n")
    if parser.description and depth > 0:
        parts.append(_rst_escape(parser.description) + "\n")
    parts.append(f".. program:: {prog}\n")
    subs = list(_subparsers(parser))
    for action in parser._actions:
        if action.help == SUPPRESS or action.__class__.__name__ == "_SubParsersAction":
            continue
        mv = _metavar(action)
        if action.option_strings:
            sig = ", ".join(f"{s} {mv}".strip() for s in action.option_strings)
        else:
            sig = mv
        parts.append(f".. option:: {sig}\n\n   {_help(action, prog)}\n")
    for name, sub, text in subs:
        parts.append(_command(sub, f"{prog} {name}", text, depth + 1))
    return "\n".join(parts)


def cli_page(path: Path) -> str:
    build_parser, where = find_build_parser()
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps usage lines to the terminal width
    try:
        parser = build_parser()
        commands = list(_subparsers(parser))
        table = "\n".join(f"   * - :program:`dmgrasp {n}`\n     - {_rst_escape(h or '')}"
                          for n, _, h in commands)
        body = [_title("Command-line reference"),
                f"Generated at build time from the parser of the ``dmgrasp`` command "
                f"(``{where}.build_parser``): every command, its usage and every option "
                "with its help text, choices and default.\n",
                _rst_escape(parser.description or "") + "\n",
                ".. list-table::\n   :widths: 25 75\n\n" + table + "\n",
                _command(parser, "dmgrasp", None, 0).split("\n", 2)[2]]
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    _write(path, "\n".join(body))
    return where


# ------------------------------------------------------------------ examples
def _docstring(path: Path) -> str:
    import ast

    return ast.get_docstring(ast.parse(path.read_text())) or ""


def run_examples(out: Path, stamps: Stamps, inputs: str) -> list[Path]:
    """Run every example into out/<stem>/ (stdout in out/<stem>.txt)."""
    scripts = sorted((ROOT / "examples").glob("[0-9][0-9]_*.py"))
    if not scripts:
        raise ExtensionError("dmgrasp_docs: no examples/NN_*.py found")
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT) + os.pathsep
               + os.environ.get("PYTHONPATH", ""))
    for script in scripts:
        folder, log = out / script.stem, out / f"{script.stem}.txt"
        digest = hashlib.sha256((inputs + _digest(script)).encode()).hexdigest()
        if stamps.fresh(f"example:{script.stem}", digest, log, folder):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        LOG.info("dmgrasp_docs: running %s", script.relative_to(ROOT))
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(script), str(folder)], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=EXAMPLE_TIMEOUT)
        if proc.returncode != 0:
            raise ExtensionError(f"dmgrasp_docs: {script.name} failed "
                                 f"(exit {proc.returncode}):\n{proc.stderr[-3000:]}")
        log.write_text(proc.stdout)
        LOG.info("dmgrasp_docs: %s took %.1f s", script.name, time.perf_counter() - t0)
        stamps.set(f"example:{script.stem}", digest)
    return scripts


def examples_page(path: Path, scripts: list[Path], out: Path) -> None:
    parts = [_title("Examples"),
             "Short scripts, one idea each, in ``examples/`` of the repository.  Each "
             "takes an output folder (default: a new temporary folder), prints a few "
             "labelled numbers and writes its files there; the test suite runs every one "
             "and checks what it prints and writes against independent computations "
             "(``tests/examples/test_examples.py``).  The output below is the build's "
             "own run.\n",
             "Run one with ``python examples/01_basis_vs_full.py [OUT]``.\n"]
    for script in scripts:
        doc = _docstring(script)
        head, _, body = doc.partition("\n\n")
        parts.append(_title(f"{script.stem}: {_escape(head.strip().rstrip('.'))}", "-"))
        if body.strip():
            parts.append("\n".join(plain_text(body.strip().splitlines())) + "\n")
        rel = os.path.relpath(script, path.parent)
        parts.append(f".. literalinclude:: {rel}\n   :language: python\n   :lines: "
                     f"{_code_start(script)}-\n")
        log = (out / f"{script.stem}.txt").read_text()
        parts.append(".. rubric:: Output\n\n.. code-block:: text\n\n"
                     + textwrap.indent(log.rstrip() or "(nothing printed)", "   ") + "\n")
        for png in sorted((out / script.stem).glob("*.png")):
            parts.append(f".. image:: examples/{script.stem}/{png.name}\n   :width: 90%\n")
        others = sorted(p.name for p in (out / script.stem).iterdir() if p.suffix != ".png")
        if others:
            parts.append("Also written: " + ", ".join(f"``{n}``" for n in others) + ".\n")
    _write(path, "\n".join(parts))


def _code_start(script: Path) -> int:
    """First line after the module docstring (the page shows the docstring as text)."""
    import ast

    text = script.read_text()
    first = ast.parse(text).body[0]
    start = 1
    if isinstance(first, ast.Expr) and isinstance(getattr(first, "value", None), ast.Constant):
        start = first.end_lineno + 1
    lines = text.splitlines()
    while start <= len(lines) and not lines[start - 1].strip():
        start += 1
    return start


# ------------------------------------------------------------------ notebooks
def run_notebooks(out: Path, stamps: Stamps, inputs: str) -> list[Path]:
    import nbformat
    from nbclient import NotebookClient

    books = sorted((ROOT / "notebooks").glob("*.ipynb"))
    out.mkdir(parents=True, exist_ok=True)
    work = out / "work"
    work.mkdir(exist_ok=True)
    for book in books:
        target = out / book.name
        digest = hashlib.sha256((inputs + _digest(book)).encode()).hexdigest()
        if stamps.fresh(f"notebook:{book.stem}", digest, target):
            continue
        LOG.info("dmgrasp_docs: executing %s", book.relative_to(ROOT))
        t0 = time.perf_counter()
        nb = nbformat.read(book, as_version=4)
        env_backend = os.environ.get("MPLBACKEND")
        os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
        try:
            NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                           resources={"metadata": {"path": str(work)}}).execute()
        except Exception as exc:
            raise ExtensionError(f"dmgrasp_docs: {book.name} failed: {exc}") from exc
        finally:
            if env_backend is None:
                os.environ.pop("MPLBACKEND", None)
            else:
                os.environ["MPLBACKEND"] = env_backend
        nbformat.write(nb, target)
        LOG.info("dmgrasp_docs: %s took %.1f s", book.name, time.perf_counter() - t0)
        stamps.set(f"notebook:{book.stem}", digest)
    for stale in set(out.glob("*.ipynb")) - {out / b.name for b in books}:
        stale.unlink()
    return books


def _resolve_alias(app, env, node, contnode):
    """A reference to a re-exported name (``planner.GraspAnalysis``) resolves to the entry
    where the object is described (``planner.analysis.GraspAnalysis``)."""
    if node.get("refdomain") != "py":
        return None
    target = ALIASES.get(node.get("reftarget", ""))
    if target is None:
        return None
    domain = env.get_domain("py")
    return domain.resolve_xref(env, node.get("refdoc"), app.builder, node.get("reftype"),
                               target, node, contnode)


# ------------------------------------------------------------------ docstrings
_LITERAL = re.compile(r"(``.*?``)")
_BORDER = re.compile(r"=+( +=+)+")
_REFERENCE_END = re.compile(r"(?<=\w)_(?=[^\w\s`]|$)")


def _escape(text: str) -> str:
    """Plain-text math outside inline literals: ``|x|`` is an absolute value (not a
    substitution) and ``f_•`` a subscript (not a reference)."""
    parts = _LITERAL.split(text)
    for i in range(0, len(parts), 2):
        parts[i] = _REFERENCE_END.sub(r"\\_", re.sub(r"(?<!\\)\|", r"\\|", parts[i]))
    return "".join(parts)


def _kind(stripped: str) -> str:
    if stripped.startswith((".. ", ":", ">>>")) or re.match(r"([-*+•]|\d+[.)]|#\.)\s", stripped):
        return "markup"
    return "text"


_SPLIT_ROLE = re.compile(r":[\w:]+:`[~.]?[\w.]*\.$")


def _join_split_roles(lines: list[str]) -> list[str]:
    """A role whose dotted target is wrapped after a dot (``:mod:`planner.dynamics.`` and
    ``reach`` on the next line) is one target again: the next line joins it."""
    out = list(lines)
    k = 0
    while k < len(out) - 1:
        if _SPLIT_ROLE.search(out[k].rstrip()) and out[k + 1].strip():
            out[k] = out[k].rstrip() + out.pop(k + 1).strip()
        else:
            k += 1
    return out


def plain_text(lines: list[str]) -> list[str]:
    """dmgrasp's docstrings are plain text with Sphinx roles; read them as written:

    * a hanging indent continues its line (``name: text`` and the next lines indented
      below it are one paragraph, not a block quote);
    * ``|x|`` and ``‖x‖`` are norms, ``f_•`` a subscript (escaped, see :func:`_escape`).

    Literal blocks (after ``::``), simple tables, directives, field and bullet lists keep
    their layout.
    """
    lines = _join_split_roles(lines)
    out: list[str] = []
    literal: int | None = None  # indentation of the paragraph that opened a literal block
    para: int | None = None  # indentation of the current text paragraph
    table = False  # inside a simple table (between its ``=== ===`` borders)
    for k, line in enumerate(lines):
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if _BORDER.fullmatch(stripped):
            closing = table and (k + 1 == len(lines) or not lines[k + 1].strip())
            table = not closing
            out.append(line)
            para = None
            continue
        if table:
            out.append(line)  # columns are positions: no escapes, no joined lines
            continue
        if literal is not None:
            if not stripped or indent > literal:
                out.append(line)
                continue
            literal = None
        if not stripped:
            out.append(line)
            para = None
            continue
        if para is not None and indent > para:
            line, indent = " " * para + stripped, para  # hanging indent: one paragraph
        kind = _kind(stripped)
        out.append(line if kind == "markup" and stripped.startswith(".. ") else _escape(line))
        if stripped.endswith("::"):
            literal, para = indent, None
        elif kind == "text":
            para = indent if para is None else para
        else:
            para = None
    return out


_FIELD_SECTIONS = {"parameters", "other parameters", "attributes", "keyword arguments",
                   "params", "args", "arguments"}
_NAME = re.compile(r"[A-Za-z_][\w.]*(\s*\([^()]*\))?(\s*\[[^\]]*\])?")


def _top_level_split(text: str) -> list[str]:
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += ch in "([" and 1 or ch in ")]" and -1 or 0
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    return parts + [cur]


def _entry(line: str) -> tuple[str, str] | None:
    """``names: text`` of a field section (``a, b (n,) [m]: text``), or None."""
    names, sep, text = line.partition(": ")
    if not sep or " : " in line or not names.strip():
        return None
    if all(_NAME.fullmatch(part.strip()) for part in _top_level_split(names)):
        return names.strip(), text
    return None


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _is_header(lines: list[str], i: int) -> bool:
    nxt = lines[i + 1].strip() if i + 1 < len(lines) else ""
    return bool(lines[i].strip()) and len(nxt) >= 3 and set(nxt) == {"-"}


def _section(lines: list[str], i: int, base: int):
    """The entries of a field section from line i: [names, type or None, text lines]."""
    entries: list[list] = []
    while i < len(lines):
        line, stripped = lines[i], lines[i].strip()
        if not stripped:
            j = next((k for k in range(i + 1, len(lines)) if lines[k].strip()), None)
            if j is None or _indent(lines[j]) < base or _is_header(lines, j) or (
                    _indent(lines[j]) == base and _entry(lines[j].strip()) is None):
                break  # the section ends (a paragraph after it, or the next section)
            if entries:
                entries[-1][2].append("")
            i += 1
            continue
        if _indent(line) < base or _is_header(lines, i):
            break
        entry = _entry(stripped) if _indent(line) == base else None
        deeper = i + 1 < len(lines) and _indent(lines[i + 1]) > base and lines[i + 1].strip()
        if entry is not None:
            entries.append([entry[0], None, [entry[1]]])
        elif _indent(line) == base and (" : " in stripped or not entries) and (
                deeper or " : " in stripped):  # numpy's own "name : type" / "name" line
            names, _, kind = stripped.partition(" : ")
            entries.append([names.strip(), kind.strip() or None, []])
        elif entries:
            entries[-1][2].append(stripped)  # the entry's text goes on
        else:
            break
        i += 1
    return entries, i


_PLAIN = re.compile(r"[A-Za-z_]\w*")


def numpy_sections(lines: list[str]) -> list[str]:
    """The docstrings' field sections ("Parameters", "Attributes" under a dashed line) are
    written ``name: text`` with hanging indents, often several names in one entry with
    shapes and units (``vertices (V, p), halfspaces_A (F, p): …``).  Sections whose entries
    each name one identifier become numpy style (napoleon's fields); the others a rubric
    and a list that shows the names as written (napoleon's fields would read
    ``status, method`` as a type and a name)."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if not (_is_header(lines, i) and line.strip().lower() in _FIELD_SECTIONS):
            out.append(line)
            i += 1
            continue
        base, title = _indent(line), line.strip()
        entries, i = _section(lines, i + 2, base)
        pad = " " * base
        if entries and all(_PLAIN.fullmatch(e[0]) for e in entries):
            out += [pad + title, pad + "-" * len(title)]
            for names, kind, text in entries:
                out.append(pad + names + (f" : {kind}" if kind else ""))
                out += [pad + "    " + t if t else "" for t in text]
            out += ["", ""]  # two blank lines end napoleon's section
        else:
            out += [pad + f".. rubric:: {title}", ""]
            for names, kind, text in entries:
                head = f"**{names}**" + (f" ({kind})" if kind else "")
                first = next((t for t in text if t), "")
                out.append(pad + f"- {head} — {first}" if first else pad + f"- {head}")
                rest = text[text.index(first) + 1:] if first else []
                out += [pad + "  " + t if t else "" for t in rest]
            out.append("")
    return out


_STASH: dict[int, list[str]] = {}  # attribute docstrings kept away from napoleon


def _process_numpy(app, what, name, obj, options, lines) -> None:
    if what in ("attribute", "property", "data"):
        # napoleon reads an attribute's first line as "type: text"; these docstrings are
        # sentences ("Contact model codes (n,) (...): the same in every configuration")
        _STASH[id(lines)] = list(lines)
        return
    lines[:] = numpy_sections(lines)


def _process_docstring(app, what, name, obj, options, lines) -> None:
    kept = _STASH.pop(id(lines), None)
    if kept is not None:
        lines[:] = kept
    if what in ("data", "attribute") and lines:
        inherited = inspect.getdoc(type(obj)) or ""
        if type(obj).__module__.startswith("numpy") or \
                "\n".join(lines).strip() == inherited.strip():
            lines[:] = []  # a constant shows its type's docstring (dict, tuple): none
            return
    lines[:] = plain_text(lines)


# ------------------------------------------------------------------ the build step
def generate(app) -> None:
    src = Path(app.srcdir)
    gen = src / "_generated"
    gen.mkdir(exist_ok=True)
    stamps = Stamps(gen / "stamps.json")
    inputs = _digest(ROOT / PACKAGE, ROOT / "models")
    t0 = time.perf_counter()
    modules = api_pages(gen / "api")
    where = cli_page(gen / "cli.rst")
    scripts = run_examples(gen / "examples", stamps, inputs)
    examples_page(gen / "examples.rst", scripts, gen / "examples")
    books = run_notebooks(gen / "notebooks", stamps, inputs)
    extra = gen / "extra"
    shutil.rmtree(extra, ignore_errors=True)
    extra.mkdir()
    for page in (gen / "examples").glob("*/*.html"):
        shutil.copy2(page, extra / page.name)
    LOG.info("dmgrasp_docs: %d API pages, CLI from %s, %d examples, %d notebooks (%.1f s)",
             len(modules), where, len(scripts), len(books), time.perf_counter() - t0)


def setup(app):
    app.connect("builder-inited", generate)
    app.connect("autodoc-process-docstring", _process_numpy, priority=400)  # before napoleon
    app.connect("autodoc-process-docstring", _process_docstring, priority=600)  # after it
    app.connect("missing-reference", _resolve_alias)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
