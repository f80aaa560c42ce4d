"""The layers of the package as a Mermaid diagram, drawn from the real imports (grimp).

    python -m tools.layer_diagram        # prints the block docs/architecture.md holds

Every import between two layers is an arrow from the importer to the imported; a test
(tests/test_architecture.py) checks that the diagram in the docs is the code's.
"""

from __future__ import annotations

import grimp

#: The nodes of the diagram: a module belongs to the first prefix it starts with.
LAYERS = (
    "agents",
    "baselines",
    "gear_env.cli",
    "gear_env.study",
    "gear_env.envs",
    "gear_env.dynamics",
    "gear_env.stiffness",
    "gear_env.model",
    "gear_env.support",
)


def _layer(module: str) -> str | None:
    for layer in LAYERS:
        if module == layer or module.startswith(layer + "."):
            return layer
    return None


def edges() -> list[tuple[str, str]]:
    """(importer layer, imported layer) for every import that crosses layers."""
    graph = grimp.build_graph("gear_env", "baselines", "agents", cache_dir=None)
    found = set()
    for importer in graph.modules:
        a = _layer(importer)
        for imported in graph.find_modules_directly_imported_by(importer):
            b = _layer(imported)
            if a and b and a != b:
                found.add((a, b))
    return sorted(found, key=lambda e: (LAYERS.index(e[0]), LAYERS.index(e[1])))


def mermaid() -> str:
    """The diagram as a fenced Mermaid block."""
    lines = ["```mermaid", "graph TD"]
    lines += [f"    {a.replace('.', '_')}[{a}]" for a in LAYERS]
    lines += [f"    {a.replace('.', '_')} --> {b.replace('.', '_')}" for a, b in edges()]
    lines.append("```")
    return "\n".join(lines)


if __name__ == "__main__":
    print(mermaid())
