"""Task numbers and names of the collection protocol (thesis section 5.2.4), from the one task
table (arm_mocap.protocol.TASKS). The task a prediction is of is stated by the optimizer's
result summary (arm_records.prediction), from its problem file."""
from __future__ import annotations

from arm_mocap.protocol import TASKS

TASK_NAMES = {number: task.name for number, task in TASKS.items()}    # the one task table
TASK_BY_NAME = {v: k for k, v in TASK_NAMES.items()}


def task_name(task):
    return TASK_NAMES.get(task) if task else None


def parse_task(value):
    """A task number from an int, "7", "task 7" or a task name; None if unknown/empty."""
    if value is None or value == "" or value is False:
        return None
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return int(value) if int(value) > 0 else None
    text = str(value).strip().lower()
    if text.startswith("task"):
        text = text[4:].strip(" _#-")
    if text.isdigit():
        return int(text) or None
    return TASK_BY_NAME.get(text.replace(" ", "_"))
