"""The project's own import-linter contract (tools/import_contracts.py)."""

import importlib.util
from pathlib import Path

# tools/ is not an installed package: lint-imports finds it from the repository root
_PATH = Path(__file__).resolve().parents[1] / "tools" / "import_contracts.py"
_SPEC = importlib.util.spec_from_file_location("import_contracts", _PATH)
_MODULE = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(_MODULE)
private_imports = _MODULE.private_imports


def test_every_name_of_a_multi_line_import_counts():
    source = "from a.b import (\n    public,\n    _hidden as h,\n    __version__,\n)\n"
    assert private_imports(source, "pkg.mod", is_package=False) == [(1, "a.b", "_hidden")]


def test_relative_imports_resolve_against_the_package():
    source = "from . import _sibling\nfrom ..up import _x\nfrom .m import y, _z\n"
    assert private_imports(source, "p.q.mod", is_package=False) == [
        (1, "p.q", "_sibling"),
        (2, "p.up", "_x"),
        (3, "p.q.m", "_z"),
    ]
    # in a package's __init__, "." is the package itself
    assert private_imports("from . import _c\n", "p.q", is_package=True) == [(1, "p.q", "_c")]
