"""Which float to train in: bfloat16 autocast only where the CPU computes bfloat16 in hardware.

On a CPU with AMX tiles or AVX512-BF16 (recent Intel Xeons, AMD Zen 4 and later) ``torch.autocast("cpu",
dtype=torch.bfloat16)`` trains a small convolutional model about 1.6 times faster than float32. On one with
AVX2 alone PyTorch emulates bfloat16, and the same autocast is many times slower: on a 2-core AMD EPYC
with AVX2 (2026-12-22) a 3 x 3 convolution of 1,024 frames took 9.6 s in bf16 autocast against 0.44 s in
float32, and a ``small`` START update of 1,024 random frames 48 s against 7.0 s. ``bf16=None`` (the training
default) asks the CPU.
"""

from __future__ import annotations

import torch

# torch.cpu's checks of the instruction sets that compute bfloat16 (private names, so looked up with care).
_BF16_CHECKS = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")


def native_bf16() -> bool:
    """Whether this machine's CPU computes bfloat16 in hardware (AMX tiles or AVX512-BF16)."""
    for name in _BF16_CHECKS:
        check = getattr(torch.cpu, name, None)
        if check is not None and check():
            return True
    return False


def use_bf16(choice: bool | None) -> bool:
    """Train under bfloat16 autocast? ``choice`` as given, or with None, where the CPU has it in hardware."""
    return native_bf16() if choice is None else bool(choice)
