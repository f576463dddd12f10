from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace

import pytest
import torch
from safetensors.torch import load_file, save_file

from signnav.errors import SignnavError
from signnav.models import (
    StartModel,
    average_checkpoints,
    load_checkpoint,
    reconfigure_checkpoint,
    save_checkpoint,
)


@pytest.fixture
def saved(tmp_path, tiny_config):
    model = StartModel(tiny_config()).eval()
    path = save_checkpoint(tmp_path / "start.safetensors", model, {"step": 12, "lr": [1e-4]})
    return model, path


def _rewrite(path, metadata_changes=None, tensors_from=None):
    """Write the checkpoint at ``path`` again with its metadata changed or another model's tensors."""
    from safetensors import safe_open

    with safe_open(str(path), "pt") as f:
        metadata = f.metadata()
    tensors = load_file(str(path)) if tensors_from is None else tensors_from.state_dict()
    save_file(
        {k: v.contiguous() for k, v in tensors.items()}, str(path), {**metadata, **(metadata_changes or {})}
    )


def _raises_one_line(path, match):
    with pytest.raises(SignnavError, match=match) as error:
        load_checkpoint(path)
    assert "\n" not in str(error.value) and str(path) in str(error.value)


def test_round_trip_gives_identical_logits(saved, tiny_config, make_inputs):
    model, path = saved
    loaded, extra = load_checkpoint(path)
    assert extra == {"step": 12, "lr": [1e-4]} and loaded.config == model.config and not loaded.training
    inputs = make_inputs(model.config, batch=2, length=4)
    with torch.no_grad():
        torch.testing.assert_close(loaded(inputs), model(inputs), rtol=0, atol=0)
    assert [p.name for p in path.parent.iterdir()] == ["start.safetensors"]  # no temporary file left


def test_saving_again_replaces_the_file(saved):
    model, path = saved
    save_checkpoint(path, model, {"step": 13})
    assert load_checkpoint(path)[1] == {"step": 13}


def test_the_same_model_gives_the_same_bytes(tmp_path, tiny_config):
    """Checkpoints saved in another process (another hash seed for the writer's metadata map) are equal."""
    torch.manual_seed(0)
    model = StartModel(tiny_config()).eval()
    first = save_checkpoint(tmp_path / "a.safetensors", model, {"step": 3, "sr": 0.5})
    script = (
        "import sys; from signnav.models import load_checkpoint, save_checkpoint; "
        "m, e = load_checkpoint(sys.argv[1]); save_checkpoint(sys.argv[2], m, e)"
    )
    for seed in ("1", "2"):
        again = tmp_path / f"b{seed}.safetensors"
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run([sys.executable, "-c", script, str(first), str(again)], check=True, env=env)
        assert again.read_bytes() == first.read_bytes()
    loaded, extra = load_checkpoint(first)
    assert extra == {"step": 3, "sr": 0.5}
    ours = model.state_dict()
    assert all(torch.equal(tensor, ours[name]) for name, tensor in loaded.state_dict().items())


def test_extra_must_be_json(tmp_path, tiny_config):
    with pytest.raises(ValueError, match="JSON"):
        save_checkpoint(tmp_path / "x.safetensors", StartModel(tiny_config()), {"tensor": torch.zeros(1)})
    assert not (tmp_path / "x.safetensors").exists()


def test_not_a_checkpoint(tmp_path, tiny_config):
    _raises_one_line(tmp_path / "missing.safetensors", "no such checkpoint")
    text = tmp_path / "config.json"
    text.write_text(json.dumps(tiny_config().to_dict()))
    _raises_one_line(text, "not a START checkpoint")
    tiny = tmp_path / "tiny.bin"
    tiny.write_bytes(b"abc")
    _raises_one_line(tiny, "not a START checkpoint")
    other = tmp_path / "other.safetensors"
    save_file({"w": torch.zeros(2)}, str(other))  # a safetensors file, not ours
    _raises_one_line(other, 'no format "signnav-start"')


def test_truncated(saved):
    _, path = saved
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 100])
    _raises_one_line(path, "truncated checkpoint")
    path.write_bytes(data[:20])
    _raises_one_line(path, "truncated")


def test_config_with_an_unknown_field_or_a_bad_value(saved):
    _, path = saved
    config = json.loads(_metadata(path)["config"])
    _rewrite(path, {"config": json.dumps({**config, "width_multiplier": 2})})
    _raises_one_line(path, "bad model config.*width_multiplier")
    _rewrite(path, {"config": json.dumps({**config, "history_length": 0})})
    _raises_one_line(path, "bad model config.*history_length")


def test_weights_that_do_not_fit_the_config(saved, tiny_config):
    _, path = saved
    _rewrite(path, tensors_from=StartModel(tiny_config(history_length=5)))
    _raises_one_line(path, r"tensor temporal_pos has shape \(1, 5, 32\), the config's is \(1, 3, 32\)")
    _rewrite(path, tensors_from=StartModel(tiny_config(use_temporal=False)))
    _raises_one_line(path, "tensor state_action.0.weight is missing")


def test_a_config_from_before_a_field_was_added_takes_its_default(saved):
    model, path = saved
    config = json.loads(_metadata(path)["config"])
    del config["use_prev_action"]  # as in a checkpoint written before the field existed
    _rewrite(path, {"config": json.dumps(config)})
    loaded, _ = load_checkpoint(path)
    assert loaded.config.use_prev_action and loaded.config == model.config


def test_newer_format_version(saved):
    _, path = saved
    _rewrite(path, {"format_version": "99"})
    _raises_one_line(path, "version 99 is newer.*upgrade signnav")


def _metadata(path):
    from safetensors import safe_open

    with safe_open(str(path), "pt") as f:
        return f.metadata()


def test_resnet50_hint_weights_from_a_local_file(tmp_path, tiny_config, make_inputs):
    from torchvision.models import resnet18, resnet50

    imagenet = resnet50(weights=None).state_dict()  # stands in for ImageNet weights; nothing is downloaded
    torch.save(imagenet, tmp_path / "resnet50.pth")
    config = tiny_config(hint_encoder="resnet50", hint_weights=str(tmp_path / "resnet50.pth"))
    model = StartModel(config).eval()
    torch.testing.assert_close(model.hint_encoder.net.conv1.weight, imagenet["conv1.weight"], rtol=0, atol=0)
    path = save_checkpoint(tmp_path / "start.safetensors", model)
    (tmp_path / "resnet50.pth").unlink()  # a checkpoint brings its own weights
    loaded, _ = load_checkpoint(path)
    assert loaded.config.hint_weights == config.hint_weights
    save_file(imagenet, str(tmp_path / "resnet50.safetensors"))
    again = StartModel(replace(config, hint_weights=str(tmp_path / "resnet50.safetensors")))
    torch.testing.assert_close(
        again.hint_encoder.net.layer4[2].conv3.weight, imagenet["layer4.2.conv3.weight"]
    )
    torch.save(resnet18(weights=None).state_dict(), tmp_path / "resnet18.pth")
    with pytest.raises(SignnavError, match="not ResNet-50 weights"):
        StartModel(tiny_config(hint_encoder="resnet50", hint_weights=str(tmp_path / "resnet18.pth")))
    (tmp_path / "junk.pth").write_bytes(b"not a state dict")
    with pytest.raises(SignnavError, match="cannot read hint weights"):
        StartModel(tiny_config(hint_encoder="resnet50", hint_weights=str(tmp_path / "junk.pth")))
    with pytest.raises(SignnavError, match="no such hint weights"):
        StartModel(tiny_config(hint_encoder="resnet50", hint_weights=str(tmp_path / "gone.pth")))


def test_average_of_checkpoints_is_the_mean_of_their_weights(tmp_path, tiny_config):
    torch.manual_seed(0)
    a, b = StartModel(tiny_config()).eval(), StartModel(tiny_config()).eval()
    paths = [save_checkpoint(tmp_path / f"{n}.safetensors", m, {"run": n}) for n, m in (("a", a), ("b", b))]
    average, extra = average_checkpoints(paths)
    for name, tensor in average.state_dict().items():
        expected = (a.state_dict()[name] + b.state_dict()[name]) / 2
        assert torch.allclose(tensor, expected), name
    assert extra["averaged"] == [str(p) for p in paths]
    assert extra["sources"] == [{"run": "a"}, {"run": "b"}]  # how each was made travels with the mean
    assert average.config == a.config and not average.training


def test_average_refuses_other_configs_and_a_single_checkpoint(tmp_path, tiny_config):
    a = save_checkpoint(tmp_path / "a.safetensors", StartModel(tiny_config()))
    other = save_checkpoint(tmp_path / "b.safetensors", StartModel(tiny_config(history_length=4)))
    with pytest.raises(SignnavError, match="model config is not that of") as error:
        average_checkpoints([a, other])
    assert "\n" not in str(error.value)
    with pytest.raises(SignnavError, match="at least two"):
        average_checkpoints([a])


def test_reconfigure_drops_the_action_term_and_keeps_every_other_weight(tmp_path, tiny_config, make_inputs):
    torch.manual_seed(0)
    source = StartModel(tiny_config()).eval()
    path = save_checkpoint(tmp_path / "a.safetensors", source)
    model, extra = reconfigure_checkpoint(path, use_prev_action=False)
    assert not model.config.use_prev_action and not model.training
    assert model.config == replace(source.config, use_prev_action=False)
    old = source.state_dict()
    assert extra["dropped"] and all(name.startswith("state_action.") for name in extra["dropped"])
    assert set(model.state_dict()) == set(old) - set(extra["dropped"])
    for name, tensor in model.state_dict().items():
        assert torch.equal(tensor, old[name]), name
    assert extra["reconfigured"] == str(path) and extra["changes"] == {"use_prev_action": False}
    # The copy saves and loads as a checkpoint of the new config, and its logits do not use the actions.
    again, _ = load_checkpoint(save_checkpoint(tmp_path / "b.safetensors", model, extra))
    inputs = make_inputs(again.config, 2, 5)
    other = replace(inputs, prev_action=torch.flip(inputs.prev_action, dims=[1]))
    with torch.no_grad():
        assert torch.allclose(again(inputs), again(other))


def test_reconfigure_refuses_changes_that_need_new_weights(tmp_path, tiny_config):
    path = save_checkpoint(tmp_path / "a.safetensors", StartModel(tiny_config()))
    with pytest.raises(SignnavError, match="has shape") as error:
        reconfigure_checkpoint(path, hidden_size=64)
    assert "\n" not in str(error.value)
    with pytest.raises(SignnavError, match="not a StartConfig field"):
        reconfigure_checkpoint(path, width=3)
    with pytest.raises(SignnavError, match="bad config change"):
        reconfigure_checkpoint(path, dropout=2.0)
    no_action = save_checkpoint(tmp_path / "b.safetensors", StartModel(tiny_config(use_prev_action=False)))
    with pytest.raises(SignnavError, match="which the checkpoint has not"):
        reconfigure_checkpoint(no_action, use_prev_action=True)
