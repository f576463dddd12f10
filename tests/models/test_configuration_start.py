from __future__ import annotations

import json

import pytest

from signnav.models import PRESETS, StartConfig, start_config


def test_paper_preset_has_the_papers_sizes():
    config = PRESETS["paper"]
    assert (config.image_height, config.image_width) == (224, 224)
    assert (config.hidden_size, config.spatial_depth, config.spatial_heads) == (768, 6, 6)
    assert (config.temporal_depth, config.temporal_heads) == (6, 6)
    assert config.patch_px == 32 and config.patch_grid == (7, 7)  # ViT-B/32 on 224 x 224
    assert config.hint_encoder == "resnet50" and config.hint_features == 2048


def test_small_preset_is_the_default_and_light():
    config = PRESETS["small"]
    assert config == StartConfig()
    assert config.hint_encoder == "light" and config.image_height <= 96 and config.hidden_size <= 192


def test_dict_round_trip_through_json():
    config = start_config("paper", history_length=16, modalities="depth", use_temporal=False)
    again = StartConfig.from_dict(json.loads(json.dumps(config.to_dict())))
    assert again == config and again.cnn_channels == (32, 64, 128)


def test_from_dict_names_unknown_fields_on_one_line():
    values = {**StartConfig().to_dict(), "hiden_size": 3, "depthh": 1}
    with pytest.raises(ValueError, match="depthh, hiden_size") as error:
        StartConfig.from_dict(values)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"hidden_size": 100, "spatial_heads": 3}, "hidden_size"),
        ({"image_height": 100}, "image_height"),
        ({"modalities": "rgbdx"}, "modalities"),
        ({"hidden_size": "128"}, "hidden_size"),
        ({"use_spatial": 1}, "use_spatial"),
        ({"history_length": 0}, "history_length"),
        ({"dropout": 1.5}, "dropout"),
        ({"cnn_channels": ()}, "cnn_channels"),
        ({"cnn_channels": (8, -1)}, "cnn_channels"),
        ({"hint_weights": "resnet50.pth"}, "hint_weights"),
        ({"hint_encoder": "vgg"}, "hint_encoder"),
        ({"max_depth": 0.0}, "max_depth"),
    ],
)
def test_bad_values_name_their_field(overrides, field):
    with pytest.raises(ValueError, match=f"StartConfig.{field}"):
        start_config("small", **overrides)


def test_without_spatial_transformer_patches_need_not_divide_the_image():
    config = start_config("small", image_height=88, use_spatial=False)  # 88 = 11 cells of 8 px
    assert config.cell_px == 8
    with pytest.raises(ValueError, match="patch_px"):
        start_config("small", image_height=88)


def test_unknown_preset():
    with pytest.raises(ValueError, match="small, paper"):
        start_config("large")
