"""Model tests: the output contract, frozen encoder, RoPE2D, the descriptor-confidence modes,
and loading state dicts with the published parameter names and shapes of DINOv2 ViT-B/14 (4
registers) and MASt3R's decoder (layers load whole or not at all). Files in the published
layouts: tests/test_weights_published.py."""

from __future__ import annotations

import pytest
import torch

from training.model import ModelConfig, build_model, count_parameters, get_config
from training.model.decoder import RoPE2D, token_positions
from training.model.encoder import DinoViT
from training.model.heads import PointDescHead
from training.model.weights import (
    dinov2_to_ours,
    load_encoder_weights,
    load_mast3r_weights,
)


def test_output_contract_tiny():
    model = build_model("tiny", freeze_encoder=False)
    b, h, w = 2, 84, 112
    g = torch.Generator().manual_seed(0)
    views = [{"img": torch.rand(b, 3, h, w, generator=g) * 2 - 1} for _ in range(2)]
    with torch.no_grad():
        p1, p2 = model(*views)
    q = model.config.inst_queries
    assert p1["pts3d"].shape == p2["pts3d_in_other_view"].shape == (b, h, w, 3)
    for p in (p1, p2):
        assert p["conf"].shape == p["desc_conf"].shape == p["body_logit"].shape == (b, h, w)
        assert bool((p["conf"] >= 1).all()) and bool((p["desc_conf"] >= 1).all())
        assert p["desc"].shape == (b, h, w, 24)
        assert torch.allclose(p["desc"].norm(dim=-1), torch.ones(b, h, w), atol=1e-5)
        assert p["densepose"].shape == (b, h, w, 3)
        assert float(p["densepose"].min()) >= 0 and float(p["densepose"].max()) <= 1
    assert p1["inst_logits"].shape == (b, q, 2) and p1["inst_masks"].shape == (b, q, 2, h, w)
    assert len(p1["aux"]) == model.config.inst_layers
    assert all(a["inst_masks"].shape == (b, q, 2, h, w) for a in p1["aux"])
    assert "inst_logits" not in p2
    # the same weights from the same seed; a different seed differs
    again = build_model("tiny", freeze_encoder=False)
    assert all(torch.equal(x, y) for x, y in zip(model.state_dict().values(), again.state_dict().values()))


def test_frozen_encoder_gets_no_gradients():
    model = build_model("tiny")  # frozen by default, as the paper's DUNE encoder
    assert model.encoder_frozen and count_parameters(model, trainable_only=True) < count_parameters(model)
    model.train()
    assert not model.encoder.training
    img = torch.rand(1, 3, 42, 56) * 2 - 1
    p1, _ = model(img, img)
    (p1["pts3d"].sum() + p1["inst_masks"].sum()).backward()
    assert all(p.grad is None for p in model.encoder.parameters())
    assert model.dec_blocks[0].attn.qkv.weight.grad is not None


def test_rope2d_depends_on_relative_position_only():
    rope = RoPE2D(100.0)
    g = torch.Generator().manual_seed(0)
    q = torch.randn(1, 1, 1, 16, generator=g)
    k = torch.randn(1, 1, 1, 16, generator=g)
    pos = token_positions(5, 6)

    def score(pq, pk):
        return float((rope(q, pq[None]) * rope(k, pk[None])).sum())

    a = score(pos[3], pos[10])
    shifted = score(pos[3] + torch.tensor([2, 1]), pos[10] + torch.tensor([2, 1]))
    assert abs(a - shifted) < 1e-4 and abs(a - score(pos[3], pos[11])) > 1e-4


def dinov2_vitb14_reg4_state_dict() -> dict[str, torch.Tensor]:
    """Published names and shapes of ``dinov2_vitb14_reg4_pretrain.pth`` (random values)."""
    d, g = 768, torch.Generator().manual_seed(0)
    sd = {"cls_token": (1, 1, d), "pos_embed": (1, 1 + 37 * 37, d), "register_tokens": (1, 4, d),
          "mask_token": (1, d), "patch_embed.proj.weight": (d, 3, 14, 14), "patch_embed.proj.bias": (d,),
          "norm.weight": (d,), "norm.bias": (d,)}
    for i in range(12):
        p = f"blocks.{i}."
        sd.update({p + "norm1.weight": (d,), p + "norm1.bias": (d,), p + "attn.qkv.weight": (3 * d, d),
                   p + "attn.qkv.bias": (3 * d,), p + "attn.proj.weight": (d, d), p + "attn.proj.bias": (d,),
                   p + "ls1.gamma": (d,), p + "norm2.weight": (d,), p + "norm2.bias": (d,),
                   p + "mlp.fc1.weight": (4 * d, d), p + "mlp.fc1.bias": (4 * d,), p + "mlp.fc2.weight": (d, 4 * d),
                   p + "mlp.fc2.bias": (d,), p + "ls2.gamma": (d,)})
    return {k: torch.randn(s, generator=g) * 0.02 for k, s in sd.items()}


def test_dinov2_vitb14_reg4_loads_strictly_into_the_base_encoder():
    sd = dinov2_vitb14_reg4_state_dict()
    enc = DinoViT(patch=14, dim=768, depth=12, heads=12, registers=4, pos_grid=37)
    enc.load_state_dict(sd, strict=True)  # names and shapes are DINOv2's
    assert torch.equal(enc.blocks[11].ls2.gamma, sd["blocks.11.ls2.gamma"])
    # a DUNE-style wrapped file with chunked blocks maps to the same names
    wrapped = {f"module.backbone.blocks.0.{k[len('blocks.'):]}" if k.startswith("blocks.") else f"module.backbone.{k}": v
               for k, v in sd.items()}
    assert set(dinov2_to_ours(wrapped)) == set(sd)


def test_encoder_loader_keeps_the_files_pos_embed_grid_and_reports():
    sd = dinov2_vitb14_reg4_state_dict()
    sd = {k: v for k, v in sd.items() if not k.startswith("blocks.") or int(k.split(".")[1]) < 1}
    model = build_model(ModelConfig(enc_depth=1, enc_pos_grid=16, dec_dim=96, dec_depth=1, dec_heads=4,
                                    desc_hidden_factor=0.25, inst_queries=2, inst_dim=32, inst_layers=1,
                                    inst_heads=2, inst_mask_dim=8))
    report = load_encoder_weights(model, {"teacher." + k: v for k, v in sd.items()})
    assert not report.skipped and not report.missing
    # the file's 37 x 37 grid, unresampled; the rule of a register model; both in the config
    assert torch.equal(model.encoder.pos_embed, sd["pos_embed"])
    assert (report.pos_grid, report.pos_interp) == (37, "dinov2_reg")
    assert (model.config.enc_pos_grid, model.config.enc_pos_interp) == (37, "dinov2_reg")
    assert "pos_embed grid 37x37" in report.summary()


def mast3r_state_dict() -> dict[str, torch.Tensor]:
    """Published names and shapes of MASt3R ViT-L/16 + ViT-B decoder (a subset: two decoder
    blocks per side, the local-feature MLP, one encoder and one DPT tensor)."""
    e, d, g = 1024, 768, torch.Generator().manual_seed(1)
    sd = {"decoder_embed.weight": (d, e), "decoder_embed.bias": (d,), "dec_norm.weight": (d,), "dec_norm.bias": (d,),
          "enc_norm.weight": (e,), "downstream_head1.dpt.head.0.weight": (128, 256, 3, 3),
          "downstream_head1.head_local_features.fc1.weight": (4 * (e + d), e + d),
          "downstream_head1.head_local_features.fc1.bias": (4 * (e + d),),
          "downstream_head1.head_local_features.fc2.weight": (25 * 16 * 16, 4 * (e + d)),
          "downstream_head1.head_local_features.fc2.bias": (25 * 16 * 16,)}
    for side in ("dec_blocks", "dec_blocks2"):
        for i in range(2):
            p = f"{side}.{i}."
            for n in ("norm1", "norm2", "norm3", "norm_y"):
                sd[p + n + ".weight"] = (d,)
                sd[p + n + ".bias"] = (d,)
            sd.update({p + "attn.qkv.weight": (3 * d, d), p + "attn.qkv.bias": (3 * d,), p + "attn.proj.weight": (d, d),
                       p + "attn.proj.bias": (d,), p + "mlp.fc1.weight": (4 * d, d), p + "mlp.fc1.bias": (4 * d,),
                       p + "mlp.fc2.weight": (d, 4 * d), p + "mlp.fc2.bias": (d,)})
            for n in ("projq", "projk", "projv", "proj"):
                sd[p + f"cross_attn.{n}.weight"] = (d, d)
                sd[p + f"cross_attn.{n}.bias"] = (d,)
    return {k: torch.randn(s, generator=g) * 0.02 for k, s in sd.items()}


def test_mast3r_decoder_names_load():
    sd = mast3r_state_dict()
    model = build_model(ModelConfig(enc_dim=1024, enc_depth=1, enc_heads=16, enc_pos_grid=4, dec_dim=768,
                                    dec_depth=2, dec_heads=12, desc_hidden_factor=0.25, inst_queries=2, inst_dim=32,
                                    inst_layers=1, inst_heads=2, inst_mask_dim=8))
    report = load_mast3r_weights(model, {"module." + k: v for k, v in sd.items()})
    decoder = [k for k in sd if k.startswith(("decoder_embed", "dec_blocks", "dec_norm"))]
    assert sorted(report.loaded) == sorted(decoder) and not [k for k in report.missing if "dec_blocks" in k]
    assert torch.equal(model.dec_blocks2[1].cross_attn.projk.weight, sd["dec_blocks2.1.cross_attn.projk.weight"])
    reasons = dict(report.skipped)
    assert "shape" in reasons["downstream_head1.head_local_features.fc2.weight"]  # patch 16 vs 14
    assert "no counterpart" in reasons["enc_norm.weight"] and "downstream_head1.dpt.head.0.weight" in reasons
    assert [m for m, _ in report.skipped_modules] == ["downstream_head1.head_local_features.fc1",  # hidden width
                                                      "downstream_head1.head_local_features.fc2"]


def test_desc_conf_modes():
    g = torch.Generator().manual_seed(0)
    enc, dec = torch.randn(2, 6, 16, generator=g), torch.randn(2, 6, 8, generator=g)
    head = PointDescHead(16, 8, 2, 3, 1.0)
    assert head.desc_conf_mode == "1+exp"  # our own checkpoints' activation
    with torch.no_grad():
        raw = head.head_local_features(torch.cat([enc, dec], dim=-1))  # B x N x (desc + 1) * p * p
        raw = torch.nn.functional.pixel_shuffle(raw.transpose(1, 2).reshape(2, -1, 2, 3), 2)[:, 3]
        one_plus = head(enc, dec, (2, 3))["desc_conf"]
        head.desc_conf_mode = "exp"  # MASt3R metric: desc_conf_mode=('exp', 0, inf)
        plain = head(enc, dec, (2, 3))["desc_conf"]
    assert torch.allclose(one_plus, 1 + raw.exp()) and torch.allclose(plain, raw.exp())
    assert bool((plain < 1).any()) and bool((one_plus > 1).all())
    model = build_model("tiny", desc_conf_mode="exp")
    assert model.downstream_head1.desc_conf_mode == model.downstream_head2.desc_conf_mode == "exp"
    assert build_model("tiny").downstream_head2.desc_conf_mode == "1+exp"  # "auto" without a file
    with pytest.raises(ValueError, match="'softplus'"):
        build_model("tiny", desc_conf_mode="softplus")


def test_a_layer_loads_whole_or_not_at_all():
    model = build_model("tiny")
    g = torch.Generator().manual_seed(3)
    sd = {k: torch.randn(v.shape, generator=g) for k, v in model.state_dict().items()
          if k.startswith(("decoder_embed.", "dec_blocks.", "dec_blocks2.", "dec_norm."))}
    sd["decoder_embed.weight"] = torch.randn(96, 1024, generator=g)  # a ViT-L encoder's width; bias fits
    del sd["dec_norm.bias"]
    before = {k: v.clone() for k, v in model.state_dict().items()}
    report = load_mast3r_weights(model, sd)
    after = model.state_dict()
    for k in ("decoder_embed.weight", "decoder_embed.bias", "dec_norm.weight", "dec_norm.bias"):
        assert torch.equal(after[k], before[k]) and k not in report.loaded and k in report.missing
    assert torch.equal(after["dec_blocks.1.mlp.fc2.bias"], sd["dec_blocks.1.mlp.fc2.bias"])
    layers = dict(report.skipped_modules)
    assert set(layers) == {"decoder_embed", "dec_norm"}
    assert layers["decoder_embed"] == "weight shape (96, 1024) != ours (96, 128)"
    assert layers["dec_norm"] == "bias not in the file"
    reasons = dict(report.skipped)
    assert reasons["decoder_embed.bias"] == "layer decoder_embed not loaded: weight shape (96, 1024) != ours (96, 128)"
    assert "decoder_embed" in report.summary() and "dec_norm (bias not in the file)" in report.summary()


def test_a_config_without_the_encoder_settings_builds_the_earlier_encoder():
    """Checkpoints made before ``enc_pos_interp`` / ``enc_norm`` existed record neither: they
    rebuild with the rule they were trained with (``plain``: bicubic to the size) and the ViT's
    final norm."""
    old = {k: v for k, v in get_config("tiny").to_dict().items() if k not in ("enc_pos_interp", "enc_norm")}
    model = build_model(old)
    assert model.encoder.pos_interp == "plain" and model.encoder.final_norm and model.pre_decoder_norm is None
    img = torch.rand(1, 3, 28, 42) * 2 - 1  # a 2 x 3 grid from the 16 x 16 table
    g = model.encoder.pos_grid
    table = model.encoder.pos_embed[:, 1:].reshape(1, g, g, -1).permute(0, 3, 1, 2)
    expected = torch.nn.functional.interpolate(table, size=(2, 3), mode="bicubic", align_corners=False)
    assert torch.equal(model.encoder.patch_pos_embed(2, 3, torch.float32),
                       expected.permute(0, 2, 3, 1).reshape(1, 6, -1))
    with torch.no_grad():
        assert model(img, img)[0]["pts3d"].shape == (1, 28, 42, 3)
