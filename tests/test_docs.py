"""Docs, docstrings and data-file comments reference only things that exist in the repository."""

from __future__ import annotations

import ast
import builtins
import functools
import importlib
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Repository paths as they are written in prose: a top-level directory, then a concrete file name.
PATH = re.compile(r"(?<![\w/.])((?:docs|benchmarks|scripts|tests|fin_designer|profiles|materials|studies/paper)"
                  r"/[\w./-]*\w\.(?:md|py|toml|csv|txt))\b")
SECTION = re.compile(r"model\.md section (\d+)")
PLACEHOLDER = re.compile(r"(?:^|/)(?:NAME|FILE|DIR)\b")  # materials/NAME.toml is a pattern, not a file
OUTSIDE = re.compile(r"/work/|\.\./shared|/home/|shared model document")


def _text_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        names = out.split()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("git is needed to list the repository's files")
    return [ROOT / n for n in names if n.endswith((".md", ".py", ".toml")) and (ROOT / n).is_file()]


def test_every_referenced_repository_file_exists():
    missing = set()
    for path in _text_files():
        for ref in PATH.findall(path.read_text(encoding="utf-8")):
            if not PLACEHOLDER.search(ref) and not (ROOT / ref).exists():
                missing.add(f"{path.relative_to(ROOT)}: {ref}")
    assert not missing, sorted(missing)


def test_model_md_section_references_name_existing_sections():
    model = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    sections = {int(n) for n in re.findall(r"^## (\d+)\.", model, flags=re.M)}
    bad = [f"{p.relative_to(ROOT)}: section {n}" for p in _text_files()
           for n in SECTION.findall(p.read_text(encoding="utf-8")) if int(n) not in sections]
    assert not bad, bad


def test_nothing_points_outside_the_repository():
    here = Path(__file__).resolve()
    bad = [str(p.relative_to(ROOT)) for p in _text_files()
           if p.resolve() != here and OUTSIDE.search(p.read_text(encoding="utf-8"))]
    assert not bad, bad


# --- names the docs cite (the grammar is in the header of docs/architecture.md) -----------------

PKG = ROOT / "fin_designer"
FENCE = re.compile(r"^```.*?^```", re.M | re.S)
CODE = re.compile(r"`([^`\n]+)`")
PY_PATH = re.compile(r"fin_designer/[\w/]+\.py")
#: a dotted name (``module.name``, ``Class.attr``), ``module:name``, or a bare name; a call's ``(...)`` may follow
CITED = re.compile(r"([A-Za-z_]\w*(?:[.:][A-Za-z_]\w*)*)(?:\(.*\))?")
FILE_SUFFIXES = (".csv", ".json", ".toml", ".md", ".py", ".png", ".html", ".txt", ".sqlite", ".lock", ".yaml")


def _module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package."""
    out = {}
    for f in PKG.rglob("*.py"):
        parts = f.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


MODULES = _module_files()


def _members(body) -> dict[str, object]:
    """Names a module or class body binds: functions, classes, assignments, fields, imports."""
    out: dict[str, object] = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        out[n.id] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            for a in node.names:
                out[(a.asname or a.name).split(".")[0]] = node
        elif isinstance(node, (ast.If, ast.Try, ast.With)):
            for block in (getattr(node, "body", []), getattr(node, "orelse", []), getattr(node, "finalbody", []),
                          *(h.body for h in getattr(node, "handlers", []))):
                out.update(_members(block))
    return out


@functools.lru_cache(maxsize=None)
def _top(module: str) -> dict[str, object]:
    return _members(ast.parse(MODULES[module].read_text(encoding="utf-8")).body)


def _class(module: str, name: str, depth: int = 0):
    """(module, ClassDef) of class ``name`` as bound in ``module`` (followed through imports)."""
    node = _top(module).get(name)
    if isinstance(node, ast.ClassDef):
        return module, node
    if isinstance(node, ast.ImportFrom) and depth < 5:
        base = node.module or ""
        if node.level:
            base = ".".join(module.split(".")[: len(module.split(".")) - node.level + (module in _packages())]
                            + ([base] if base else []))
        for a in node.names:
            if (a.asname or a.name) == name and base in MODULES:
                return _class(base, a.name, depth + 1)
    return None


@functools.lru_cache(maxsize=None)
def _packages() -> frozenset:
    return frozenset(m for m, f in MODULES.items() if f.name == "__init__.py")


def _has(module: str, chain: list[str]) -> bool:
    """Does ``module`` bind ``chain[0]`` and, for ``Class.attr``, its class ``attr`` (itself or through a base)?"""
    if len(chain) == 1:  # a module's lazy ``__getattr__`` (optimize.run_study) is asked by importing it
        return chain[0] in _top(module) or ("__getattr__" in _top(module)
                                            and hasattr(importlib.import_module(module), chain[0]))
    found = _class(module, chain[0])
    while found is not None:
        mod, cls = found
        if chain[1] in _members(cls.body):
            return True
        bases = [b.id for b in cls.bases if isinstance(b, ast.Name)]
        found = next((c for c in (_class(mod, b) for b in bases) if c is not None), None)
    return False


def _has_bare(module: str, name: str) -> bool:
    """A bare name of an item: bound by ``module`` or a member of a class it defines."""
    top = _top(module)
    return name in top or any(_has(module, [c, name]) for c, node in top.items() if isinstance(node, ast.ClassDef))


def _where(name: str) -> list[str]:
    """The modules that have ``name`` (for the failure message)."""
    return sorted(m for m in MODULES if _has_bare(m, name))


def _modules_named(dotted: str) -> list[str]:
    """The modules ``dotted`` names: ``fin_designer.x.y`` exactly, else every module ending in ``.x.y``."""
    if dotted in MODULES:
        return [dotted]
    return [m for m in MODULES if m.endswith("." + dotted)]


def _items(text: str):
    """The doc's items (a paragraph, or one list item of it), fenced code left out."""
    for para in re.split(r"\n\s*\n", FENCE.sub("", text)):
        yield from (item for item in re.split(r"\n(?=\s*[-*] )", para) if item.strip())


def _problems(doc: Path, full_names_only: bool = False) -> list[str]:
    """Every name ``doc`` cites that does not exist where the citation says, with the reason
    (``full_names_only``: only names written with their full module, ``fin_designer.x.name``)."""
    bad = []
    for item in _items(doc.read_text(encoding="utf-8")):
        cited = [m for m in (".".join(p.removesuffix(".py").removesuffix("/__init__").split("/"))
                             for p in PY_PATH.findall(item)) if m in MODULES]
        for code in CODE.findall(item):
            m = CITED.fullmatch(code.strip())
            if m is None or code.endswith(FILE_SUFFIXES):
                continue
            parts = m.group(1).replace(":", ".").split(".")
            if full_names_only and (parts[0] != "fin_designer" or len(parts) < 2):
                continue
            # the longest leading part that names a module: `solutions.resolve_solutions`, `cli._common.print_json`
            for k in range(len(parts), 0, -1):
                mods = _modules_named(".".join(parts[:k]))
                if mods:
                    chain = parts[k:]
                    if len(mods) > 1:  # a short name of several modules: the ones the item cites, if any
                        mods = [m_ for m_ in mods if m_ in cited] or mods
                    if chain and not any(_has(m_, chain) for m_ in mods):
                        bad.append(f"`{code}`: no {'.'.join(chain)} in {' or '.join(mods)}")
                    break
            else:
                name = parts[0]
                if not cited or hasattr(builtins, name) or not ("_" in name or name != name.lower()):
                    continue  # prose: an item that cites no module, a builtin, a plain word
                if len(parts) == 1 and not any(_has_bare(m_, name) for m_ in cited):
                    bad.append(f"`{code}`: not in {' or '.join(cited)} (the modules its item cites); "
                               f"it is in {' or '.join(_where(name)) or 'no module'}")
                elif len(parts) > 1 and name[0].isupper() and not any(_has(m_, parts[:2]) for m_ in cited):
                    bad.append(f"`{code}`: no {'.'.join(parts[:2])} in {' or '.join(cited)} (the modules its item cites)")
    return bad


#: The docs that follow the citation grammar of docs/architecture.md's header.
CITING_DOCS = ("architecture.md",)


@pytest.mark.parametrize("doc", CITING_DOCS)
def test_every_name_a_doc_cites_exists(doc):
    """docs/architecture.md names each concept's home: every name it cites exists where it says."""
    bad = _problems(ROOT / "docs" / doc)
    assert not bad, bad


@pytest.mark.parametrize("doc", ["README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))])
def test_every_fully_named_citation_exists(doc):
    """In every doc, a name written with its full module (`fin_designer.fileio.first_difference`) exists."""
    bad = _problems(ROOT / doc, full_names_only=True)
    assert not bad, bad


def test_a_stale_citation_is_named(tmp_path):
    doc = tmp_path / "x.md"
    doc.write_text("- `fin_designer/design.py`: `GENE_NAMES`, `NO_SUCH_GENES`, `FinDesign.length_m`, `FinDesign.nope`\n"
                   "- `solutions.resolve_solutions`, `solutions.no_such`, `fin_designer.nope`, `NOT_CHECKED` (no path)\n"
                   "\n```\n`solutions.in_a_code_block`\n```\n", encoding="utf-8")
    bad = _problems(doc)
    assert [b.split(":")[0] for b in bad] == ["`NO_SUCH_GENES`", "`FinDesign.nope`", "`solutions.no_such`",
                                               "`fin_designer.nope`"], bad
    assert [b.split(":")[0] for b in _problems(doc, full_names_only=True)] == ["`fin_designer.nope`"]
    doc.write_text("`fin_designer.optimize.run_study` (lazy), `fin_designer.optimize.no_such`\n", encoding="utf-8")
    assert [b.split(":")[0] for b in _problems(doc)] == ["`fin_designer.optimize.no_such`"]
