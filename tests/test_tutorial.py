"""The tutorial, examples/tutorial.ipynb, runs from top to bottom (with nbclient, in a scratch
directory) and draws its pictures, so it cannot rot. About 20 s: in the quick tier."""

from __future__ import annotations

from pathlib import Path

import pytest
from support import ROOT, requires_core

pytestmark = requires_core


def test_the_tutorial_notebook_runs(tmp_path: Path) -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(ROOT / "examples" / "tutorial.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.output_type == "error"]
    assert not errors
    pictures = tmp_path / "tutorial-runs" / "pictures"
    for name in ("profiles.png", "profiles.pdf", "snapshot.png", "frame.png", "velocities.png",
                 "fields.png", "pressure.png"):
        assert (pictures / name).stat().st_size > 1000, name
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.get("outputs", []))
    assert "lid pressure P = " in text and "done=8, failed=0" in text
    assert "kurtosis_vx  = " in text and "sonine_a2    = " in text


def test_the_rendered_tutorial_shows_the_notebooks_pictures() -> None:
    markdown = (ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8")
    for name in ("profiles", "snapshot", "frame", "velocities", "fields", "pressure"):
        assert f"![{name}](tutorial/{name}.png)" in markdown
        assert (ROOT / "docs" / "tutorial" / f"{name}.png").stat().st_size > 1000
