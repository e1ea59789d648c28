"""Settings of the HDR post chain (exposure, bloom, vignette, tone mapping) as plain data.

Field names match the properties of ``scene.hdribl``: ``scene.py`` copies every field whose
name exists there.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PostSettings:
    exposure_mode: str = "AUTO"  # AUTO | MANUAL
    exposure: float = 0.0  # stops, MANUAL
    tonemap: str = "REINHARD_RGB"  # REINHARD_RGB | REINHARD_LUMINANCE | NONE
    use_bloom: bool = True
    use_vignette: bool = False
