"""Copy a START checkpoint into a changed model config, for fine-tuning it there (``signnav train --init``).

Usage: .venv/bin/python scripts/reconfigure_checkpoint.py src/signnav/checkpoints/start-small.safetensors \
    --set use_prev_action=false --out runs/init-noact.safetensors

Only changes that keep every remaining tensor's shape are allowed (dropping the previous-action term, the
dropout rate); with ``--new-weights``, also those that add tensors, which start at the new model's initial
values (``--set hint_memory=true``: a term that starts at zero). The output's ``extra`` names the source, the
changes and the tensors dropped and added. The copy is not a trained model of the new config: train it
(``signnav train --init OUT``) and score it before using it.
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
    parser.add_argument(
        "--new-weights", action="store_true", help="allow tensors the checkpoint has not (initialised fresh)"
    )
    parser.add_argument("--seed", type=int, default=0, help="draws the new tensors (default 0)")
    args = parser.parse_args()
    from signnav.cli.learning import parse_assignments
    from signnav.models import reconfigure_checkpoint, save_checkpoint

    try:
        changes = parse_assignments(args.set, "--set")
        if not changes:
            raise SignnavError("give at least one --set FIELD=VALUE")
        model, extra = reconfigure_checkpoint(
            args.checkpoint, new_weights=args.new_weights, seed=args.seed, **changes
        )
        save_checkpoint(args.out, model, extra)
    except (SignnavError, OSError) as error:
        print(f"reconfigure_checkpoint: {error}", file=sys.stderr)
        return 2
    added = len(extra.get("added", []))
    print(
        f"wrote {args.out}: {args.checkpoint} with {changes}; "
        f"dropped {len(extra['dropped'])} tensors, added {added}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
