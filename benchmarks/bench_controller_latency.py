"""Per-chunk latency of the diffusion policy on this machine: features + the preset's DDIM steps (`cpu` 25,
`paper` 16), one robot, batch 1.

    python benchmarks/bench_controller_latency.py [--presets cpu cpu-trainable] [--chunks 30] [--threads 2]
    python benchmarks/bench_controller_latency.py --presets cpu --threads 1 --batch-sizes 1 8   # batching's ceiling
    python benchmarks/bench_controller_latency.py --presets cpu --threads 1 --inference-steps 16 25  # side by side
    python benchmarks/bench_controller_latency.py --presets paper --chunks 3 --device cuda --bf16   # a GPU

The paper preset needs DINOv2 B/14 and L/14; without the weights on disk, `--random-dinov2` builds randomly
initialised models of the released sizes, saved and loaded through the same path as real weights.

Random weights (latency does not depend on them), 640×480 frames, wall clock around `DiffusionPolicy.predict`.
Prints p50/p99 of the total and the median of each part. Targets (issue 4): CPU preset p50 ≤ 150 ms and
p99 ≤ 250 ms on the 2-core CPU; the real-time budget is 300 ms (6 actions at 20 Hz).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time

import numpy as np
import torch

from services.controller.policy import DiffusionPolicy, PolicyBatch
from services.controller.presets import preset


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


# Released DINOv2 sizes (hidden, layers, heads, MLP): what the paper preset's encoders cost, whatever the weights.
DINOV2_SIZES = {"dinov2-vitb14": (768, 12, 12, 3072), "dinov2-vitl14": (1024, 24, 16, 4096)}


def random_dinov2_overrides(config, root: str) -> dict:
    from transformers import Dinov2Config, Dinov2Model

    overrides = {}
    for field in ("head_encoder", "wrist_encoder"):
        name = getattr(config, field)
        if name in DINOV2_SIZES:
            hidden, layers, heads, mlp = DINOV2_SIZES[name]
            path = f"{root}/{name}"
            Dinov2Model(Dinov2Config(hidden_size=hidden, num_hidden_layers=layers, num_attention_heads=heads,
                                     intermediate_size=mlp, image_size=518, patch_size=14)).save_pretrained(path)
            overrides[field] = f"dinov2:{path}"
    return overrides


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--presets", nargs="+", default=["cpu", "cpu-trainable"])
    parser.add_argument("--chunks", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--bf16", action="store_true", help="run the model in bfloat16 (GPUs)")
    parser.add_argument("--random-dinov2", action="store_true", help="random DINOv2 of the released sizes")
    parser.add_argument("--batch-sizes", nargs="+", type=int, default=[1],
                        help="chunks per policy call: the per-chunk time at B > 1 over B = 1 is the most that "
                             "dynamic batching can gain on this device")
    parser.add_argument("--inference-steps", nargs="+", type=int, default=[0],
                        help="DDIM steps per chunk, each timed in turn (0: the preset's)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, device {args.device}")
    tmp = tempfile.mkdtemp(prefix="bench_dinov2_")
    for name, steps in ((n, k) for n in args.presets for k in args.inference_steps):
        config = preset(name, **({"inference_steps": steps} if steps else {}))
        if args.random_dinov2:
            config = config.replace(**random_dinov2_overrides(config, tmp))
        policy = DiffusionPolicy.from_config(config, device=args.device)
        if args.bf16:
            policy.model.to(torch.bfloat16)
            for enc in policy._frozen.values():
                enc.to(torch.bfloat16)
        w, h = policy.info().image_sizes["head"]
        params = policy.model.trainable_parameters() / 1e6
        per_chunk: dict[int, float] = {}
        for size in args.batch_sizes:
            batch = PolicyBatch(head=rng.integers(0, 255, (size, h, w, 3), dtype=np.uint8),
                                wrist=rng.integers(0, 255, (size, h, w, 3), dtype=np.uint8),
                                state=np.zeros((size, policy.config.state_dim)), mask=np.zeros((size, h, w), bool),
                                seeds=list(range(size)))
            batch.mask[:, h // 3: h // 2, w // 3: w // 2] = True
            totals, parts = [], {"preprocess": [], "features": [], "inference": []}
            for i in range(args.warmup + args.chunks):
                t0 = time.perf_counter()
                _, timing = policy.predict(batch)
                if args.device.startswith("cuda"):
                    torch.cuda.synchronize()
                if i >= args.warmup:
                    totals.append(1e3 * (time.perf_counter() - t0))
                    for k in parts:
                        parts[k].append(timing[k])
            per_chunk[size] = percentile(totals, 50) / size
            breakdown = ", ".join(f"{k} {statistics.median(v):.1f}" for k, v in parts.items())
            gain = f"; {per_chunk[size]:.1f} ms per chunk, {per_chunk[args.batch_sizes[0]] / per_chunk[size]:.2f}× " \
                   f"batch {args.batch_sizes[0]}'s throughput" if len(args.batch_sizes) > 1 else ""
            print(f"{name:14s} {params:6.1f}M trainable  {config.inference_steps:2d} steps  batch {size}: p50 {percentile(totals, 50):7.1f} ms  "
                  f"p99 {percentile(totals, 99):7.1f} ms  (median ms: {breakdown}; {args.chunks} calls){gain}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
