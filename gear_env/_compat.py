"""Import hooks of the package: old module paths, and Gymnasium registration on demand.

Two small finders on ``sys.meta_path``:

- :class:`MovedModules` serves module paths renamed in release 0.2.0
  (``gear_env.model.seed``) from their new names, with a ``DeprecationWarning``. They
  go away in release 0.3.0; :data:`MOVED` is the table (CHANGELOG.md).
- :func:`when_imported` runs a function once a module has been imported: it registers
  the environments when Gymnasium is imported, so that ``import gear_env`` does not
  import Gymnasium (the physics stays free of it) and ``gym.make("SpurGear-v0")`` works
  whichever of the two was imported first.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from collections.abc import Callable
from types import ModuleType

__all__ = ["MOVED", "MovedModules", "when_imported"]

#: Module paths of release 0.1 renamed in 0.2.0, and where they live now (removed in 0.3.0).
MOVED = {
    "gear_env.model.seed": "gear_env.model.paper",
    "gear_env.study.sweeps": "gear_env.study.paper_runs",
    "gear_env.study.speed_sweep": "gear_env.study.frequency_response",
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(
            f"{spec.name} is deprecated and goes away in release 0.3.0: import "
            f"{self.target} instead",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(self.target)

    def exec_module(self, module: ModuleType) -> None:
        pass


class MovedModules(importlib.abc.MetaPathFinder):
    """Finds the old module paths of :data:`MOVED` and hands out the new modules."""

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(MOVED[fullname]))


class _AfterImport(importlib.abc.MetaPathFinder):
    def __init__(self, name: str, callback: Callable[[], None]):
        self.name, self.callback = name, callback

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != self.name:
            return None
        sys.meta_path.remove(self)  # the real finders locate the module
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        real_exec, callback = spec.loader.exec_module, self.callback

        def exec_module(module: ModuleType) -> None:
            real_exec(module)
            callback()

        spec.loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def when_imported(name: str, callback: Callable[[], None]) -> None:
    """Call ``callback`` now if module ``name`` is imported, else right after its import."""
    if name in sys.modules:
        callback()
    elif not any(isinstance(f, _AfterImport) and f.name == name for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterImport(name, callback))


def install() -> None:
    """Put :class:`MovedModules` on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, MovedModules) for f in sys.meta_path):
        sys.meta_path.append(MovedModules())
