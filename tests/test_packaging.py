"""The installed package holds every subpackage and every bundled model file (a fresh
clone installs with ``pip install .``, not in editable mode)."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _setuptools() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_subpackage_is_listed():
    listed = set(_setuptools()["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in (ROOT / "planner").rglob("__init__.py")}
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"


def _glob(path: str, pattern: str) -> bool:
    """setuptools' package-data glob: ``*`` does not cross a ``/``."""
    a, b = path.split("/"), pattern.split("/")
    return len(a) == len(b) and all(fnmatch.fnmatch(x, y) for x, y in zip(a, b, strict=True))


def test_every_model_file_is_package_data():
    patterns = _setuptools()["package-data"]["planner._models"]
    models = ROOT / "models"
    missing = [str(f.relative_to(models)) for f in models.rglob("*")
               if f.is_file() and f.suffix not in (".py", ".pyc")
               and "__pycache__" not in f.parts
               and not any(_glob(f.relative_to(models).as_posix(), p) for p in patterns)]
    assert not missing, f"add to package-data: {missing}"


def test_the_package_is_typed():
    """PEP 561: planner/py.typed marks the inline type hints as the package's own, and it
    is package data (installed with the package)."""
    assert (ROOT / "planner" / "py.typed").is_file()
    assert "py.typed" in _setuptools()["package-data"]["planner"]


def test_models_root_from_a_source_checkout():
    from planner.model.hand import models_root

    assert (models_root() / "paper-2f" / "hand.toml").is_file()


def test_public_names_whatever_was_imported_first():
    """The names imported on first use (capability sets, placement) are the same objects
    whatever was imported before: ``planner.place`` is the function (the subpackage is
    ``planner.placement``), ``from planner import *`` gives every public name, an
    assignment to ``planner.place`` is kept, and the layers are attributes of ``planner``
    (fresh interpreters: import order matters)."""
    import subprocess
    import sys

    checks = {
        "import planner.placement; import planner; print(callable(planner.place))": "True",
        "import planner; planner.Region; print(callable(planner.place))": "True",
        "from planner import Placement, place; print(callable(place))": "True",
        "import planner, planner.placement as p; print(planner.place is p.place)": "True",
        "from planner import *; print(callable(place), callable(capability_set))":
            "True True",
        "import planner; print(sorted(set(planner.__all__) - set(dir(planner))))": "[]",
        "import planner; print(planner.maps.global_index.global_index.__name__, "
        "planner.capability.capability_set.__name__)": "global_index capability_set",
        "import planner; planner.place = 5; import planner.placement; print(planner.place)":
            "5",
        "import planner; print(type(planner).__name__)": "module",
    }
    for code, expected in checks.items():
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True).stdout.strip()
        assert out == expected, code


def test_one_version_everywhere():
    """``dmgrasp --version``, ``planner.__version__`` and the installed metadata agree (the
    version has one source: pyproject reads planner.__version__)."""
    import shutil
    import subprocess
    import sys
    from importlib.metadata import version

    import planner

    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dynamic"] == [
        "version"]
    exe = Path(sys.executable).with_name("dmgrasp")
    exe = str(exe) if exe.exists() else shutil.which("dmgrasp")
    assert exe, "the dmgrasp command is not installed"
    out = subprocess.run([exe, "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"dmgrasp {planner.__version__}"
    assert version("dmgrasp") == planner.__version__
