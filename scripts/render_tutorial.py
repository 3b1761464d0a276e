"""Execute examples/tutorial.ipynb and render it as docs/tutorial.md, with its pictures in
docs/tutorial/ (the PNGs the notebook saves into tutorial-runs/pictures/).

    .venv/bin/python scripts/render_tutorial.py

The notebook runs in a temporary directory; markdown cells are copied, code cells become
``python`` blocks, their text output ``text`` blocks, and each figure the reference to the PNG
the cell saved (a figure without one is left out).
"""

from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "tutorial.ipynb"
MARKDOWN = ROOT / "docs" / "tutorial.md"
PICTURES = ROOT / "docs" / "tutorial"

_SAVED = re.compile(r'(?:vp\.save\(fig, pictures / "([a-z_]+)"|pictures / "([a-z_]+)\.png")')


def main() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    with tempfile.TemporaryDirectory() as tmp:
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": tmp}}).execute()
        PICTURES.mkdir(parents=True, exist_ok=True)
        for png in sorted((Path(tmp) / "tutorial-runs" / "pictures").glob("*.png")):
            shutil.copyfile(png, PICTURES / png.name)
    parts: list[str] = []
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            # Links relative to examples/ become links relative to docs/.
            parts.append(cell.source.replace("](../docs/", "]("))
            continue
        parts.append(f"```python\n{cell.source}\n```")
        texts = []
        for out in cell.get("outputs", []):
            if out.output_type == "stream" and out.name == "stdout":
                texts.append(out.text.rstrip())
            elif out.output_type in ("execute_result", "display_data"):
                data = out.get("data", {})
                if "image/png" in data or "text/plain" in data and "Figure" in data[
                        "text/plain"] or "IPython.core.display.Image" in data.get(
                        "text/plain", ""):
                    continue
                if "text/plain" in data:
                    texts.append(data["text/plain"].rstrip())
        if texts:
            parts.append("```text\n" + "\n".join(texts) + "\n```")
        for match in _SAVED.finditer(cell.source):
            name = match.group(1) or match.group(2)
            parts.append(f"![{name}](tutorial/{name}.png)")
    header = ("<!-- Rendered from examples/tutorial.ipynb by scripts/render_tutorial.py; "
              "edit the notebook, not this file. -->\n\n")
    MARKDOWN.write_text(header + "\n\n".join(parts) + "\n", encoding="utf-8")
    print(f"wrote {MARKDOWN} and {len(list(PICTURES.glob('*.png')))} pictures in {PICTURES}")


if __name__ == "__main__":
    main()
