"""Named Cycles settings for the beauty (RGB) render. Pure data, no bpy.

The exact data passes never use these: they always render 1 sample with no denoising (see
``datagen/blender/renderer.py``). Costs and PSNR of each preset against a 256-spp reference are
measured by ``bench/render.py`` and listed in ``docs/rendering.md``.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class RenderPreset:
    samples: int  # maximum samples per pixel (adaptive sampling stops earlier)
    adaptive_threshold: float  # noise level at which a pixel stops sampling
    adaptive_min_samples: int  # 0 = Cycles' automatic minimum
    max_bounces: int
    diffuse_bounces: int
    glossy_bounces: int
    transmission_bounces: int
    transparent_max_bounces: int
    sample_clamp_indirect: float  # 0 = off; clamps fireflies from bright indirect paths
    caustics: bool
    denoise: bool  # OpenImageDenoise with albedo + normal guides
    denoising_prefilter: str  # "ACCURATE" (guides are denoised too) or "FAST"
    denoising_quality: str  # "HIGH", "BALANCED" or "FAST"


PRESETS: dict[str, RenderPreset] = {
    "draft": RenderPreset(
        samples=1, adaptive_threshold=0.1, adaptive_min_samples=0, max_bounces=3,
        diffuse_bounces=1, glossy_bounces=1, transmission_bounces=2, transparent_max_bounces=4,
        sample_clamp_indirect=3.0, caustics=False, denoise=True, denoising_prefilter="FAST",
        denoising_quality="FAST"),
    # Tuned with bench/render.py on a furnished room with 5 dressed people at 518x392 on 2
    # cores (the 2026-12-14 machine; a ~2x slower one takes 8.8 s): 2 spp + OIDN (fast
    # prefilter, balanced quality) is 4.5 s/view at 34.7 dB PSNR against 256 spp (3 spp:
    # 5.6-6.2 s, 35.3 dB); 8 spp with the accurate/high denoiser was 15.3 s for 37.3 dB, and
    # one diffuse bounce instead of two costs 6 dB.
    "default": RenderPreset(
        samples=2, adaptive_threshold=0.05, adaptive_min_samples=0, max_bounces=4,
        diffuse_bounces=2, glossy_bounces=2, transmission_bounces=4, transparent_max_bounces=8,
        sample_clamp_indirect=5.0, caustics=False, denoise=True,
        denoising_prefilter="FAST", denoising_quality="BALANCED"),
    "high": RenderPreset(
        samples=64, adaptive_threshold=0.01, adaptive_min_samples=0, max_bounces=8,
        diffuse_bounces=4, glossy_bounces=4, transmission_bounces=8, transparent_max_bounces=16,
        sample_clamp_indirect=10.0, caustics=False, denoise=True,
        denoising_prefilter="ACCURATE", denoising_quality="HIGH"),
}

DEVICES = ("auto", "cpu", "gpu")
RGB_FORMATS = ("png8", "exr")


def preset(name: str, **overrides) -> RenderPreset:
    """The named preset with some fields replaced (e.g. ``samples=256`` for a reference)."""
    if name not in PRESETS:
        raise KeyError(f"unknown render preset {name!r} (have {', '.join(PRESETS)})")
    return dataclasses.replace(PRESETS[name], **overrides)
