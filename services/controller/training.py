"""Training the controller on demonstrations (paper Appendix A): ε-prediction MSE with Immiscible noise.

AdamW (lr 1e-4, wd 1e-4, betas 0.95/0.999), cosine schedule with linear warm-up, optional bf16 autocast,
gradient clipping, optional EMA, validation loss on held-out episodes, checkpoints every N steps (resume
continues from the last one exactly: batches and noise of step s are drawn from generators seeded by
(seed, s, rank), so no RNG state needs saving), and multi-process DDP under `torchrun` (gloo on CPU, NCCL on
GPUs), each rank drawing its own batches. Every batch comes from the feature cache: frozen encoders' tokens,
and for trainable encoders their resized frames, colour-jittered at each draw.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from diffusers.optimization import get_cosine_schedule_with_warmup
from diffusers.training_utils import compute_snr
from tqdm import tqdm

from dexgrasp_client.errors import FailedPrecondition, InvalidArgument

from . import checkpoint as ckpt
from .augment import ColorJitter, LightJitter, MaskPerturbation
from .data import LowDim, action_windows, fingerprint, grasp_balance, open_dataset, split_episodes
from .diffusion import immiscible_noise, make_scheduler
from .feature_cache import FeatureCache
from .model import ControllerModel
from .policy import build_model
from .presets import ADDABLE_FIELDS, INFERENCE_FIELDS, ControllerConfig, preset
from .table_covers import TableCovers
from services.features.encoders import Encoder, build_encoder

log = logging.getLogger("dexgrasp.train")
LAST = "last"  # checkpoint with training state, replaced every `checkpoint_every` steps
FINAL = "final"  # the model to ship (EMA weights when EMA is on)
LOG_FILE = "train_log.jsonl"


@dataclass
class TrainOptions:
    preset: str
    data: str | tuple[str, ...]  # a dataset directory, or several trained on as one
    out: str
    steps: int = 20000
    batch_size: int = 48  # per process
    lr: float = 1e-4
    weight_decay: float = 1e-4
    beta1: float = 0.95
    beta2: float = 0.999
    warmup_steps: int = 2000
    grad_clip: float = 1.0
    ema_decay: float = 0.0  # 0: no EMA
    seed: int = 42
    val_fraction: float = 0.05
    val_every: int = 500
    val_samples: int = 256
    checkpoint_every: int = 500
    precision: str = "auto"  # "bf16", "fp32", "auto" (bf16 on CUDA, fp32 on CPU)
    cache_dir: str = ""  # default: <out>/feature_cache
    aug_variants: int = 3  # cached feature variants per frame: 1 clean + (n-1) colour-jittered
    aug_seed: int | None = None  # draws the cached variants' jitter, covers and lights (None: `seed`)
    immiscible: bool = True
    loss_weighting: str = "uniform"  # or "truncated-snr": see timestep_weights
    loss_weight_cap: float = 20.0
    device: str = "cpu"
    threads: int = 0
    progress: bool = True
    stop_after: int = 0  # stop (with a checkpoint) after this many steps of this invocation; 0: run to `steps`
    overrides: str = ""  # JSON object of ControllerConfig fields to override (e.g. '{"horizon": 32}')
    init_from: str = ""  # checkpoint whose weights and normalizer the run starts from (fine-tuning)
    episodes: int = 0  # train on the dataset's first N episodes (0: all), e.g. the part an earlier run had
    table_covers: float = 0.0  # share of the jittered cache variants laid with another table cover (0: off)
    light_jitter: float = 0.0  # share of the jittered cache variants shown under another light (0: off)
    mask_perturbation: float = 0.0  # share of the training samples whose mask gets a tracker's errors (0: off)
    balance_grasps: bool = False  # every grasp kind (top, side) gives the same share of the samples


# --------------------------------------------------------------------------------------------- processes
@dataclass(frozen=True)
class Process:
    rank: int
    world: int
    device: torch.device

    @property
    def main(self) -> bool:
        return self.rank == 0


def _setup_process(device: str) -> Process:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        backend = "nccl" if device.startswith("cuda") else "gloo"
        dist.init_process_group(backend)
    rank = dist.get_rank() if dist.is_initialized() else 0
    if device.startswith("cuda") and world > 1:
        device = f"cuda:{int(os.environ.get('LOCAL_RANK', rank))}"
    return Process(rank, world, torch.device(device))


def _all_mean(value: float, proc: Process) -> float:
    if proc.world == 1:
        return value
    t = torch.tensor([value], dtype=torch.float64)
    dist.all_reduce(t)
    return float(t.item()) / proc.world


# ------------------------------------------------------------------------------------------------ batches
class BatchSource:
    """Draws training/validation batches from the cache: frozen encoders' tokens, trainable encoders' pixels
    (colour-jittered here when augmenting)."""

    def __init__(self, model: ControllerModel, episodes: list[int], low: LowDim, cache: FeatureCache,
                 mask_perturbation: MaskPerturbation | None = None,
                 episode_weights: np.ndarray | None = None) -> None:
        self.model, self.episodes, self.low = model, episodes, low
        self.index = low.index()
        self.row_p = None
        if episode_weights is not None:
            w = np.asarray(episode_weights, dtype=np.float64)[self.index[:, 0]]
            self.row_p = w / w.sum()
        self.windows = [action_windows(a, model.config.horizon) for a in low.actions]
        self.cached = cache.open(episodes)
        self.jitter = ColorJitter()
        self.mask_perturbation = mask_perturbation

    def __len__(self) -> int:
        return len(self.index)

    def rows(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """(count, 2) of (position in `episodes`, t): uniform over steps, or by the episode weights."""
        return self.index[rng.integers(0, len(self.index), count) if self.row_p is None
                          else rng.choice(len(self.index), count, p=self.row_p)]

    def draw(self, rng: np.random.Generator, count: int, augment: bool) -> dict[str, torch.Tensor]:
        rows = self.rows(rng, count)
        pos, steps = rows[:, 0], rows[:, 1]
        out = {"state": torch.from_numpy(np.stack([self.low.states[p][t] for p, t in zip(pos, steps)])),
               "actions": torch.from_numpy(np.stack([self.windows[p][t] for p, t in zip(pos, steps)]))}
        variants = (rng.integers(0, self.cached.variants, count) if augment
                    else np.zeros(count, dtype=np.int64))
        jitter = augment and bool(self.cached.pixel_cameras)
        # Drawn only when used, so frozen-encoder runs draw exactly the batches they always did.
        generator = torch.Generator().manual_seed(int(rng.integers(1 << 31))) if jitter else None
        for cam in ("head", "wrist"):
            x = self.cached.gather(cam, pos, steps, variants).float()
            if jitter and cam in self.cached.pixel_cameras:
                x = self.jitter(x, generator)
            out[cam] = x
        out["mask"] = self.cached.gather_masks(pos, steps)
        if augment and self.mask_perturbation is not None:
            masks = torch.Generator().manual_seed(int(rng.integers(1 << 31)))
            out["mask"] = self.mask_perturbation(out["mask"], masks)
        return out


def _tokens(model: ControllerModel, camera: str, x: torch.Tensor) -> torch.Tensor:
    """The cache holds frozen encoders' tokens already; trainable encoders encode their pixels here."""
    trainable = model.head_encoder if camera == "head" else model.wrist_encoder
    return x if trainable is None else trainable(x)


LOSS_WEIGHTINGS = ("uniform", "truncated-snr")


def timestep_weights(scheduler, weighting: str, cap: float) -> torch.Tensor:
    """Per diffusion step weight of the ε-MSE, mean 1 over the steps.

    `uniform` is the paper's loss. At high noise an ε error says little about the action chunk (x̂0 error =
    ε error / √SNR), so with uniform weights the network learns late what the observation implies for the
    chunk, and DDIM's first steps commit to an average chunk that the later steps only polish (measured on
    the first sim checkpoint: the observation changed the chain's result by 20 %). `truncated-snr` weighs
    the ε-MSE by max(1, 1/SNR) capped at `cap` — the x0 loss at high noise, the ε loss at low noise
    (Salimans & Ho 2022's truncated SNR weighting, expressed for ε-prediction); the network still predicts
    noise and sampling is unchanged."""
    if weighting not in LOSS_WEIGHTINGS:
        raise InvalidArgument(f"loss weighting {weighting!r}: use one of {list(LOSS_WEIGHTINGS)}")
    steps = torch.arange(scheduler.config.num_train_timesteps)
    if weighting == "uniform":
        return torch.ones(len(steps))
    if cap < 1:
        raise InvalidArgument(f"loss weight cap must be >= 1, got {cap}")
    w = (1.0 / compute_snr(scheduler, steps)).clamp(min=1.0, max=cap)
    return w / w.mean()


def diffusion_loss(model: ControllerModel, batch: dict[str, torch.Tensor], normalizer, scheduler,
                   generator: torch.Generator, immiscible: bool, device: torch.device,
                   weights: torch.Tensor | None = None) -> torch.Tensor:
    b = {k: v.to(device) for k, v in batch.items()}
    x0 = normalizer.encode_actions(b["actions"], b["state"])
    state = normalizer.state.normalise(b["state"])
    head = _tokens(model, "head", b["head"])
    wrist = _tokens(model, "wrist", b["wrist"])
    observation = model.observation(head, wrist, b["mask"], state)
    noise = torch.randn(x0.shape, generator=generator).to(device)
    if immiscible:
        noise = immiscible_noise(x0, noise)
    t = torch.randint(0, scheduler.config.num_train_timesteps, (x0.shape[0],), generator=generator).to(device)
    noisy = scheduler.add_noise(x0, noise, t)
    target = noise if scheduler.config.prediction_type == "epsilon" else scheduler.get_velocity(x0, noise, t)
    per_sample = (model.dit(noisy, t, observation).float() - target.float()).pow(2).mean(dim=(1, 2))
    return per_sample.mean() if weights is None else (per_sample * weights.to(device)[t]).mean()


# ---------------------------------------------------------------------------------------------------- EMA
class EMA:
    """Exponential moving average of the trainable weights, warm-up min(decay, (1 + n) / (10 + n))."""

    def __init__(self, model: torch.nn.Module, decay: float) -> None:
        self.decay = decay
        self.shadow = {k: v.detach().clone().float() for k, v in model.state_dict().items()}
        self.updates = 0

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        self.updates += 1
        d = min(self.decay, (1 + self.updates) / (10 + self.updates))
        for k, v in model.state_dict().items():
            if v.dtype.is_floating_point:
                self.shadow[k].mul_(d).add_(v.detach().float(), alpha=1 - d)
            else:
                self.shadow[k].copy_(v)


# ------------------------------------------------------------------------------------------------ training
def _config(opts: TrainOptions) -> ControllerConfig:
    overrides = json.loads(opts.overrides) if opts.overrides else {}
    if not isinstance(overrides, dict):
        raise InvalidArgument(f"overrides must be a JSON object, got {opts.overrides!r}")
    return preset(opts.preset, **overrides)


def train(opts: TrainOptions) -> dict[str, Any]:
    """Train (or resume) into `opts.out`; returns a summary of the run."""
    proc = _setup_process(opts.device)
    if opts.threads:
        torch.set_num_threads(opts.threads)
    out = Path(opts.out)
    config = _config(opts)
    dataset = open_dataset(opts.data, opts.episodes or None)
    train_eps, val_eps = split_episodes(len(dataset), opts.val_fraction, opts.seed)
    low = LowDim.load(dataset, train_eps)
    torch.manual_seed(opts.seed)
    model = build_model(config).to(proc.device)
    normalizer = low.fit_normalizer(config.horizon, config.action_frame)
    if opts.init_from:
        normalizer = _init_from(Path(opts.init_from), model, config)
    precision = opts.precision if opts.precision != "auto" else ("bf16" if proc.device.type == "cuda" else "fp32")
    if precision not in ("bf16", "fp32"):
        raise InvalidArgument(f"precision {opts.precision!r}: use bf16, fp32 or auto")

    encoders: dict[str, Encoder] = {}
    for cam, spec in (("head", model.head_spec), ("wrist", model.wrist_spec)):
        trainable = model.head_encoder if cam == "head" else model.wrist_encoder
        same = next((e for e in encoders.values() if e.spec == spec and not spec.trainable), None)
        encoders[cam] = trainable or same or build_encoder(spec.encoder_id, input_size=spec.input_size)
    covers = TableCovers(share=opts.table_covers) if opts.table_covers else None
    light = LightJitter(share=opts.light_jitter) if opts.light_jitter else None
    if (covers or light) and opts.aug_variants < 2:
        raise InvalidArgument("--table-covers and --light-jitter change the augmented cache variants: give "
                              "--aug-variants ≥ 2")
    try:
        cache = FeatureCache(opts.cache_dir or out / "feature_cache", dataset, encoders,
                             variants=opts.aug_variants, seed=opts.seed if opts.aug_seed is None else opts.aug_seed,
                             covers=covers, light=light)
    except ValueError as exc:
        raise InvalidArgument(str(exc)) from None
    if proc.main:
        cache.build(train_eps + val_eps, progress=opts.progress)
    if proc.world > 1:
        dist.barrier()
    try:
        perturbation = MaskPerturbation(share=opts.mask_perturbation) if opts.mask_perturbation else None
    except ValueError as exc:
        raise InvalidArgument(str(exc)) from None
    weights = grasp_balance(dataset, train_eps) if opts.balance_grasps else None
    source = BatchSource(model, train_eps, low, cache, perturbation, weights)
    val_source = BatchSource(model, val_eps, LowDim.load(dataset, val_eps), cache) if val_eps else None

    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=opts.lr, weight_decay=opts.weight_decay, betas=(opts.beta1, opts.beta2))
    lr_schedule = get_cosine_schedule_with_warmup(optimizer, opts.warmup_steps, opts.steps)
    ema = EMA(model, opts.ema_decay) if opts.ema_decay > 0 else None
    scheduler = make_scheduler(config)
    start = 0
    resumed = ckpt.read_train_state(out / LAST) if (out / LAST).is_dir() else None
    paths = [opts.data] if isinstance(opts.data, (str, Path)) else list(opts.data)
    resolved = [str(Path(p).resolve()) for p in paths]
    meta_common = {"fingerprint": fingerprint(dataset), "path": resolved[0] if len(resolved) == 1 else resolved,
                   "episodes": len(dataset), "train_episodes": len(train_eps), "val_episodes": val_eps}
    if resumed is not None:
        start = _restore(out / LAST, resumed, model, optimizer, lr_schedule, ema, config, meta_common, opts)
        if proc.main:
            log.info(f"resuming {out / LAST} at step {start}")
    loss_weights = timestep_weights(scheduler, opts.loss_weighting, opts.loss_weight_cap)
    loss_module: torch.nn.Module = LossModule(model, normalizer, scheduler, opts.immiscible, proc.device,
                                              loss_weights)
    if proc.world > 1:
        loss_module = torch.nn.parallel.DistributedDataParallel(loss_module)

    def save(name: str, step: int, loss: float, with_state: bool) -> None:
        weights = ema.shadow if (ema is not None and name == FINAL) else model.state_dict()
        meta = ckpt.CheckpointMeta(
            config=config, normalizer=normalizer, camera_sizes=dataset.camera_sizes,
            joint_names=list(dataset.joint_names), model_id=f"{config.preset}-{meta_common['fingerprint'][:8]}-s{step}",
            dataset=meta_common, training={"step": step, "loss": loss, "weights": "ema" if ema and name == FINAL
                                           else "raw", "options": asdict(opts), "world": proc.world,
                                           "precision": precision})
        tensors, train_meta = None, None
        if with_state:
            tensors, opt_meta = ckpt.flatten_optimizer(optimizer.state_dict())
            tensors = {f"optimizer.{k}": v for k, v in tensors.items()}
            if ema is not None:
                tensors.update({f"ema.{k}": v for k, v in ema.shadow.items()})
            train_meta = {"step": step, "optimizer": opt_meta, "lr_last_epoch": lr_schedule.last_epoch,
                          "ema_updates": ema.updates if ema else 0, "config": config.to_json(),
                          "fingerprint": meta_common["fingerprint"], "normalizer": normalizer.to_json()}
        ckpt.save(out / name, weights, meta, tensors, train_meta)

    out.mkdir(parents=True, exist_ok=True)
    log_file = open(out / LOG_FILE, "a") if proc.main else None
    bar = tqdm(total=opts.steps, initial=start, desc=f"train {config.preset}", unit="step",
               disable=not (opts.progress and proc.main), dynamic_ncols=True)
    autocast = torch.autocast(proc.device.type, dtype=torch.bfloat16, enabled=precision == "bf16")
    model.train()
    t_window, n_window, loss = time.perf_counter(), 0, float("nan")
    end = min(opts.steps, start + opts.stop_after) if opts.stop_after else opts.steps
    for step in range(start, end):
        rng = np.random.default_rng([opts.seed, step, proc.rank])
        generator = torch.Generator().manual_seed(int(rng.integers(1 << 62)))
        torch.manual_seed(int(rng.integers(1 << 62)))  # dropout: the global RNG, reseeded so resume is exact
        batch = source.draw(rng, opts.batch_size, augment=True)
        with autocast:
            loss_t = loss_module(batch, generator)
        optimizer.zero_grad(set_to_none=True)
        loss_t.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(params, opts.grad_clip)
        optimizer.step()
        lr_schedule.step()
        if ema is not None:
            ema.update(model)
        loss = float(loss_t.detach())
        if not math.isfinite(loss):
            raise FailedPrecondition(f"loss became {loss} at step {step}; lower the learning rate or check the data")
        n_window += opts.batch_size * proc.world
        done = step + 1
        record: dict[str, Any] = {}
        if done % 10 == 0 or done == opts.steps:
            rate = n_window / (time.perf_counter() - t_window)
            t_window, n_window = time.perf_counter(), 0
            record = {"step": done, "loss": loss, "lr": lr_schedule.get_last_lr()[0], "grad_norm": float(grad_norm),
                      "samples_per_s": rate, "epoch": done * opts.batch_size * proc.world / len(source)}
            bar.set_postfix(loss=f"{loss:.4f}", sps=f"{rate:.1f}")
        if val_source is not None and (done % opts.val_every == 0 or done == opts.steps):
            record.update(step=done, val_loss=_all_mean(validation_loss(model, val_source, normalizer, scheduler,
                                                                        opts, proc), proc))
            model.train()
        if record and log_file is not None:
            log_file.write(json.dumps(record) + "\n")
            log_file.flush()
        if proc.main and (done % opts.checkpoint_every == 0 or done == end):
            save(LAST, done, loss, with_state=True)
        bar.update(1)
    bar.close()
    if proc.main:
        if end == opts.steps:
            save(FINAL, opts.steps, loss, with_state=False)
        log_file.close()
    if proc.world > 1:
        dist.barrier()
    return {"out": str(out), "steps": end, "start": start, "loss": loss, "world": proc.world,
            "train_samples": len(source), "val_episodes": len(val_eps)}


class LossModule(torch.nn.Module):
    """The training loss as a module's forward, so that DDP (which hooks forward) can wrap it."""

    def __init__(self, model: ControllerModel, normalizer, scheduler, immiscible: bool, device: torch.device,
                 weights: torch.Tensor) -> None:
        super().__init__()
        self.model, self.normalizer, self.scheduler = model, normalizer, scheduler
        self.immiscible, self.device, self.weights = immiscible, device, weights

    def forward(self, batch: dict[str, torch.Tensor], generator: torch.Generator) -> torch.Tensor:
        return diffusion_loss(self.model, batch, self.normalizer, self.scheduler, generator, self.immiscible,
                              self.device, self.weights)


@torch.no_grad()
def validation_loss(model: ControllerModel, source: BatchSource, normalizer, scheduler, opts: TrainOptions,
                    proc: Process) -> float:
    """Mean loss on held-out episodes with fixed samples, noise and timesteps, so values are comparable: the
    plain ε-MSE whatever the training weighting."""
    model.eval()
    rng = np.random.default_rng([opts.seed, 7, proc.rank])
    generator = torch.Generator().manual_seed(opts.seed + 7)
    total, count = 0.0, 0
    while count < opts.val_samples:
        n = min(opts.batch_size, opts.val_samples - count)
        batch = source.draw(rng, n, augment=False)
        total += float(diffusion_loss(model, batch, normalizer, scheduler, generator, opts.immiscible,
                                      proc.device)) * n
        count += n
    return total / count


def _init_from(path: Path, model: ControllerModel, config: ControllerConfig):
    """Load a checkpoint's weights into `model`; returns its normalizer, which the weights were trained with (a
    normalizer refitted to the new data would shift every target they learnt)."""
    meta = ckpt.read_meta(path)
    added = tuple(f for f in ADDABLE_FIELDS if getattr(config, f) and not getattr(meta.config, f))
    if diff := ckpt.config_differences(meta.config, config, ignore=INFERENCE_FIELDS + added):
        raise FailedPrecondition(f"{path}: cannot start from it, the config differs: {'; '.join(diff)}")
    weights = ckpt.read_weights(path)
    if added:  # the config check leaves the added inputs' zero-started layers as the only tensors it lacks
        weights = {**{k: v for k, v in model.state_dict().items() if k not in weights}, **weights}
    ckpt.load_state(model, weights, str(path))
    return meta.normalizer


def _restore(path: Path, resumed, model, optimizer, lr_schedule, ema, config, meta_common, opts) -> int:
    tensors, meta = resumed
    if diff := ckpt.config_differences(ControllerConfig.from_json(meta["config"]), config, ignore=INFERENCE_FIELDS):
        raise FailedPrecondition(f"{path}: cannot resume, the config differs: {'; '.join(diff)}")
    if meta["fingerprint"] != meta_common["fingerprint"]:
        raise FailedPrecondition(f"{path}: cannot resume on another dataset (fingerprint {meta['fingerprint']} vs "
                                 f"{meta_common['fingerprint']} of {opts.data})")
    ckpt.load_state(model, ckpt.read_weights(path), str(path))
    opt_tensors = {k[len("optimizer."):]: v for k, v in tensors.items() if k.startswith("optimizer.")}
    optimizer.load_state_dict(ckpt.unflatten_optimizer(opt_tensors, meta["optimizer"]))
    lr_schedule.last_epoch = int(meta["lr_last_epoch"])
    lr_schedule._last_lr = [group["lr"] for group in optimizer.param_groups]
    if ema is not None:
        ema.shadow.update({k[len("ema."):]: v for k, v in tensors.items() if k.startswith("ema.")})
        ema.updates = int(meta["ema_updates"])
    return int(meta["step"])


def export(run_checkpoint: str | Path, dest: str | Path, *, ema: bool = True) -> Path:
    """A shippable checkpoint (weights + config only) from a training checkpoint; EMA weights when stored."""
    run_checkpoint = Path(run_checkpoint)
    meta = ckpt.read_meta(run_checkpoint)
    weights = ckpt.read_weights(run_checkpoint)
    state = ckpt.read_train_state(run_checkpoint)
    if ema and state is not None and any(k.startswith("ema.") for k in state[0]):
        weights = {k[len("ema."):]: v for k, v in state[0].items() if k.startswith("ema.")}
        meta.training = {**meta.training, "weights": "ema"}
    model = build_model(meta.config, meta.encoder_input_size)
    ckpt.load_state(model, weights, str(run_checkpoint))  # refuse to ship weights that do not load
    return ckpt.save(dest, weights, meta)


def average(checkpoints: list[str | Path], dest: str | Path, weights: list[float] | None = None) -> Path:
    """A weight-space average of checkpoints of one model (a "model soup", or WiSE-FT between a checkpoint and
    its fine-tune): every float tensor Σ wᵢ·θᵢ, the weights summing to 1 (equal when not given). Only
    checkpoints that share the config, normaliser, cameras and joints average into a model: the others refuse."""
    if len(checkpoints) < 2:
        raise InvalidArgument(f"average: give at least two checkpoints, got {len(checkpoints)}")
    weights = [1.0 / len(checkpoints)] * len(checkpoints) if weights is None else [float(w) for w in weights]
    if len(weights) != len(checkpoints) or any(w < 0 for w in weights) or not math.isclose(sum(weights), 1.0):
        raise InvalidArgument(f"average: {len(weights)} weights {weights} for {len(checkpoints)} checkpoints; "
                              "give one non-negative weight per checkpoint, summing to 1")
    metas = [ckpt.read_meta(p) for p in checkpoints]
    first = metas[0]
    for path, meta in zip(checkpoints[1:], metas[1:]):
        why = ckpt.config_differences(first.config, meta.config, ignore=INFERENCE_FIELDS)
        if meta.normalizer.to_json() != first.normalizer.to_json():
            why.append("normaliser")
        if meta.camera_sizes != first.camera_sizes or meta.joint_names != first.joint_names:
            why.append("cameras or joints")
        if why:
            raise FailedPrecondition(f"average: {path} is not the model of {checkpoints[0]} ({'; '.join(why)}): "
                                     "only fine-tunes of one checkpoint average into a model")
    states = [ckpt.read_weights(p) for p in checkpoints]
    averaged = {k: (sum(w * s[k].double() for w, s in zip(weights, states)).to(v.dtype) if v.is_floating_point()
                    else v) for k, v in states[0].items()}
    model = build_model(first.config, first.encoder_input_size)
    ckpt.load_state(model, averaged, str(checkpoints[0]))
    parts = [{"checkpoint": str(p), "model_id": m.model_id, "weight": w} for p, m, w in zip(checkpoints, metas, weights)]
    first.model_id = "avg-" + "-".join(f"{m.model_id}x{w:g}" for m, w in zip(metas, weights))
    first.training = {"averaged": parts}
    first.dataset = {"averaged": [m.dataset for m in metas]}
    return ckpt.save(dest, averaged, first)
