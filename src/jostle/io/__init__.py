"""Task files (TOML, JSON), dictionaries, and exports (PRISM, DRN, DOT)."""

from jostle.io.convert import FORMAT, task_from_dict, task_to_dict
from jostle.io.export import to_dot, to_drn, to_prism, write_dot, write_drn, write_prism
from jostle.io.files import load_strategy, load_task, save_task

__all__ = [
    "FORMAT",
    "load_strategy",
    "load_task",
    "save_task",
    "task_from_dict",
    "task_to_dict",
    "to_dot",
    "to_drn",
    "to_prism",
    "write_dot",
    "write_drn",
    "write_prism",
]
