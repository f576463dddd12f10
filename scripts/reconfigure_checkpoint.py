"""Copy a START checkpoint into a changed model config, for fine-tuning it there (``signnav train --init``).

Usage: .venv/bin/python scripts/reconfigure_checkpoint.py src/signnav/checkpoints/start-small.safetensors \
    --set use_prev_action=false --out runs/init-noact.safetensors

Only changes that keep every remaining tensor's shape are allowed (dropping the previous-action term, the
dropout rate); the output's ``extra`` names the source, the changes and the tensors dropped. The copy is not a
trained model of the new config: train it (``signnav train --init OUT``) and score it before using it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from signnav.errors import SignnavError


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, help="a START checkpoint")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="repeatable")
    parser.add_argument("--out", type=Path, required=True, help="the checkpoint to write")
    args = parser.parse_args()
    from signnav.cli.learning import parse_assignments
    from signnav.models import reconfigure_checkpoint, save_checkpoint

    try:
        changes = parse_assignments(args.set, "--set")
        if not changes:
            raise SignnavError("give at least one --set FIELD=VALUE")
        model, extra = reconfigure_checkpoint(args.checkpoint, **changes)
        save_checkpoint(args.out, model, extra)
    except (SignnavError, OSError) as error:
        print(f"reconfigure_checkpoint: {error}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}: {args.checkpoint} with {changes}; dropped {len(extra['dropped'])} tensors")
    return 0


if __name__ == "__main__":
    sys.exit(main())
