"""Every bench case module, imported in the run's order: importing this registers their cases
(``bench.lib.CASES``, run in this order) and the report sections beside them
(``bench.lib.SECTIONS``, written in their own order). Add a module here.
"""
from bench import passes  # noqa: F401  (GPU passes against their fp64 twins)
from bench import exposure  # noqa: F401  (exposure adaptation at three frame rates)
from bench import eevee  # noqa: F401  (opt-in: the full frame against EEVEE)
from bench import viewport  # noqa: F401  (the viewport path, the material preview)
from bench import probe  # noqa: F401  (cube storage formats, irradiance, caching)
from bench import knobs  # noqa: F401  (the quality knobs: cube size, irradiance method, bloom taps/levels)
from bench import aa  # noqa: F401  (anti-aliasing: time vs error against a 4 x 4 reference)
from bench import effects  # noqa: F401  (light streaks, ... against the bloom chain)
from bench import glass_ggx  # noqa: F401  (GGX prefilter build / level count, glass models, the glossy fit)
from bench import farm  # noqa: F401  (EXR compression, the deterministic afterimage)
from bench import textures  # noqa: F401  (textured materials against untextured ones)
from bench import frame  # noqa: F401  (the final frame: time vs pixels, triangles; per-pass times)
from bench import glossy_frame  # noqa: F401  (the glossy probe lookups of the one-mesh frame, before vs after)
from bench import glass_frame  # noqa: F401  (two-interface glass in the full frame, before / after)
from bench import instances  # noqa: F401  (GPU instancing: instances against the same geometry realized)
from bench import ao_frame  # noqa: F401  (ambient occlusion against the frame without it)
from bench import light_probe  # noqa: F401  (sphere light probes: the frame and the capture against light probes off)
from bench import ssr_frame  # noqa: F401  (screen-space reflections and refraction against the frame without them)
from bench import material_variants  # noqa: F401  (opt-in: shader variants of a 200-material scene)
from bench import sheen_frame  # noqa: F401  (opt-in: the Principled sheen against the frame without it)
