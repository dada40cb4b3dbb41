"""Controller serving: per-chunk latency for one robot, and throughput of 8 robots batched vs unbatched.

Everything goes through the served path a robot uses — `ControllerClient` → gRPC on loopback → `ControllerCore`
(dynamic batching) → `DiffusionPolicy` (features + the preset's DDIM steps: 25 for `cpu`) — with random weights
of the real presets (timing does not depend on what the weights are) and 640×480 camera frames.

    python benchmarks/bench_controller.py                 # CPU preset: latency, then throughput side by side
    python benchmarks/bench_controller.py --paper-chunks 2 # also the paper preset (random DINOv2 B/14 + L/14)

Prints medians (and p99 for latency) and the batched/unbatched throughput ratio. The issue's targets on the
2-core CPU: p50 ≤ 150 ms, p99 ≤ 250 ms per chunk; throughput with 8 clients ≥ 3× unbatched.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from dexgrasp_client.controller import ControllerClient  # noqa: E402
from dexgrasp_client.types import Observation  # noqa: E402
from services.common.process import RunningService  # noqa: E402
from services.controller import service as controller_service  # noqa: E402
from services.controller.core import ControllerCore  # noqa: E402
from services.controller.policy import DiffusionPolicy  # noqa: E402
from services.controller.presets import PRESETS, preset  # noqa: E402
from sim_robot.spec import ROBOT  # noqa: E402


def _frames(policy: DiffusionPolicy, seed: int) -> tuple[Observation, np.ndarray]:
    rng = np.random.default_rng(seed)
    (hw, hh), (ww, wh) = policy.camera_sizes["head"], policy.camera_sizes["wrist"]
    obs = Observation(state=np.asarray(ROBOT.home) + rng.normal(0, 0.05, ROBOT.dof), capture_time=time.time(),
                      head=rng.integers(0, 256, (hh, hw, 3), dtype=np.uint8),
                      wrist=rng.integers(0, 256, (wh, ww, 3), dtype=np.uint8))
    mask = np.zeros((hh, hw), bool)
    mask[hh // 3: hh // 2, hw // 3: hw // 2] = True
    return obs, mask


def _serve(policy: DiffusionPolicy, torch_threads: int, **batching) -> RunningService:
    settings = controller_service.Settings(grpc_port=0, http_port=0, torch_threads=torch_threads, **batching)
    core = ControllerCore(policy, max_batch=settings.max_batch, max_wait_ms=settings.max_wait_ms,
                          queue_size=settings.queue_size,
                          worker_init=controller_service.inference_thread_setup(torch_threads))
    return RunningService(settings, controller_service.parts(core))


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


def latency(policy: DiffusionPolicy, chunks: int, torch_threads: int) -> dict[str, float]:
    running = _serve(policy, torch_threads, max_batch=1, max_wait_ms=0.0)
    client = ControllerClient(running.grpc_target)
    try:
        obs, mask = _frames(policy, 0)
        for _ in range(3):  # warm-up: allocator, first-call paths
            client.predict(obs, mask, seed=1)
        rtt, total, features, inference, preprocess = [], [], [], [], []
        for i in range(chunks):
            obs, mask = _frames(policy, i)
            t0 = time.perf_counter()
            chunk = client.predict(obs, mask, seed=i + 1)
            rtt.append((time.perf_counter() - t0) * 1e3)
            total.append(chunk.timing.total_ms)
            features.append(chunk.timing.features_ms)
            inference.append(chunk.timing.inference_ms)
            preprocess.append(chunk.timing.preprocess_ms)
    finally:
        client.close()
        running.stop()
    return {"p50_ms": statistics.median(rtt), "p99_ms": _pct(rtt, 99), "server_total_p50_ms": statistics.median(total),
            "preprocess_p50_ms": statistics.median(preprocess), "features_p50_ms": statistics.median(features),
            "denoise_p50_ms": statistics.median(inference)}


def throughput(policy: DiffusionPolicy, clients: int, seconds: float, torch_threads: int, **batching) -> dict:
    running = _serve(policy, torch_threads, **batching)
    core: ControllerCore = running.parts.extra["core"]
    stubs = [ControllerClient(running.grpc_target, timeout_s=120.0) for _ in range(clients)]
    frames = [_frames(policy, 100 + i) for i in range(clients)]
    for stub, (obs, mask) in zip(stubs, frames):
        stub.predict(obs, mask)  # connect and warm up before the clock starts
    counts = [0] * clients
    latencies: list[float] = []
    lock = threading.Lock()
    start_barrier = threading.Barrier(clients + 1)
    stop_at = [0.0]

    def robot(i: int) -> None:
        obs, mask = frames[i]
        start_barrier.wait()
        while time.perf_counter() < stop_at[0]:
            t0 = time.perf_counter()
            stubs[i].predict(obs, mask)
            with lock:
                latencies.append((time.perf_counter() - t0) * 1e3)
            counts[i] += 1

    threads = [threading.Thread(target=robot, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    before = core.stats()
    stop_at[0] = time.perf_counter() + seconds
    t0 = time.perf_counter()
    start_barrier.wait()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - t0
    after = core.stats()
    for stub in stubs:
        stub.close()
    running.stop()
    batches = after.batches - before.batches
    return {"chunks_per_s": sum(counts) / elapsed, "chunks": sum(counts),
            "mean_batch": (after.requests - before.requests) / batches if batches else 0.0,
            "latency_p50_ms": statistics.median(latencies) if latencies else float("nan")}


def _random_dinov2(directory: Path, hidden: int, layers: int, heads: int) -> str:
    from transformers import Dinov2Config, Dinov2Model

    config = Dinov2Config(hidden_size=hidden, num_hidden_layers=layers, num_attention_heads=heads,
                          patch_size=14, image_size=518)
    Dinov2Model(config).save_pretrained(directory)
    return f"dinov2:{directory}"


def paper_chunk(chunks: int) -> dict[str, float]:
    """The paper preset end to end on this machine, with random DINOv2 ViT-B/14 (head) and ViT-L/14 (wrist)."""
    with tempfile.TemporaryDirectory() as tmp:
        head = _random_dinov2(Path(tmp) / "vitb14", 768, 12, 12)
        wrist = _random_dinov2(Path(tmp) / "vitl14", 1024, 24, 16)
        config = preset("paper", head_encoder=head, wrist_encoder=wrist)
        policy = DiffusionPolicy.from_config(config)
    obs, mask = _frames(policy, 0)
    core = ControllerCore(policy, max_batch=1, max_wait_ms=0.0)
    try:
        totals, features, inference = [], [], []
        for i in range(chunks):
            chunk = core.predict(obs, mask, seed=i + 1)
            totals.append(chunk.timing.total_ms)
            features.append(chunk.timing.features_ms)
            inference.append(chunk.timing.inference_ms)
    finally:
        core.close()
    trainable = sum(p.numel() for p in policy.model.parameters() if p.requires_grad)
    return {"total_ms": statistics.median(totals), "features_ms": statistics.median(features),
            "denoise_ms": statistics.median(inference), "trainable_params_M": trainable / 1e6}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--chunks", type=int, default=40, help="chunks timed for one robot's latency")
    parser.add_argument("--clients", type=int, default=8, help="concurrent robots for the throughput run")
    parser.add_argument("--seconds", type=float, default=20.0, help="duration of each throughput run")
    parser.add_argument("--max-wait-ms", type=float, default=5.0)
    parser.add_argument("--torch-threads", type=int, default=0, help="inference thread's intra-op threads; 0: default")
    parser.add_argument("--paper-chunks", type=int, default=0, help="also time the paper preset (0: skip)")
    parser.add_argument("--skip-cpu", action="store_true", help="only the paper preset")
    args = parser.parse_args()
    if not args.skip_cpu:
        cpu_preset(args)
    if args.paper_chunks:
        paper = paper_chunk(args.paper_chunks)
        print(f"paper preset ({paper['trainable_params_M']:.0f}M trainable, DINOv2 B/14 + L/14 at 518 px), "
              f"{args.paper_chunks} chunk(s) on CPU, {torch.get_num_threads()} threads: "
              f"{paper['total_ms'] / 1e3:.1f} s per chunk (features {paper['features_ms'] / 1e3:.1f} s, denoising {paper['denoise_ms'] / 1e3:.1f} s, "
              "medians)")


def cpu_preset(args: argparse.Namespace) -> None:
    torch.manual_seed(0)
    policy = DiffusionPolicy.from_config(PRESETS["cpu"])
    threads = args.torch_threads or torch.get_num_threads()
    print(f"CPU preset, random weights, frames {policy.camera_sizes['head']} head / {policy.camera_sizes['wrist']} "
          f"wrist, {PRESETS['cpu'].inference_steps} DDIM steps, {threads} intra-op thread(s), "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")

    lat = latency(policy, args.chunks, args.torch_threads)
    print(f"latency, one robot over gRPC ({args.chunks} chunks): p50 {lat['p50_ms']:.1f} ms, p99 {lat['p99_ms']:.1f} ms"
          f"  (server: total {lat['server_total_p50_ms']:.1f}, preprocess {lat['preprocess_p50_ms']:.1f}, "
          f"features {lat['features_p50_ms']:.1f}, denoising {lat['denoise_p50_ms']:.1f} ms, medians)")

    unbatched = throughput(policy, args.clients, args.seconds, args.torch_threads, max_batch=1, max_wait_ms=0.0)
    batched = throughput(policy, args.clients, args.seconds, args.torch_threads, max_batch=args.clients,
                         max_wait_ms=args.max_wait_ms)
    for name, row in (("unbatched (max_batch=1)", unbatched), (f"batched (max_batch={args.clients}, max_wait "
                                                               f"{args.max_wait_ms:g} ms)", batched)):
        print(f"throughput, {args.clients} clients, {name}: {row['chunks_per_s']:.2f} chunks/s "
              f"({row['chunks']} chunks, mean batch {row['mean_batch']:.2f}, per-request p50 "
              f"{row['latency_p50_ms']:.0f} ms)")
    print(f"batched / unbatched throughput: {batched['chunks_per_s'] / unbatched['chunks_per_s']:.2f}×")


if __name__ == "__main__":
    main()
