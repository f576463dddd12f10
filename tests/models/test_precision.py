"""Training's float: bfloat16 autocast where the CPU computes it in hardware, float32 elsewhere."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")  # the learning stage's extra

from signnav.errors import SignnavError  # noqa: E402
from signnav.models import precision  # noqa: E402
from signnav.training.config import TrainConfig  # noqa: E402


def test_bf16_follows_the_cpu_unless_asked(monkeypatch) -> None:
    for amx, avx512_bf16, expected in ((True, False, True), (False, True, True), (False, False, False)):
        monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda v=amx: v, raising=False)
        monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda v=avx512_bf16: v, raising=False)
        assert precision.native_bf16() is expected
        assert precision.use_bf16(None) is expected
        assert precision.use_bf16(True) is True and precision.use_bf16(False) is False


def test_a_torch_without_the_checks_trains_in_float32(monkeypatch) -> None:
    for name in ("_is_amx_tile_supported", "_is_avx512_bf16_supported"):
        monkeypatch.delattr(torch.cpu, name, raising=False)
    assert precision.use_bf16(None) is False


def test_the_training_default_asks_the_cpu_and_a_bad_value_is_refused(tmp_path) -> None:
    assert TrainConfig(data=str(tmp_path), out=str(tmp_path / "run")).bf16 is None
    with pytest.raises(SignnavError, match="bf16 must be true, false or null"):
        TrainConfig(data=str(tmp_path), out=str(tmp_path / "run"), bf16="yes")
