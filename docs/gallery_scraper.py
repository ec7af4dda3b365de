"""How the gallery gets the examples' figures: every example writes its PNG files into the
folder given by ``--out`` (as it does for a user); this scraper copies the files that appeared
there into the gallery's image slots after each code block."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

OUT_ROOT = Path(tempfile.mkdtemp(prefix="dmpkit_gallery_"))
_SEEN: set[Path] = set()


def _out_dir(src_file: str) -> Path:
    return OUT_ROOT / Path(src_file).stem


def reset_argv(gallery_conf: dict[str, Any], script_vars: dict[str, Any]) -> list[str]:
    """The example's command-line arguments: ``--out`` when it takes one."""
    script = script_vars["src_file"]
    if "--out" in Path(script).read_text(encoding="utf-8"):
        out = _out_dir(script)
        out.mkdir(parents=True, exist_ok=True)
        return ["--out", str(out)]
    return []


def figure_files(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """sphinx-gallery image scraper: the new PNG files of this example's ``--out`` folder."""
    from sphinx_gallery.scrapers import figure_rst

    out = _out_dir(block_vars["src_file"])
    new = sorted(p for p in out.glob("*.png") if p not in _SEEN) if out.is_dir() else []
    slots = block_vars["image_path_iterator"]
    written = []
    for png, slot in zip(new, slots):
        _SEEN.add(png)
        shutil.copyfile(png, slot)
        written.append(slot)
    return figure_rst(written, gallery_conf["src_dir"])
