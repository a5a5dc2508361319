"""The package's imports flow one way: the import contracts of pyproject.toml ([tool.importlinter],
docs/architecture.md) hold. import-linter sees every import, a function's too, so an import hidden
inside a function to dodge a cycle breaks the contract like any other."""

import pkgutil
import subprocess
import sys
import tomllib
from pathlib import Path

import fin_designer

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_hold():
    # from the repository root: its pyproject.toml, and this checkout's package first on the path
    run = "import sys; from importlinter.cli import lint_imports; sys.exit(lint_imports(no_cache=True, no_logo=True))"
    out = subprocess.run([sys.executable, "-c", run], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert " kept, 0 broken" in out.stdout, out.stdout


def test_every_top_level_module_has_a_layer():
    """A new module cannot escape the contract by being left out of its layers."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    top = next(c for c in config["contracts"] if c["name"].startswith("Top-level layers"))
    named = {m.strip() for layer in top["layers"] for m in layer.split("|")}
    modules = {f"fin_designer.{m.name}" for m in pkgutil.iter_modules(fin_designer.__path__)}
    assert modules - named == set(), "add these modules to a layer in pyproject.toml [tool.importlinter]"
