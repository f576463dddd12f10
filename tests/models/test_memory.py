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


CHURN = (
    "import resource, torch\n"
    "from signnav.models.memory import keep_freed_memory\n"
    "keep_freed_memory()\n"
    "before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
    "for i in range(20):\n"  # blocks of a few sizes over 32 MB, made and freed as activations are
    "    a = torch.ones((48 + 8 * (i % 3)) * 2**20, dtype=torch.uint8)\n"
    "    b = torch.ones(40 * 2**20, dtype=torch.uint8)\n"
    "    del a, b\n"
    "print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)\n"
)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_large_tensors_made_again_and_again_reuse_their_pages():
    import os

    def page_faults(allocator: str) -> int:
        env = {**os.environ, "SIGNNAV_MALLOC": allocator}
        run = subprocess.run(
            [sys.executable, "-c", CHURN], env=env, check=True, capture_output=True, text=True
        )
        return int(run.stdout)

    # glibc's default maps and zero-fills every block afresh (about 490,000 faults here); kept, the heap's
    # pages are reused (30,000-60,000: the first blocks, and holes an aligned block does not fit)
    assert page_faults("kept") < page_faults("system") / 4


def test_released_memory_goes_back_to_the_system():
    if not sys.platform.startswith("linux"):
        pytest.skip("glibc's mallopt")
    code = (
        "import torch\n"
        "from signnav.models.memory import keep_freed_memory, release_freed_memory\n"
        "def resident_mb(): return int(open('/proc/self/statm').read().split()[1]) * 4096 / 2**20\n"
        "keep_freed_memory()\n"
        "for i in range(8):\n"
        "    a = torch.ones((64 + 16 * i) * 2**20, dtype=torch.uint8); del a\n"
        "held = resident_mb()\n"
        "print(release_freed_memory(), held - resident_mb())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout.split()
    assert (
        out[0] == "True" and float(out[1]) > 100
    )  # the 176 MB block and its like were held, then given back
