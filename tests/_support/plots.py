"""What a written plot must be: a PNG that decodes, of a plausible size, with something drawn on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def assert_drawn_png(path: str | Path, min_width_px: int = 300, min_height_px: int = 200) -> None:
    """``path`` is a PNG (signature), decodes (matplotlib's reader), is at least ``min_width_px`` by
    ``min_height_px`` and is not blank: its pixels vary and a visible share of them is not background."""
    import matplotlib.image

    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    img = np.asarray(matplotlib.image.imread(str(path)))
    height, width = img.shape[:2]
    assert width >= min_width_px and height >= min_height_px, f"{path}: {width}x{height} px"
    rgb = img[..., :3].reshape(-1, 3)
    background = np.median(rgb, axis=0)
    drawn = np.mean(np.any(np.abs(rgb - background) > 0.1, axis=1))
    assert drawn > 0.01, f"{path}: {100 * drawn:.2f} % of the pixels differ from the background"
