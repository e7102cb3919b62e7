"""The README opens with the two commands, and .ci/run runs exactly the test command."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks(text: str) -> list[str]:
    blocks, inside, cur = [], False, []
    for line in text.splitlines():
        if line.startswith("```bash"):
            inside, cur = True, []
        elif line.startswith("```") and inside:
            blocks.append("\n".join(cur).strip())
            inside = False
        elif inside:
            cur.append(line)
    return blocks


def test_ci_runs_the_readme_test_command():
    """The README's test block is the default run and the slow run; .ci/run runs both
    lines exactly, in that order, after ruff, and then builds the manual with warnings as
    errors."""
    blocks = _bash_blocks((ROOT / "README.md").read_text())
    assert len(blocks) >= 2
    main_cmd, test_block = blocks[0], blocks[1]
    assert "dmgrasp" in main_cmd and "pip install" in main_cmd
    test_cmd, slow_cmd = test_block.splitlines()
    assert test_cmd == ('python3 -m venv .venv && .venv/bin/pip install -q ".[test]" && '
                        ".venv/bin/python -m pytest -q")
    assert slow_cmd == ".venv/bin/python -m pytest -q -m slow"
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_cmd in ci and slow_cmd in ci
    assert ci.index("set -euo pipefail") < ci.index(
        ".venv/bin/ruff check planner tests scripts") < ci.index(test_cmd) < ci.index(slow_cmd)
    docs = [i for i, line in enumerate(ci) if "-m sphinx -W" in line and "docs" in line]
    assert docs and docs[0] > ci.index(slow_cmd)


def test_the_default_run_leaves_out_only_the_slow_twins():
    """pytest's default options deselect the slow marker (the README's second line runs it)
    and run on every core."""
    import tomllib

    opts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "-m 'not slow'" in opts["addopts"] and "-n auto" in opts["addopts"]
    assert any(m.startswith("slow:") for m in opts["markers"])
