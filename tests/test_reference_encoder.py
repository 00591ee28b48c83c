"""The encoder, decoder and heads against the published code: numbers the reference
implementations (facebookresearch/dinov2, naver/dune, naver/mast3r with its dust3r and croco)
computed on CPU with the seeded weights of :func:`seeded_state`, stored in
``tests/fixtures/reference/`` (how they were made: its README). The weights reach our model
through the files the references publish (DINOv2's bare state dict, DUNE's ``{'model', 'args'}``,
DUNE+MASt3R's ``{'model', 'dune_backbone_name', 'mast3r_model_str'}``) and the loaders the
trainer uses, so the grid, the resampling rule and the encoder's end are the files' own.

Agreement is measured as ``|ours - ref| / |ref|`` (L2 over the stored values) <= 1e-5; each
test also shows that the other rule (or the other layer layout) misses by far more, so it can fail.
"""

from __future__ import annotations

import argparse
import math
import zlib
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from training.model import build_model
from training.model.hamst3r import HAMSt3R
from training.model.weights import load_encoder_file

FIXTURES = Path(__file__).parent / "fixtures" / "reference"

SIZES = ((224, 224), (518, 392), (392, 518), (448, 448))
"""Image sizes as width x height."""

ENCODER = {"enc_dim": 384, "enc_depth": 4, "enc_heads": 6, "enc_registers": 4, "enc_layerscale": 1e-4}
"""ViT-S/14 widths, 4 blocks: the references' ``DinoVisionTransformer`` built at that depth."""

SMALL_DECODER = {"dec_dim": 64, "dec_depth": 1, "dec_heads": 4, "desc_hidden_factor": 1.0, "inst_queries": 2,
                 "inst_dim": 32, "inst_layers": 1, "inst_heads": 2, "inst_mask_dim": 8}
MAST3R_DECODER = {"dec_dim": 192, "dec_depth": 10, "dec_heads": 6, "desc_hidden_factor": 4.0, "inst_queries": 2,
                  "inst_dim": 32, "inst_layers": 1, "inst_heads": 2, "inst_mask_dim": 8}
"""MASt3R's ``catmlp+dpt`` head needs ``dec_depth > 9``; its local-feature MLP is 4 x wide."""

MAST3R_TEXT = ("AsymmetricMASt3R(pos_embed='RoPE100', patch_embed_cls='ManyAR_PatchEmbed', img_size=(448, 448), "
               "head_type='catmlp+dpt', output_mode='pts3d+desc24', depth_mode=('exp', -inf, inf), "
               "conf_mode=('exp', 1, inf), desc_conf_mode=('exp', 0, inf), enc_embed_dim=384, enc_depth=1, "
               "enc_num_heads=6, dec_embed_dim=192, dec_depth=10, dec_num_heads=6, two_confs=True)")
"""The DUNE+MASt3R model text of the fixtures (the paper's, at ViT-S/14 encoder width)."""

SETTINGS = {  # fixture setting -> (registers, pretraining grid)
    "dinov2_reg": (4, 37),
    "dinov2": (0, 37),
    "dune": (4, 32),
}


def seeded(name: str, shape: tuple[int, ...], seed: int = 19) -> torch.Tensor:
    """A reproducible value for the tensor ``name`` (our parameter name) of ``shape``, large
    enough that every layer matters: weights ~ N(0, 1/fan_in), biases ~ N(0, 0.1^2), norm
    weights ~ 1 + N(0, 0.2^2), layer scales ~ N(0, 0.5^2), tokens and ``pos_embed`` ~ N(0, 1)."""
    g = torch.Generator().manual_seed(seed * 1_000_003 + zlib.crc32(name.encode()))
    x = torch.randn(shape, generator=g)
    leaf = name.rpartition(".")[2]
    if leaf == "gamma":
        return 0.5 * x
    if leaf == "bias":
        return 0.1 * x
    if leaf == "weight":
        return 1.0 + 0.2 * x if x.ndim == 1 else x / math.sqrt(math.prod(shape[1:]))
    return x


def seeded_state(model: torch.nn.Module, prefixes: tuple[str, ...] = ("",)) -> dict[str, torch.Tensor]:
    """:func:`seeded` values for ``model``'s state-dict tensors whose names start with one of
    ``prefixes`` (our names)."""
    return {k: seeded(k, tuple(v.shape)) for k, v in model.state_dict().items() if k.startswith(prefixes)}


def image(width: int, height: int, seed: int = 7) -> torch.Tensor:
    """The fixtures' input: 1 x 3 x height x width, uniform in [-1, 1) (the loader's range)."""
    g = torch.Generator().manual_seed(seed * 100_003 + width * 1009 + height)
    return torch.rand(1, 3, height, width, generator=g) * 2 - 1


def token_picks(n: int, count: int = 16) -> np.ndarray:
    """``count`` token (or pixel) indices spread evenly over 0 .. n-1, both ends included."""
    return np.unique(np.linspace(0, n - 1, count).round().astype(np.int64))


def reduce_tokens(tokens: np.ndarray) -> dict[str, np.ndarray]:
    """What a fixture keeps of N x C values: the rows of :func:`token_picks`, the per-row sums
    over C and the per-column sums over N."""
    return {"picked": tokens[token_picks(len(tokens))], "row_sums": tokens.sum(1), "col_sums": tokens.sum(0)}


def encoder_config(setting: str) -> dict:
    registers, _ = SETTINGS[setting]
    return {**ENCODER, "enc_registers": registers, **SMALL_DECODER}


def dinov2_file_state(model: HAMSt3R) -> dict[str, torch.Tensor]:
    """A DINOv2 hub file's state dict (bare, unchunked) of ``model``'s seeded encoder."""
    return {k[len("encoder."):]: v for k, v in seeded_state(model, ("encoder.",)).items()}


def dune_file_state(model: HAMSt3R) -> dict[str, torch.Tensor]:
    """A DUNE checkpoint's ``model`` entry of ``model``'s seeded encoder: under
    ``module.encoder.``, blocks in DUNE's one chunk (``blocks.0.{i}``)."""
    out = {}
    for k, v in dinov2_file_state(model).items():
        out["module.encoder." + ("blocks.0." + k[len("blocks."):] if k.startswith("blocks.") else k)] = v
    return out


def seeded_model(grid: int, **config) -> HAMSt3R:
    """Our model with a ``grid x grid`` ``pos_embed``, on the meta device: only its names and
    shapes are used, by :func:`seeded_state`."""
    with torch.device("meta"):
        return build_model("tiny", **config, enc_pos_grid=grid)


def write_encoder_file(setting: str, path: Path, **config) -> Path:
    """The seeded encoder of ``setting`` saved as the reference publishes it."""
    _, grid = SETTINGS[setting]
    model = seeded_model(grid, **(config or encoder_config(setting)))
    if setting == "dune":
        args = argparse.Namespace(image_size=grid * 14, teachers=["dino2reg_vitlarge_14", "mast3r_vitlarge_16"],
                                  enc_args={"arch": "vit_small", "patch_size": 14, "num_register_tokens": 4})
        torch.save({"model": dune_file_state(model), "args": args, "iter": 1}, path)
    else:
        torch.save(dinov2_file_state(model), path)
    return path


def fixture(name: str) -> dict[str, np.ndarray]:
    with np.load(FIXTURES / f"{name}.npz", allow_pickle=False) as data:
        return dict(data)


def relative_errors(ours: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> dict[str, float]:
    """Per stored entry: |ours - ref| / |ref| (L2 over the entry)."""
    return {k: float(np.linalg.norm(ours[k].astype(np.float64) - ref[k]) / np.linalg.norm(ref[k])) for k in ours}


def encode(model: HAMSt3R, img: torch.Tensor) -> np.ndarray:
    with torch.no_grad():
        return model.encoder(img)[0][0].numpy()


def pixels(values: torch.Tensor, name: str) -> dict[str, np.ndarray]:
    """A prediction 1 x H x W (x C) reduced as the fixtures are: 64 picked pixels and the sum."""
    v = values[0].numpy()
    flat = v.reshape(v.shape[0] * v.shape[1], -1)
    return {f"{name}_picked": flat[token_picks(len(flat), 64)], f"{name}_sum": flat.astype(np.float64).sum(0)}


def check_image(img: torch.Tensor, expected: float) -> None:
    assert img.double().sum().item() == pytest.approx(float(expected), rel=1e-9), "the seeded image changed"


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
@pytest.mark.parametrize("setting", list(SETTINGS))
def test_encoder_matches_the_reference(tmp_path, setting, size):
    """DINOv2 (register and plain hub models) and DUNE encoders, loaded from their files with the
    file's grid and rule, give the reference's patch tokens; another rule, or the file's grid
    resampled at load time, does not."""
    w, h = size
    ref = fixture(f"encoder_{setting}_{w}x{h}")
    img = image(w, h)
    check_image(img, ref["image_sum"])
    path = write_encoder_file(setting, tmp_path / ("dune_vitsmall14_448.pth" if setting == "dune" else "dinov2.pth"))
    model = build_model("tiny", **encoder_config(setting))
    report = load_encoder_file(model, path)
    assert not report.missing and not report.skipped_modules
    assert (report.pos_grid, report.pos_interp) == (SETTINGS[setting][1], setting)
    errors = relative_errors(reduce_tokens(encode(model, img)), ref)
    assert max(errors.values()) <= 1e-5, errors

    if (w // 14, h // 14) == (report.pos_grid,) * 2:
        # nothing is resampled at run time; before, the file's grid was resampled to 37 x 37 at load
        g, table = report.pos_grid, model.encoder.pos_embed.detach().clone()
        grid = F.interpolate(table[:, 1:].reshape(1, g, g, -1).permute(0, 3, 1, 2), size=(37, 37), mode="bicubic")
        with torch.no_grad():
            model.encoder.set_pos_grid(37)
            model.encoder.pos_embed.copy_(torch.cat([table[:, :1], grid.permute(0, 2, 3, 1).reshape(1, 37 * 37, -1)], 1))
    model.encoder.pos_interp = "plain"  # the rule before it was the file's
    wrong = relative_errors(reduce_tokens(encode(model, img)), ref)
    assert max(wrong.values()) > 1e-3, wrong


def dune_mast3r_files(tmp_path: Path) -> tuple[Path, Path]:
    """The seeded DUNE encoder file and DUNE+MASt3R decoder file, in the published layouts."""
    encoder = write_encoder_file("dune", tmp_path / "dune_vitsmall14_448.pth")
    model = seeded_model(32, **ENCODER, **MAST3R_DECODER, enc_norm="pre_decoder")
    decoder = {}
    for k, v in seeded_state(model, ("decoder_embed.", "dec_blocks.", "dec_blocks2.", "dec_norm.",
                                     "downstream_head1.head_local_features.", "downstream_head2.head_local_features.",
                                     "pre_decoder_norm.")).items():
        decoder["norm." + k[len("pre_decoder_norm."):] if k.startswith("pre_decoder_norm.") else "mast3r." + k] = v
    decoder["mast3r.downstream_head1.dpt.head.0.weight"] = torch.zeros(8, 4, 3, 3)  # no counterpart here
    path = tmp_path / "dunemast3r_cvpr25_vitsmall.pth"
    torch.save({"model": decoder, "dune_backbone_name": "dune_vitsmall_14_448_encoder", "mast3r_model_str": MAST3R_TEXT},
               path)
    return encoder, path


PAIR_SIZES = ((518, 392), (392, 518), (224, 224))


def test_dune_mast3r_through_the_trainer_matches_the_reference(tmp_path):
    """The published DUNE encoder + DUNE+MASt3R decoder files, loaded by the trainer's setup,
    compute what ``AsymmetricMASt3RWithDUNEBackbone`` computes at every size of ``PAIR_SIZES``:
    the normalised encoder tokens (the ViT's blocks, then DUNE+MASt3R's own ``norm``), the
    decoder tokens, descriptors and their confidences (``exp``, the file's mode); DUSt3R's linear
    head gives the same points and confidences. With the ViT's final norm instead the tokens
    miss. One model serves every size (building it dominates the cost)."""
    from training.config import build_config
    from training.engine.trainer import build_training_model

    encoder, decoder = dune_mast3r_files(tmp_path)
    said: list[str] = []
    setup = build_config(None, {"model": {"overrides": {**ENCODER, **MAST3R_DECODER}, "encoder_weights": str(encoder),
                                          "decoder_weights": str(decoder)}}).model
    model = build_training_model(setup, seed=0, say=said.append).eval()
    assert model.config.enc_norm == "pre_decoder" and model.config.desc_conf_mode == "exp"
    assert (model.config.enc_pos_grid, model.config.enc_pos_interp) == (32, "dune")
    assert model.encoder_frozen and all(p.requires_grad for p in model.pre_decoder_norm.parameters())
    model.load_state_dict(seeded_state(model, ("downstream_head1.proj.", "downstream_head2.proj.")), strict=False)
    seen: dict[str, list[torch.Tensor]] = {"enc": [], "dec": []}  # what the decoder and heads get
    model.pre_decoder_norm.register_forward_hook(lambda _m, _i, out: seen["enc"].append(out))
    model.dec_norm.register_forward_hook(lambda _m, _i, out: seen["dec"].append(out))
    for w, h in PAIR_SIZES:
        ref, ref_heads = fixture(f"decoder_dune_mast3r_{w}x{h}"), fixture(f"heads_linear_pts3d_{w}x{h}")
        img1, img2 = image(w, h, seed=7), image(w, h, seed=8)
        check_image(img1, ref["image_sums"][0])
        check_image(img2, ref["image_sums"][1])
        seen["enc"].clear()
        seen["dec"].clear()
        with torch.no_grad():
            pred1, pred2 = model(img1, img2)
        (feats,), (dec1, dec2) = seen["enc"], seen["dec"]
        ours = {}
        for view, enc, dec in (("view1", feats[:1], dec1), ("view2", feats[1:], dec2)):
            ours.update({f"{view}_enc_{k}": v for k, v in reduce_tokens(enc[0].numpy()).items()})
            ours.update({f"{view}_dec_{k}": v for k, v in reduce_tokens(dec[0].numpy()).items()})
        heads = {}
        for view, pred, pts in (("view1", pred1, "pts3d"), ("view2", pred2, "pts3d_in_other_view")):
            ours.update(pixels(pred["desc"], f"{view}_desc"))
            ours.update(pixels(pred["desc_conf"], f"{view}_desc_conf"))
            heads.update(pixels(pred[pts], f"{view}_pts3d"))
            heads.update(pixels(pred["conf"], f"{view}_conf"))
        errors = {**relative_errors(ours, ref), **relative_errors(heads, ref_heads)}
        assert max(errors.values()) <= 1e-5, (w, h, {k: v for k, v in errors.items() if v > 1e-5})

    model.set_encoder_norm("final")  # the ViT's own norm, as before this layout was supported
    for w, h in PAIR_SIZES:
        ref = fixture(f"decoder_dune_mast3r_{w}x{h}")
        with torch.no_grad():
            wrong = model.encode(image(w, h, seed=7))[0][0].numpy()
        assert relative_errors({"view1_enc_picked": reduce_tokens(wrong)["picked"]}, ref)["view1_enc_picked"] > 1e-3
