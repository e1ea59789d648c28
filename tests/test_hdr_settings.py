"""PostSettings fields and scene.hdribl properties agree (names and defaults)."""
from __future__ import annotations

from dataclasses import fields

import pytest

from hdribl_addon import properties
from hdribl_addon.core.post_settings import PostSettings


@pytest.mark.parametrize("f", fields(PostSettings), ids=lambda f: f.name)
def test_every_post_setting_is_a_scene_property_with_the_same_default(f):
    ann = properties.HDRIBL_SceneSettings.__annotations__
    assert f.name in ann, f"scene.hdribl lacks {f.name}"
    prop = ann[f.name]
    if isinstance(prop, str):  # properties.py uses postponed annotations
        prop = eval(prop, vars(properties))
    default = prop.keywords.get("default")
    # the property's default as written in properties.py against the dataclass's: equal values;
    # approx's default rel 1e-6 is rounding room only
    assert default == pytest.approx(f.default) if isinstance(f.default, float) else default == f.default
