"""``samara tasks`` lists every task kind and every loss term, and a custom task file can
weigh any term it lists."""

from __future__ import annotations

from pathlib import Path

from cli_support import cli_json

from shared.tasks import TASKS, term_names
from shared.tasks.files import load_task_file


def test_tasks_lists_every_kind_and_every_term(tmp_path: Path) -> None:
    listed = cli_json("tasks")
    assert [t["kind"] for t in listed["tasks"]] == list(TASKS)
    spin = next(t for t in listed["tasks"] if t["kind"] == "spin")
    assert spin["loss"] == [{"term": "abs_final_omega_z", "coefficient": -1.0}]
    assert spin["steady_loss"] == [{"term": "tail_abs_omega_z", "coefficient": -1.0}]
    descent = next(t for t in listed["tasks"] if t["kind"] == "descent")
    assert descent["steady_loss"] == [{"term": "tail_descent_speed", "coefficient": 1.0}]
    names = [t["name"] for t in listed["terms"]]
    assert names == term_names() and "tail_abs_omega_z" in names
    assert all(t["unit"] and t["doc"] for t in listed["terms"])
    # every listed term is one a custom task file may weigh
    lines = "".join(f"  - {{term: {name}, coefficient: 1.0}}\n" for name in names)
    path = tmp_path / "custom.yaml"
    path.write_text(f"kind: custom\nbases: [a]\nloss_terms:\n{lines}")
    assert [t.term for t in load_task_file(path).loss_terms] == names
