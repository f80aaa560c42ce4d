"""The task/config design as a Mermaid class diagram, drawn from the code.

    python -m tools.task_diagram        # prints the block docs/architecture.md holds

Each config class with the fields it declares itself (not its parents'), each task class
with its config, and the registered ids with the task they build. A test
(tests/test_architecture.py) checks that the diagram in the docs is the code's.
"""

from __future__ import annotations

import dataclasses
import inspect

from gear_env.envs.config import DesignConfig, TaskConfig, TorqueConfig
from gear_env.envs.core import SpurGearTask
from gear_env.envs.design import DesignTask
from gear_env.envs.registration import IDS, TASK_ENTRY_POINTS
from gear_env.envs.torque import TorqueTask

CONFIGS = (TaskConfig, TorqueConfig, DesignConfig)
TASKS = (SpurGearTask, TorqueTask, DesignTask)


def _own_fields(cls: type) -> list[str]:
    parents = {
        f.name
        for base in cls.__mro__[1:]
        if dataclasses.is_dataclass(base)
        for f in dataclasses.fields(base)
    }
    own = [f.name for f in dataclasses.fields(cls) if f.name not in parents]
    # a field the subclass redeclares (another default) is listed again
    own += [
        f.name
        for f in dataclasses.fields(cls)
        if f.name in parents and f.name in inspect.get_annotations(cls)
    ]
    return own


def mermaid() -> str:
    """The diagram as a fenced Mermaid block."""
    lines = ["```mermaid", "classDiagram"]
    for cls in CONFIGS:
        lines.append(f"    class {cls.__name__} {{")
        lines += [f"        {name}" for name in _own_fields(cls)]
        lines.append("    }")
    for cls in CONFIGS[1:]:
        lines.append(f"    {cls.__mro__[1].__name__} <|-- {cls.__name__}")
    for cls in TASKS[1:]:
        lines.append(f"    {cls.__mro__[1].__name__} <|-- {cls.__name__}")
        lines.append(f"    {cls.__name__} ..> {cls.config_type.__name__} : config")
    tasks = {mode: entry.rsplit(":", 1)[1] for mode, (entry, _) in TASK_ENTRY_POINTS.items()}
    for entry in IDS:
        node = entry.env_id.replace("-", "_")
        lines.append(f'    class {node}["{entry.env_id}"]')
        lines.append(f"    {node} --> {tasks[entry.action_mode]}")
    lines.append("```")
    return "\n".join(lines)


if __name__ == "__main__":
    print(mermaid())
