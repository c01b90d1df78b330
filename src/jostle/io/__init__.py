"""Task files (TOML, JSON), dictionaries, exports (PRISM, DRN, DOT), DRN and PRISM-explicit import."""

from jostle.io.convert import FORMAT, task_and_sets_from_dict, task_from_dict, task_to_dict
from jostle.io.explicit import ExplicitModel, load_model, read_drn, read_prism
from jostle.io.export import to_dot, to_drn, to_prism, write_dot, write_drn, write_prism
from jostle.io.files import load_strategy, load_task, load_task_with_sets, save_task

__all__ = [
    "FORMAT",
    "ExplicitModel",
    "load_model",
    "load_strategy",
    "load_task",
    "load_task_with_sets",
    "read_drn",
    "read_prism",
    "save_task",
    "task_and_sets_from_dict",
    "task_from_dict",
    "task_to_dict",
    "to_dot",
    "to_drn",
    "to_prism",
    "write_dot",
    "write_drn",
    "write_prism",
]
