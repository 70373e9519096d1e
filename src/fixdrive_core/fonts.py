"""The font of every picture this package draws: the scene pictures (``render.py``) and the
robustness plot's Pillow fallback (``localise.py``)."""

from __future__ import annotations

from functools import lru_cache

from PIL import ImageFont

__all__ = ["font"]


@lru_cache(maxsize=16)
def font(size_px: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's default font at ``size_px`` pixels."""
    # Pillow >= 10.1 ships a scalable default font (needs FreeType, which wheels include)
    return ImageFont.load_default(size=size_px)
