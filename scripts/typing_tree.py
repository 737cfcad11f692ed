"""Mirror the installed package layout as a tree of links, for type checkers and editors.

``pyproject.toml`` maps folders onto sub-packages of ``afford`` (``geometry/`` is
``afford.geometry``, ``engine/`` is ``afford.engine``, ...). Python finds them through the
editable install's import hook, which static tools (mypy, pyright/Pylance) cannot run. This
script writes ``build/typing/afford/``: a link to every entry of ``afford/`` and one per mapped
folder, so ``mypy_path`` and pyright's ``extraPaths`` (both set in the repository) resolve
``afford.*`` to the files you edit. Folder links mean new modules appear without re-running it;
``scripts/setup.sh`` re-runs it on every call.

    python scripts/typing_tree.py          # from the repository root
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "build" / "typing"


def main() -> int:
    package_dir = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-dir"
    ]
    out = TREE / "afford"
    if TREE.exists():
        shutil.rmtree(TREE)
    out.mkdir(parents=True)
    top = ROOT / package_dir.get("afford", "afford")
    for entry in sorted(top.iterdir()):
        if entry.name != "__pycache__":
            (out / entry.name).symlink_to(os.path.relpath(entry, out))
    for name, folder in sorted(package_dir.items()):
        parts = name.split(".")
        if len(parts) != 2 or parts[0] != "afford":  # deeper ones lie inside a linked folder
            continue
        link = out / parts[1]
        if not link.exists():
            link.symlink_to(os.path.relpath(ROOT / folder, out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
