"""Task files (TOML, JSON), dictionaries, and exports (PRISM, DOT)."""

from jostle.io.convert import FORMAT, task_from_dict, task_to_dict
from jostle.io.files import load_strategy, load_task, save_task

__all__ = ["FORMAT", "load_strategy", "load_task", "save_task", "task_from_dict", "task_to_dict"]
