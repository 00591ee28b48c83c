"""Render presets, recipe overrides and device choice."""

import pytest

from datagen.recipe import recipe_from_dict
from datagen.render_presets import PRESETS, preset


def test_presets_grow_in_cost_and_all_denoise_with_guides():
    d, m, h = PRESETS["draft"], PRESETS["default"], PRESETS["high"]
    assert d.samples < m.samples < h.samples
    assert d.adaptive_threshold > m.adaptive_threshold > h.adaptive_threshold
    assert d.max_bounces <= m.max_bounces <= h.max_bounces
    assert all(p.denoise for p in PRESETS.values())
    with pytest.raises(KeyError, match="unknown render preset 'ultra'"):
        preset("ultra")


def test_recipe_overrides_reach_the_renderer_settings():
    pytest.importorskip("bpy")
    from datagen.blender.renderer import render_settings

    r = recipe_from_dict({"render": {"preset": "draft", "samples": 32, "denoise": False,
                                     "device": "cpu", "rgb_format": "exr"}}).render
    s = render_settings(r, rgb=False)
    assert s.preset.samples == 32 and not s.preset.denoise
    assert s.preset.max_bounces == PRESETS["draft"].max_bounces
    assert (s.rgb, s.device, s.rgb_format) == (False, "cpu", "exr")
    default = render_settings(recipe_from_dict({}).render)
    assert default.preset == PRESETS["default"]


@pytest.mark.blender
def test_device_choice_cpu_auto_gpu_agree():
    from datagen.blender.renderer import DeviceError, select_device

    assert select_device("cpu") == ("CPU", "CPU")
    device, backend = select_device("auto")
    if device == "CPU":
        # No GPU on this machine: auto falls back, an explicit gpu request is an error.
        assert backend == "CPU"
        with pytest.raises(DeviceError, match="no OptiX/CUDA/HIP/oneAPI/Metal device"):
            select_device("gpu")
    else:
        assert backend in ("OPTIX", "CUDA", "HIP", "ONEAPI", "METAL")
        assert select_device("gpu") == (device, backend)
