"""Weights files in the published layouts, built here with tiny random tensors: MASt3R's and
DUNE's ``torch.save({'model': state_dict, 'args': argparse.Namespace(...)})``, DUNE+MASt3R's
``{'model', 'dune_backbone_name', 'mast3r_model_str'}`` with its ``mast3r.`` prefix, the wrapper
prefixes of other trainers; and files carrying anything beyond tensors, plain containers and
``argparse.Namespace`` (a reducer that would run a command), which stay refused."""

from __future__ import annotations

import argparse
import os
import pathlib
import pickle

import pytest
import torch

from training.model import build_model
from training.model.weights import (
    DECODER_PREFIXES,
    WeightsError,
    load_decoder_file,
    load_encoder_file,
    mast3r_desc_conf_mode,
    read_state_dict,
    read_weights_file,
)

# MASt3R's published training commands (README): the final metric stage sets desc_conf_mode
MASTER_TEXT = ("AsymmetricMASt3R(pos_embed='RoPE100', patch_embed_cls='ManyAR_PatchEmbed', img_size=(512, 512), "
               "head_type='catmlp+dpt', output_mode='pts3d+desc24', depth_mode=('exp', -inf, inf), "
               "conf_mode=('exp', 1, inf), enc_embed_dim=1024, enc_depth=24, enc_num_heads=16, dec_embed_dim=768, "
               "dec_depth=12, dec_num_heads=12, two_confs=True)")
METRIC_TEXT = MASTER_TEXT[:-1] + ", desc_conf_mode=('exp', 0, inf))"


def random_like(state: dict[str, torch.Tensor], seed: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {k: torch.randn(v.shape, generator=g) for k, v in state.items()}


def decoder_state(model) -> dict[str, torch.Tensor]:
    """Our decoder + linear-head tensors (MASt3R's names) with random values, plus tensors of
    MASt3R's that have no counterpart here (its encoder, a DPT layer)."""
    sd = random_like({k: v for k, v in model.state_dict().items() if k.startswith(DECODER_PREFIXES)}, 1)
    sd.update({"enc_norm.weight": torch.ones(1024), "patch_embed.proj.weight": torch.zeros(1024, 3, 16, 16),
               "downstream_head1.dpt.head.0.weight": torch.zeros(8, 4, 3, 3)})
    return sd


def encoder_state(model) -> dict[str, torch.Tensor]:
    """Our encoder's tensors (DINOv2's names) with random values, blocks chunked as DUNE saves them."""
    sd = random_like(model.encoder.state_dict(), 2)
    return {("blocks.0." + k[len("blocks."):] if k.startswith("blocks.") else k): v for k, v in sd.items()}


def test_mast3r_file_with_args_loads_and_takes_its_desc_conf_mode(tmp_path):
    model = build_model("tiny")
    sd = decoder_state(model)
    path = tmp_path / "MASt3R_metric.pth"
    torch.save({"model": sd, "args": argparse.Namespace(model=METRIC_TEXT, lr=1e-4, epochs=[1, 2],
                                                        train_criterion="ConfLoss(Regr3D(L21, norm_mode='?avg_dis'))"),
                "epoch": 3}, path)
    file = read_weights_file(path)
    assert file.args["lr"] == 1e-4 and file.model_text == METRIC_TEXT and file.desc_conf_mode == "exp"
    report = load_decoder_file(model, path)
    ours = [k for k in sd if k.startswith(DECODER_PREFIXES)]
    assert sorted(report.loaded) == sorted(ours) and not report.missing and not report.skipped_modules
    assert torch.equal(model.state_dict()["dec_blocks2.1.cross_attn.projv.weight"], sd["dec_blocks2.1.cross_attn.projv.weight"])
    assert {k for k, _ in report.skipped} == {"enc_norm.weight", "patch_embed.proj.weight",
                                              "downstream_head1.dpt.head.0.weight"}
    assert report.desc_conf_mode == "exp" and model.config.desc_conf_mode == "exp"
    assert report.enc_norm is None and model.pre_decoder_norm is None  # MASt3R's own layout
    # a checkpoint records the resolved mode, so the rebuilt model computes the same
    again = build_model(model.config.to_dict())
    again.load_state_dict(model.state_dict())
    img = torch.rand(1, 3, 28, 42) * 2 - 1
    with torch.no_grad():
        p, q = model(img, img)[0], again(img, img)[0]
        model.set_desc_conf_mode("1+exp")
        r = model(img, img)[0]
    assert torch.equal(p["desc_conf"], q["desc_conf"])
    assert torch.allclose(p["desc_conf"] + 1, r["desc_conf"])


@pytest.mark.parametrize(("text", "mode"), [(METRIC_TEXT, "exp"), (MASTER_TEXT, "1+exp"),
                                            ("AsymmetricMASt3R(two_confs=True)", "1+exp"), (None, None)])
def test_desc_conf_mode_of_the_model_text(text, mode):
    assert mast3r_desc_conf_mode(text) == mode


def test_a_desc_conf_mode_without_counterpart_is_an_error(tmp_path):
    path = tmp_path / "odd.pth"
    torch.save({"model": decoder_state(build_model("tiny")),
                "args": argparse.Namespace(model=MASTER_TEXT[:-1] + ", desc_conf_mode=('exp', 2, inf))")}, path)
    with pytest.raises(WeightsError, match=r"odd\.pth.*\('exp', 2\.0, inf\)"):
        load_decoder_file(build_model("tiny"), path)


def test_a_configured_desc_conf_mode_is_kept(tmp_path):
    path = tmp_path / "metric.pth"
    model = build_model("tiny", desc_conf_mode="1+exp")
    torch.save({"model": decoder_state(model), "args": argparse.Namespace(model=METRIC_TEXT)}, path)
    assert load_decoder_file(model, path).desc_conf_mode == "1+exp"
    assert model.config.desc_conf_mode == "1+exp"


def test_dune_file_with_args_loads_the_encoder(tmp_path):
    model = build_model("tiny")
    enc = encoder_state(model)
    sd = {"module._orig_mod.encoder." + k: v for k, v in enc.items()}
    sd["module._orig_mod.projectors.dino2reg_vitlarge_14.blocks.0.norm1.weight"] = torch.ones(128)
    sd["module._orig_mod.teacher_norms.mast3r_vitlarge_16.patch.mean"] = torch.zeros(1024)
    path = tmp_path / "dune_vitbase14_448.pth"
    torch.save({"model": sd, "iter": 10, "args": argparse.Namespace(
        image_size=448, enc_args={"arch": "vit_base", "patch_size": 14, "num_register_tokens": 4},
        proj_args={"num_blocks": 1}, teachers=["dino2reg_vitlarge_14", "mast3r_vitlarge_16"])}, path)
    assert read_weights_file(path).args["image_size"] == 448
    report = load_encoder_file(model, path)
    assert not report.missing and not report.skipped_modules
    assert len(report.loaded) == len(model.encoder.state_dict())
    assert torch.equal(model.encoder.blocks[2].ls2.gamma, enc["blocks.0.2.ls2.gamma"])
    assert all("outside the 'module._orig_mod.encoder.' wrapper" in why for _, why in report.skipped)
    assert len(report.skipped) == 2


def dune_mast3r_file(tmp_path, model) -> tuple[pathlib.Path, dict[str, torch.Tensor]]:
    """DUNE+MASt3R's published layout: the decoder under ``mast3r.``, its pre-decoder ``norm.*``."""
    sd = {"mast3r." + k: v for k, v in decoder_state(model).items()}
    g = torch.Generator().manual_seed(3)
    sd.update({"norm.weight": 1 + torch.randn(128, generator=g), "norm.bias": torch.randn(128, generator=g)})
    path = tmp_path / "dunemast3r_cvpr25_vitbase.pth"
    torch.save({"model": sd, "dune_backbone_name": "dune_vitbase_14_448_paper_encoder",
                "mast3r_model_str": METRIC_TEXT}, path)
    return path, sd


def test_dune_mast3r_file_loads_the_decoder_and_its_pre_decoder_norm(tmp_path):
    model = build_model("tiny")
    path, sd = dune_mast3r_file(tmp_path, model)
    report = load_decoder_file(model, path)
    assert not report.missing and not report.skipped_modules and report.desc_conf_mode == "exp"
    assert report.enc_norm == "pre_decoder" and model.config.enc_norm == "pre_decoder"
    assert torch.equal(model.dec_norm.weight, sd["mast3r.dec_norm.weight"])
    assert torch.equal(model.pre_decoder_norm.weight, sd["norm.weight"])
    assert {"pre_decoder_norm.weight", "pre_decoder_norm.bias"} <= set(report.loaded)
    assert model.pre_decoder_norm.eps == 1e-5  # torch's default, as DUNE+MASt3R's
    assert "no counterpart" in dict(report.skipped)["enc_norm.weight"]
    # the ViT's own final norm stays in the state dict, unused and never trained
    img = torch.rand(1, 3, 28, 42) * 2 - 1
    with torch.no_grad():
        raw = model.encode(img)[0]
        model.encoder.final_norm = True
        normed = model.encode(img)[0]
        model.encoder.final_norm = False
    assert not torch.allclose(raw, normed)
    model.set_encoder_frozen(False)
    assert not any(p.requires_grad for p in model.encoder.norm.parameters())
    assert all(p.requires_grad for p in model.encoder.blocks.parameters())
    # a checkpoint's config rebuilds the layout
    again = build_model(model.config.to_dict())
    again.load_state_dict(model.state_dict())
    with torch.no_grad():
        assert torch.equal(model(img, img)[0]["desc"], again(img, img)[0]["desc"])
    # the file has no DUNE encoder (theirs comes from torch.hub by name): one clear error
    with pytest.raises(WeightsError, match=r"dunemast3r_cvpr25_vitbase\.pth.*unknown prefix 'mast3r\.'"):
        load_encoder_file(model, path)


def test_a_configured_final_enc_norm_skips_the_pre_decoder_norm(tmp_path):
    model = build_model("tiny", enc_norm="final")
    path, _ = dune_mast3r_file(tmp_path, model)
    report = load_decoder_file(model, path)
    assert model.pre_decoder_norm is None and report.enc_norm == "final"
    assert "enc_norm is 'final' (configured)" in dict(report.skipped)["norm.weight"]


@pytest.mark.parametrize("prefix", ["", "module.", "model.", "_orig_mod.", "mast3r.", "module.mast3r."])
def test_decoder_wrapper_prefixes(tmp_path, prefix):
    model = build_model("tiny")
    sd = decoder_state(model)
    path = tmp_path / "decoder.pth"
    torch.save({"model": {prefix + k: v for k, v in sd.items()}}, path)
    report = load_decoder_file(model, path)
    assert not report.missing and torch.equal(model.decoder_embed.weight, sd["decoder_embed.weight"])


@pytest.mark.parametrize("prefix", ["", "module.", "model.", "encoder.", "module._orig_mod.encoder.",
                                    "teacher.backbone.", "student.backbone."])
def test_encoder_wrapper_prefixes(tmp_path, prefix):
    model = build_model("tiny")
    sd = encoder_state(model)
    path = tmp_path / "encoder.pth"
    torch.save({prefix + k: v for k, v in sd.items()}, path)  # a bare state dict, as the DINOv2 hub files
    report = load_encoder_file(model, path)
    assert not report.missing and torch.equal(model.encoder.cls_token, sd["cls_token"])


def test_an_unknown_prefix_is_one_error(tmp_path):
    model = build_model("tiny")
    path = tmp_path / "wrapped.pth"
    torch.save({"model": {"net." + k: v for k, v in decoder_state(model).items()}}, path)
    with pytest.raises(WeightsError, match=r"wrapped\.pth: 'dec_blocks\.' sits under an unknown prefix 'net\.'"):
        load_decoder_file(model, path)
    torch.save({"model": {"net." + k: v for k, v in encoder_state(model).items()}}, path)
    with pytest.raises(WeightsError, match=r"wrapped\.pth: .*unknown prefix 'net\.'"):
        load_encoder_file(model, path)


class RunsACommand:
    """Pickles as a call of ``os.system``: what a malicious checkpoint carries."""

    def __init__(self, marker: pathlib.Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_payload_next_to_the_model_is_refused(tmp_path):
    sd = decoder_state(build_model("tiny"))
    marker = tmp_path / "ran"
    path = tmp_path / "MASt3R_evil.pth"
    torch.save({"model": sd, "args": argparse.Namespace(model=METRIC_TEXT), "payload": RunsACommand(marker)}, path)
    with pytest.raises(WeightsError, match=r"MASt3R_evil\.pth: refused: .*global \w+\.system") as err:
        read_weights_file(path)
    assert "weights_only=False" not in str(err.value)  # no advice to unpickle it anyway
    with pytest.raises(WeightsError, match="MASt3R_evil.pth"):
        load_decoder_file(build_model("tiny"), path)
    assert not marker.exists()
    # inside args, too
    torch.save({"model": sd, "args": argparse.Namespace(hook=RunsACommand(marker))}, path)
    with pytest.raises(WeightsError, match=r"refused"):
        read_weights_file(path)
    assert not marker.exists()


def test_any_other_global_is_refused(tmp_path):
    path = tmp_path / "with_path.pth"
    torch.save({"model": {"a": torch.zeros(2)}, "args": argparse.Namespace(output_dir=pathlib.PurePosixPath("/x"))}, path)
    with pytest.raises(WeightsError, match=r"with_path\.pth: refused: .*pathlib\.PurePosixPath"):
        read_weights_file(path)


def test_namespace_is_allowed_only_while_reading(tmp_path):
    path = tmp_path / "ok.pth"
    torch.save({"model": {"a": torch.zeros(2)}, "args": argparse.Namespace(model="X()")}, path)
    assert set(read_state_dict(path)) == {"a"}
    with pytest.raises(pickle.UnpicklingError):
        torch.load(path, weights_only=True)


@pytest.mark.parametrize("content", [{"model": {}}, {"args": argparse.Namespace()}, [torch.zeros(1)]])
def test_no_tensors_is_one_error(tmp_path, content):
    path = tmp_path / "empty.pth"
    torch.save(content, path)
    with pytest.raises(WeightsError, match=r"empty\.pth: holds no state dict of tensors"):
        read_weights_file(path)


def test_the_training_setup_loads_a_published_decoder_file_with_its_mode(tmp_path):
    """What `hamtrain fit` runs with `model.decoder_weights`: the file's args reach the model."""
    from training.config import build_config
    from training.engine.trainer import build_training_model

    path = tmp_path / "MASt3R_metric.pth"
    torch.save({"model": decoder_state(build_model("tiny")), "args": argparse.Namespace(model=METRIC_TEXT)}, path)
    said = []
    setup = build_config(None, {"model": {"decoder_weights": str(path)}}).model
    model = build_training_model(setup, seed=0, say=said.append)
    assert model.config.desc_conf_mode == "exp"
    assert any(line.startswith("MASt3R weights:") for line in said)


def write_dinov2_file(path, model, *, registers: bool) -> dict[str, torch.Tensor]:
    sd = {k.replace("blocks.0.", "blocks.", 1): v for k, v in encoder_state(model).items()}
    assert ("register_tokens" in sd) == registers
    torch.save(sd, path)
    return sd


@pytest.mark.parametrize(("registers", "rule"), [(True, "dinov2_reg"), (False, "dinov2")])
def test_a_dinov2_file_brings_its_rule(tmp_path, registers, rule):
    model = build_model("tiny", enc_registers=4 if registers else 0)
    write_dinov2_file(tmp_path / "dinov2.pth", model, registers=registers)
    report = load_encoder_file(model, tmp_path / "dinov2.pth")
    assert report.pos_interp == rule == model.config.enc_pos_interp == model.encoder.pos_interp


@pytest.mark.parametrize(("enc_args", "rule"), [({}, "dune"),
                                                ({"interpolate_antialias": True, "interpolate_offset": 0.0}, "dinov2_reg")])
def test_a_dune_file_brings_its_rule_and_grid(tmp_path, enc_args, rule):
    """DUNE's args say it is DUNE (its encoder options may name the rule); the file's 24 x 24
    grid (DUNE-336) is kept, not resampled to the model's 16 x 16."""
    model = build_model("tiny")
    g = torch.Generator().manual_seed(4)
    sd = {"module.encoder." + k: v for k, v in encoder_state(model).items()}
    sd["module.encoder.pos_embed"] = torch.randn(1, 1 + 24 * 24, 128, generator=g)
    path = tmp_path / "dune_vitsmall14_336.pth"
    torch.save({"model": sd, "args": argparse.Namespace(image_size=336, enc_args={"arch": "vit_small", **enc_args})}, path)
    report = load_encoder_file(model, path)
    assert (report.pos_grid, report.pos_interp) == (24, rule)
    assert torch.equal(model.encoder.pos_embed, sd["module.encoder.pos_embed"])
    assert model.config.enc_pos_grid == 24
    odd = {"interpolate_antialias": True, "interpolate_offset": 0.5}
    torch.save({"model": sd, "args": argparse.Namespace(enc_args=odd)}, path)
    with pytest.raises(WeightsError, match=r"dune_vitsmall14_336\.pth: .*interpolate_offset=0\.5 has no counterpart"):
        load_encoder_file(build_model("tiny"), path)


def test_a_configured_rule_is_kept_and_a_bad_grid_is_one_error(tmp_path):
    model = build_model("tiny", enc_pos_interp="plain")
    write_dinov2_file(tmp_path / "dinov2.pth", model, registers=True)
    assert load_encoder_file(model, tmp_path / "dinov2.pth").pos_interp == "plain"
    sd = write_dinov2_file(tmp_path / "odd.pth", model, registers=True)
    sd["pos_embed"] = torch.zeros(1, 1 + 15, 128)
    torch.save(sd, tmp_path / "odd.pth")
    with pytest.raises(WeightsError, match=r"odd\.pth: pos_embed has 15 patch positions: not a square grid"):
        load_encoder_file(build_model("tiny"), tmp_path / "odd.pth")


def test_the_trainer_records_the_files_settings_in_its_checkpoint(tmp_path):
    """DUNE encoder + DUNE+MASt3R decoder through `hamtrain fit`'s setup: the grid, the rule, the
    pre-decoder norm and the descriptor-confidence mode reach the checkpoint, and the model
    rebuilt from it computes the same."""
    from training.config import build_config
    from training.engine import load_model
    from training.engine.trainer import Trainer

    model = build_model("tiny")
    enc = {"module.encoder." + k: v for k, v in encoder_state(model).items()}
    enc["module.encoder.pos_embed"] = torch.randn(1, 1 + 32 * 32, 128, generator=torch.Generator().manual_seed(5))
    torch.save({"model": enc, "args": argparse.Namespace(image_size=448, enc_args={"arch": "vit_small"})},
               tmp_path / "dune.pth")
    path, _ = dune_mast3r_file(tmp_path, model)
    config = build_config(None, {"model": {"encoder_weights": str(tmp_path / "dune.pth"), "decoder_weights": str(path)},
                                 "train": {"steps": 1}})
    said = []
    trainer = Trainer.from_config(config, say=said.append)
    trainer.save(tmp_path / "checkpoint.pt")
    rebuilt, saved = load_model(tmp_path / "checkpoint.pt")
    resolved = saved["model"]["resolved"]
    assert (resolved["enc_pos_grid"], resolved["enc_pos_interp"], resolved["enc_norm"], resolved["desc_conf_mode"]) \
        == (32, "dune", "pre_decoder", "exp")
    assert any("pos_embed grid 32x32, resampled by the 'dune' rule" in line for line in said)
    assert any("enc_norm pre_decoder" in line for line in said)
    img = torch.rand(1, 3, 28, 42) * 2 - 1
    with torch.no_grad():
        a, b = trainer.model.eval()(img, img)[0], rebuilt(img, img)[0]
    assert torch.equal(a["desc"], b["desc"]) and torch.equal(a["pts3d"], b["pts3d"])
    assert trainer.resume(tmp_path / "checkpoint.pt") == 0  # the same files give the same model
