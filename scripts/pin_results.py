"""Writes the digests of the pinned results (tests/pinned_cases.py) to
tests/data/pinned_results.json. Run it only when a change of results is intended, and say why in
the commit: the file is what "bit for bit the previous release" means to the test suite."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import pinned_cases  # noqa: E402

import dmpkit  # noqa: E402


def main() -> None:
    out = {name: pinned_cases.digest(compute()) for name, compute in pinned_cases.cases()}
    path = ROOT / "tests" / "data" / "pinned_results.json"
    doc = {"dmpkit": dmpkit.__version__, "cases": out}
    path.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{len(out)} cases written to {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
