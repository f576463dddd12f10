"""The allocator setting of ``signnav train`` (signnav.models.memory)."""

import subprocess
import sys

import pytest

ASK = "from signnav.models.memory import keep_freed_memory; print(keep_freed_memory(), keep_freed_memory())"


def _ask(env_value: str | None) -> str:
    import os

    env = {k: v for k, v in os.environ.items() if k != "SIGNNAV_MALLOC"}
    if env_value is not None:
        env["SIGNNAV_MALLOC"] = env_value
    return subprocess.run(
        [sys.executable, "-c", ASK], env=env, check=True, capture_output=True, text=True
    ).stdout


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_memory_is_kept_on_linux_and_the_setting_can_be_left_alone():
    assert _ask(None).split() == ["True", "True"]  # in effect, and asking again keeps it so
    assert _ask("system").split() == ["False", "False"]


def test_a_large_tensor_freed_and_made_again_reuses_its_pages():
    if not sys.platform.startswith("linux"):
        pytest.skip("glibc's mallopt")
    code = (
        "import resource, sys, torch\n"
        "from signnav.models.memory import keep_freed_memory\n"
        "keep_freed_memory()\n"
        "a = torch.ones(64 * 2**20, dtype=torch.uint8); del a\n"  # 64 MB: glibc would mmap it by default
        "before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "for _ in range(5):\n"
        "    a = torch.ones(64 * 2**20, dtype=torch.uint8); del a\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)\n"
    )
    pages = 64 * 2**20 // 4096
    kept = int(
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    )
    assert kept < 2 * pages  # at most one fresh mapping of the block in five; the default maps it five times
