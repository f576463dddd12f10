"""Time the LSI-Dataset build and report its size, coverage and shape, as JSON.

Usage: python benchmarks/dataset_build.py [--preset lsi] [--seed 0] [--workers 2] [--out DIR]
The output folder is replaced. Prints one JSON object: seconds, megabytes on disk, and the manifest's figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

from signnav.datasets import BuildConfig, build_dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="lsi")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="signnav-bench-")) / args.preset
    shutil.rmtree(out, ignore_errors=True)
    started = time.perf_counter()
    manifest = build_dataset(BuildConfig(args.preset, out, args.seed, workers=args.workers, progress=False))
    seconds = time.perf_counter() - started
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    scenes = manifest["scenes"]
    print(
        json.dumps(
            {
                "preset": args.preset,
                "seed": args.seed,
                "workers": args.workers,
                "cpus": os.cpu_count(),
                "python": platform.python_version(),
                "seconds": round(seconds, 1),
                "megabytes": round(size / 1e6, 2),
                "scenes": len(scenes),
                "kinds": sorted({s["kind"] for s in scenes}),
                "mean_floor_area_m2": manifest["mean_floor_area_m2"],
                "mean_navigable_area_m2": manifest["mean_navigable_area_m2"],
                "min_places": min(s["places"] for s in scenes),
                "decision_points": sum(s["decision_points"] for s in scenes),
                "sign_faces": sum(s["sign_faces"] for s in scenes),
                "episodes": manifest["episodes"],
                "mean_reference_length_m": manifest["mean_reference_length_m"],
                "signage_coverage": manifest["signage_coverage"],
                "signage_choices": manifest["signage_choices"],
                "signage_coverage_drawn": manifest.get("signage_coverage_drawn"),
                "signage_choices_drawn": manifest.get("signage_choices_drawn"),
                "episodes_redrawn_for_signage": manifest.get("episodes_redrawn_for_signage"),
                "out": str(out),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
