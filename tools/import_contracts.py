"""A contract type for import-linter: no module imports another module's private name.

``from a.b import _helper`` couples the importer to what ``a.b`` keeps to itself: a
private name (one leading underscore, not a dunder) may be used only inside its module.
Importing a private *module* from its own package (``gear_env._compat`` in
``gear_env/__init__.py``) is allowed; that is the ``private_modules`` contract's business.

Each importer's source is parsed with :mod:`ast`, so every name of a statement counts,
a parenthesised import over several lines included (grimp reports only the statement's
first line), and a relative import is resolved against the importer's package.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import grimp
from importlinter.application import output
from importlinter.domain import fields
from importlinter.domain.contract import Contract, ContractCheck


def private_imports(source: str, module: str, is_package: bool) -> list[tuple[int, str, str]]:
    """The private names a module's source imports: (line, module imported from, name).

    Parameters
    ----------
    source : str
        The module's source text.
    module : str
        Its dotted name (to resolve relative imports).
    is_package : bool
        Whether it is a package's ``__init__`` (``from . import x`` is then the package).
    """
    package = module if is_package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package.split(".")
            base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
            source_module = ".".join([*base, *([node.module] if node.module else [])])
        else:
            source_module = node.module or ""
        for alias in node.names:
            name = alias.name
            if name.startswith("_") and not name.startswith("__"):
                found.append((node.lineno, source_module, name))
    return found


def _source(module: str) -> tuple[str, bool] | None:
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        return None
    path = Path(spec.origin)
    return path.read_text(encoding="utf-8"), path.name == "__init__.py"


class PrivateNamesContract(Contract):
    """Importers in ``containers`` may not import private names of other modules."""

    type_name = "private_names"
    containers = fields.SetField(subfield=fields.ModuleExpressionField())

    def check(self, graph: grimp.ImportGraph, verbose: bool) -> ContractCheck:
        roots = {str(c.expression) for c in self.containers}  # type: ignore[attr-defined]
        modules = sorted(m for m in graph.modules if m.split(".")[0] in roots)
        illegal = []
        for importer in modules:
            found = _source(importer)
            if found is None:
                continue
            for line, imported, name in private_imports(found[0], importer, found[1]):
                if f"{imported}.{name}" in graph.modules:
                    continue  # a private module of the package, not a name
                illegal.append((importer, line, imported, name))
        return ContractCheck(kept=not illegal, metadata={"illegal": illegal})

    def render_broken_contract(self, check: ContractCheck) -> None:
        for importer, line, imported, name in check.metadata["illegal"]:
            output.print_error(f"{importer}:{line} imports the private name {name} of {imported}")
