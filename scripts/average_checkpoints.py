"""Average the weights of START checkpoints of one model config into a new checkpoint (weight averaging after
the fact, as stochastic weight averaging does over the end of a run).

Usage: .venv/bin/python scripts/average_checkpoints.py runs/start-dagger/policy-dagger-3.safetensors \
    runs/start-dagger/policy-dagger-4.safetensors --out runs/start-dagger/average-2-3.safetensors

The output's ``extra`` names the inputs. Score it like any checkpoint (``signnav eval --agent start
--checkpoint OUT --split val_seen``) before choosing it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from signnav.errors import SignnavError


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", type=Path, help="two or more START checkpoints")
    parser.add_argument("--out", type=Path, required=True, help="the averaged checkpoint to write")
    args = parser.parse_args()
    from signnav.models import average_checkpoints, save_checkpoint

    try:
        model, extra = average_checkpoints(args.checkpoints)
        save_checkpoint(args.out, model, extra)
    except (SignnavError, OSError) as error:
        print(f"average_checkpoints: {error}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}: the mean of {len(args.checkpoints)} checkpoints")
    return 0


if __name__ == "__main__":
    sys.exit(main())
