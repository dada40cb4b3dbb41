"""Training throughput of the controller (samples/s), on a dataset you give or a synthetic one.

    python benchmarks/bench_controller_training.py --data runs/data/train_320x240 [--preset cpu] [--steps 60]
    python benchmarks/bench_controller_training.py --preset cpu-trainable --steps 30      # synthetic data

Runs `services.controller.training.train` into a temporary directory (feature-cache build excluded: it is
timed separately and printed) and prints the median samples/s of the logged windows (every 10 steps).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from services.controller.training import LOG_FILE, TrainOptions, train


def synthetic(path: Path) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "services"))
    from conftest import write_tiny_dataset

    write_tiny_dataset(path, episodes=6, steps=40)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default="")
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--batch-size", type=int, default=24)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--precision", default="auto")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(args.data) if args.data else Path(tmp) / "data"
        if not args.data:
            synthetic(data)
        common = dict(preset=args.preset, data=str(data), out=str(Path(tmp) / "run"), batch_size=args.batch_size,
                      threads=args.threads, progress=False, val_fraction=0.0, aug_variants=2,
                      precision=args.precision, checkpoint_every=10**9)
        t0 = time.perf_counter()
        train(TrainOptions(**common, steps=args.steps + 1, stop_after=1))  # builds the cache, one step
        setup = time.perf_counter() - t0
        train(TrainOptions(**common, steps=args.steps + 1))
        rates = [json.loads(line)["samples_per_s"] for line in (Path(tmp) / "run" / LOG_FILE).read_text().splitlines()
                 if "samples_per_s" in line][1:]
        print(f"{args.preset}: median {statistics.median(rates):.1f} samples/s over {len(rates)} windows of 10 steps "
              f"(batch {args.batch_size}, threads {args.threads}, precision {args.precision}); "
              f"cache build + first step {setup:.1f} s")


if __name__ == "__main__":
    main()
