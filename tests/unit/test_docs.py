"""The scene reference in docs/ is the one the code generates (it cannot drift)."""
from pathlib import Path

from sphmpi.scene import document_scene

ROOT = Path(__file__).resolve().parents[2]


def test_scene_reference_is_up_to_date():
    committed = (ROOT / "docs" / "scene.md").read_text()
    assert committed == document_scene() + "\n", (
        "docs/scene.md is stale: regenerate it with `sphmpi docs > docs/scene.md`")
