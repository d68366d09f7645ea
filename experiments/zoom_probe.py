"""Does object-centric (zoomed) NCF learn on this CPU? A learning curve per setting.

Trains :class:`ncf.models.zoom_field.ZoomNCF` on zoomed crops of a BOP split (cached query
points, dynamic zoom-in) and logs, against training views seen and seconds, the validation
coordinate error (near-surface points, symmetry-aware, mm), the SDF error, and the pose recall
(MSSD < 0.1 d) of the whole method on GT zooms of held-out images. One CSV per run.

    .venv/bin/python experiments/zoom_probe.py --data outputs/demo_training/data \
        --obj-ids 1 --out outputs/zoom_probe/base --views 200000
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from safetensors.torch import load_file, save_file

from ncf.config import EncoderConfig, FieldConfig, LossConfig
from ncf.datasets.zoom import Jitter, ZoomInstances, ZoomSampleConfig, collate_zoom
from ncf.eval.metrics import mssd
from ncf.geometry.mesh import coordinate_normalization
from ncf.geometry.ransac import kabsch_ransac
from ncf.geometry.symmetry import symmetry_transforms
from ncf.models.losses import ncf_loss
from ncf.models.zoom_field import ZoomNCF

ENCODERS = {
    "tiny": EncoderConfig(stem_channels=16, channels=32, stacks=1, depth=1, norm_groups=8),
    "mid": EncoderConfig(stem_channels=32, channels=64, stacks=1, depth=2, norm_groups=8),
    "mid2": EncoderConfig(stem_channels=32, channels=64, stacks=2, depth=2, norm_groups=8),
    "big": EncoderConfig(stem_channels=32, channels=128, stacks=1, depth=2, norm_groups=16),
}
FIELDS = {
    "tiny": FieldConfig(hidden=(64, 64, 32, 32)),
    "mid": FieldConfig(hidden=(128, 128, 64, 64)),
    "mid2": FieldConfig(hidden=(128, 128, 64, 64)),
    "big": FieldConfig(hidden=(256, 128, 64, 64)),
}


class Targets:
    """Per-object symmetric, normalised targets for a batch with mixed objects."""

    def __init__(self, dataset: ZoomInstances) -> None:
        infos = dataset.dataset.models_info("models")
        syms = [symmetry_transforms(infos[o.obj_id]) for o in dataset.objects]
        S = max(len(r) for r, _ in syms)
        pad = lambda a: np.concatenate([a, np.repeat(a[:1], S - len(a), 0)])  # noqa: E731
        self.R = torch.tensor(np.stack([pad(r) for r, _ in syms]), dtype=torch.float32)
        self.t = torch.tensor(np.stack([pad(t) for _, t in syms]), dtype=torch.float32)
        norms = [coordinate_normalization(o.mesh.vertices) for o in dataset.objects]
        self.centre = torch.tensor(np.stack([c for c, _ in norms]), dtype=torch.float32)
        self.half = torch.tensor(np.stack([h for _, h in norms]), dtype=torch.float32)
        self.syms = syms

    def __call__(self, coords_mm: torch.Tensor, obj: torch.Tensor) -> torch.Tensor:
        shifted = coords_mm[:, None] - self.t[obj][:, :, None, :]  # (B, S, N, 3)
        sym = shifted @ self.R[obj]
        return (sym - self.centre[obj][:, None, None]) / self.half[obj][:, None, None]


def loss_of(model, batch, targets, loss_cfg, bf16: bool):
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        outs = model(batch.image, batch.uv, batch.depth, batch.scale, batch.obj)
    for o in outs:
        o.sdf, o.coords = o.sdf.float(), o.coords.float()
    return ncf_loss(outs, batch.sdf, targets(batch.coords_mm, batch.obj), loss_cfg)


@torch.no_grad()
def coordinate_errors(model, val: ZoomInstances, targets: Targets, loss_cfg, count: int):
    model.eval()
    coord, sdf = [], []
    for start in range(0, count, 16):
        batch = collate_zoom([val[(0, i)] for i in range(start, min(start + 16, count))])
        out = model(batch.image, batch.uv, batch.depth, batch.scale, batch.obj)[-1]
        half, centre = targets.half[batch.obj][:, None], targets.centre[batch.obj][:, None]
        pred = out.coords * half + centre
        sym = targets(batch.coords_mm, batch.obj) * half[:, None] + centre[:, None]
        near = batch.sdf.abs() < loss_cfg.sdf_clamp
        dist = (pred[:, None] - sym).norm(dim=-1)
        per = (dist * near[:, None]).sum(-1) / near.sum(-1).clamp_min(1)[:, None]
        coord += per.min(1).values.tolist()
        c = loss_cfg.sdf_clamp
        sdf += (out.sdf.clamp(-c, c) - batch.sdf.clamp(-c, c)).abs().mean(-1).tolist()
    model.train()
    return float(np.mean(coord)), float(np.mean(sdf))


@torch.no_grad()
def pose_recall(model, val: ZoomInstances, targets: Targets, loss_cfg, count: int,
                depth_extent: float = 1.5, cells: float = 16.0):
    """Share of ``count`` held-out instances whose pose (GT zoom, dense grid, Kabsch-RANSAC)
    has MSSD < 0.1 d; also the median MSSD / d."""
    model.eval()
    hits, rel = [], []
    for index in range(min(count, len(val))):
        example = val.examples[index]
        k = val.obj_index[example.gt.obj_id]
        obj = val.objects[k]
        zoom = val.gt_zoom(index)
        rgb = cv2.warpPerspective(val.source_rgb(index), zoom.homography(example.K),
                                  (zoom.size, zoom.size), flags=cv2.INTER_LINEAR)
        image = torch.from_numpy(rgb.astype(np.float32).transpose(2, 0, 1) / 127.5 - 1)[None]
        maps = model.encoder(image)[-1]
        pts = zoom.query_grid(depth_extent, 2 * obj.radius / cells).astype(np.float64)
        uv = pts[:, :2] / pts[:, 2:] * zoom.K[0, 0] + zoom.size / 2
        out = model.query(maps, torch.tensor(uv[None], dtype=torch.float32),
                          torch.tensor(zoom.depth_offset(pts[:, 2])[None], dtype=torch.float32),
                          torch.tensor([np.log(zoom.distance / zoom.radius)], dtype=torch.float32),
                          torch.tensor([k]))
        keep = (out.sdf[0].abs() < loss_cfg.sdf_clamp).numpy() & out.inside[0].numpy()
        y = (out.coords[0].numpy() * targets.half[k].numpy() + targets.centre[k].numpy())[keep]
        x = pts[keep]
        error = np.inf
        if len(x) >= 3:
            fit = kabsch_ransac(y.astype(np.float64), x, 200, 20.0, seed=0)
            if fit.has_pose:
                R, t = zoom.pose_to_camera(fit.R, fit.t)
                error = mssd(R, t, example.gt.cam_R_obj, example.gt.cam_t_obj,
                             obj.mesh.vertices[::4], targets.syms[k])
        d = val.dataset.models_info("models")[obj.obj_id].diameter
        hits.append(error < 0.1 * d)
        rel.append(min(error / d, 1.0))
    model.train()
    return float(np.mean(hits)), float(np.median(rel))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="train_synth")
    p.add_argument("--val-split", default="val_synth")
    p.add_argument("--obj-ids", default="1")
    p.add_argument("--out", required=True)
    p.add_argument("--net", default="mid", choices=sorted(ENCODERS))
    p.add_argument("--size", type=int, default=64)
    p.add_argument("--fill", type=float, default=0.8)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--points", type=int, default=1024)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--views", type=int, default=200_000)
    p.add_argument("--warmup", type=int, default=500, help="steps of linear warm-up")
    p.add_argument("--cosine", action="store_true", help="cosine decay to 0 over --views")
    p.add_argument("--shift", type=float, default=0.15)
    p.add_argument("--scale", type=float, default=0.10)
    p.add_argument("--roll", type=float, default=180.0)
    p.add_argument("--fp32", action="store_true")
    p.add_argument("--val-every", type=int, default=10_000, help="views")
    p.add_argument("--val-count", type=int, default=32)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--max-images", type=int, default=None)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "args.json").write_text(json.dumps(vars(args), indent=1))
    obj_ids = tuple(int(v) for v in args.obj_ids.split(","))
    samples = ZoomSampleConfig(per_view=args.points)
    jitter = Jitter(shift=args.shift, scale=args.scale, roll_deg=args.roll)
    began = time.perf_counter()
    train = ZoomInstances(args.data, args.split, obj_ids, args.size, args.fill, samples, jitter)
    val = ZoomInstances(args.data, args.val_split, obj_ids, args.size, args.fill, samples,
                        jitter, augment_images=False, seed=99)
    print(f"{len(train)} training, {len(val)} held-out instances; cache built in "
          f"{time.perf_counter() - began:.0f} s", flush=True)
    torch.manual_seed(0)
    loss_cfg = LossConfig()
    model = ZoomNCF(ENCODERS[args.net], FIELDS[args.net], loss_cfg, args.size, len(obj_ids))
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    total_steps = args.views // args.batch

    def lr_at(step: int) -> float:
        warm = min(1.0, (step + 1) / max(args.warmup, 1))
        decay = 0.5 * (1 + np.cos(np.pi * min(step / total_steps, 1.0))) if args.cosine else 1.0
        return args.lr * warm * decay

    targets = Targets(train)
    state_path = out / "state.safetensors"
    step = 0
    if state_path.is_file():
        tensors = load_file(str(state_path))
        model.load_state_dict({k[6:]: v for k, v in tensors.items() if k.startswith("model.")})
        step = int(tensors["step"])
        opt_state = opt.state_dict()
        state: dict = {}
        for key, value in tensors.items():
            if key.startswith("opt."):
                _, i, name = key.split(".", 2)
                state.setdefault(int(i), {})[name] = value
        opt_state["state"] = state
        opt.load_state_dict(opt_state)
        print(f"resumed at step {step}", flush=True)
    curve = out / "curve.csv"
    if not curve.is_file():
        curve.write_text("step,views,seconds,loss,coord_mm,sdf_mm,pose_recall,median_mssd_d,views_per_s\n")
    rng = np.random.default_rng(1234)
    train_seconds, window, losses = 0.0, time.perf_counter(), []
    val_steps = max(args.val_every // args.batch, 1)
    prior = curve.read_text().strip().splitlines()[1:]
    if prior:
        train_seconds = float(prior[-1].split(",")[2])
    while step < total_steps:
        epoch, _ = divmod(step * args.batch, len(train))
        keys = [(step, int(i)) for i in rng.integers(0, len(train), args.batch)]
        t0 = time.perf_counter()
        batch = collate_zoom([train[k] for k in keys])
        for g in opt.param_groups:
            g["lr"] = lr_at(step)
        opt.zero_grad(set_to_none=True)
        terms = loss_of(model, batch, targets, loss_cfg, not args.fp32)
        terms.total.backward()
        opt.step()
        train_seconds += time.perf_counter() - t0
        losses.append(float(terms.total))
        step += 1
        if step % val_steps == 0 or step == total_steps:
            views_per_s = val_steps * args.batch / (time.perf_counter() - window)
            coord, sdf = coordinate_errors(model, val, targets, loss_cfg, args.val_count)
            recall, med = pose_recall(model, val, targets, loss_cfg, args.val_count)
            with curve.open("a") as f:
                f.write(f"{step},{step * args.batch},{train_seconds:.1f},{np.mean(losses):.5f},"
                        f"{coord:.2f},{sdf:.3f},{recall:.3f},{med:.3f},{views_per_s:.1f}\n")
            print(f"step {step} views {step * args.batch} {train_seconds:.0f}s loss "
                  f"{np.mean(losses):.4f} coord {coord:.2f} mm sdf {sdf:.2f} recall {recall:.2f} "
                  f"med mssd/d {med:.3f} ({views_per_s:.0f} views/s)", flush=True)
            losses = []
            tensors = {"step": torch.tensor(step)}
            tensors.update({f"model.{k}": v.contiguous() for k, v in model.state_dict().items()})
            for i, st in opt.state_dict()["state"].items():
                for name, value in st.items():
                    tensors[f"opt.{i}.{name}"] = torch.as_tensor(value).contiguous()
            save_file(tensors, str(state_path) + ".tmp")
            Path(str(state_path) + ".tmp").replace(state_path)
            window = time.perf_counter()


if __name__ == "__main__":
    main()
