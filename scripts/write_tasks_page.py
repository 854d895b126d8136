"""Write docs/tasks.md, a section per registered task, from the registry (tests/test_tasks.py checks it is current).

    python scripts/write_tasks_page.py
"""

from pathlib import Path

from prosthetic_grasp.tasks import tasks_markdown

if __name__ == "__main__":
    page = Path(__file__).resolve().parents[1] / "docs" / "tasks.md"
    page.write_text(tasks_markdown())
    print(f"wrote {page}")
