"""MkDocs hook: the committed reports' figures as files of the site.

A generated results page shows ``results/<profile>/report/<name>.png`` as
``<profile>/<name>.png`` beside itself (``docs/results/<profile>/<name>.png`` on the site), so
the figures are served from the committed report instead of being copied into ``docs/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files


def on_files(files: Files, config: Any) -> Files:
    """Add every committed report's PNG figures to the site's files."""
    root = Path(config.config_file_path).parent
    for png in sorted(root.glob("results/*/report/*.png")):
        profile = png.parent.parent.name
        files.append(File.generated(config, f"results/{profile}/{png.name}", abs_src_path=str(png)))
    return files
