"""A contract type for import-linter: no module imports another module's private name.

``from a.b import _helper`` couples the importer to what ``a.b`` keeps to itself: a
private name (one leading underscore, not a dunder) may be used only inside its module.
Importing a private *module* from its own package (``gear_env._compat`` in
``gear_env/__init__.py``) is allowed; that is the ``private_modules`` contract's business.
"""

from __future__ import annotations

import re

import grimp
from importlinter.application import output
from importlinter.domain import fields
from importlinter.domain.contract import Contract, ContractCheck

_FROM_IMPORT = re.compile(r"^\s*from\s+[\w.]+\s+import\s+\(?(?P<names>[^)#]*)")


def _private_names(line: str) -> list[str]:
    m = _FROM_IMPORT.match(line)
    if m is None:
        return []
    names = [part.split(" as ")[0].strip() for part in m.group("names").split(",")]
    return [n for n in names if n.startswith("_") and not n.startswith("__")]


class PrivateNamesContract(Contract):
    """Importers in ``containers`` may not import private names of other modules."""

    type_name = "private_names"
    containers = fields.SetField(subfield=fields.ModuleExpressionField())

    def check(self, graph: grimp.ImportGraph, verbose: bool) -> ContractCheck:
        roots = {str(c.expression) for c in self.containers}  # type: ignore[attr-defined]
        modules = [m for m in graph.modules if m.split(".")[0] in roots]
        illegal = []
        for importer in sorted(modules):
            for imported in sorted(graph.find_modules_directly_imported_by(importer)):
                details = graph.get_import_details(importer=importer, imported=imported)
                for d in details:
                    for name in _private_names(d["line_contents"]):
                        if imported == f"{importer}.{name}" or imported.endswith(f".{name}"):
                            continue  # a private module of the package, not a name
                        illegal.append((importer, d["line_number"], imported, name))
        return ContractCheck(kept=not illegal, metadata={"illegal": illegal})

    def render_broken_contract(self, check: ContractCheck) -> None:
        for importer, line, imported, name in check.metadata["illegal"]:
            output.print_error(f"{importer}:{line} imports the private name {name} of {imported}")
