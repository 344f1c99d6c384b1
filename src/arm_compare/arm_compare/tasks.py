"""Task numbers of the collection protocol (thesis section 5.2.4) and the optimizer problems
that predict them (section 4.2.4: the vertical reach without and with a 5 kg load are tasks
1 and 7, section 5.8)."""
from __future__ import annotations

from arm_mocap.protocol import TASKS

TASK_NAMES = {number: task.name for number, task in TASKS.items()}    # the one task table
TASK_BY_NAME = {v: k for k, v in TASK_NAMES.items()}

# optimizer problem name -> arm_model model
PROBLEM_MODELS = {"bio_reach": "bio_arm", "bio_lift": "bio_arm"}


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
