#!/usr/bin/env python3
"""PyTorch statement of kinegrad's keypoint autoencoder, the reference that bench_nn is compared with.

The same network as include/kinegrad/nn/keypoint_networks.hpp (video_structure's vision.py
layout), the same losses as keypoint_autoencoder.hpp and the same optimiser (Adam, lr 1e-3):

  keypoint encoder:   [image, x, y] -> conv3x3 F, 2 x conv3x3 F, per level conv3x3 stride 2 (2x channels)
                      and 2 x conv3x3 -> conv1x1 K + softplus (heat maps) -> (x, y, intensity)
  appearance encoder: the same convolutions on the reference image alone
  decoder:            [gauss(target kp), features, gauss(reference kp), x, y] -> conv1x1 F 2^L, per level
                      bilinear x2 (align corners), channels / 2, 2 x conv3x3 -> conv1x1 C, + reference
  loss:               sum of squares / n + 0.01 sum|heat| / 2n + 0.1 temporal separation (sigma 0.1)
                      + 1e-5 sum ||kernel||^2

Leaky ReLU slope 0.2, Gaussian width 1.5 heat-map pixels, float32, channels-last (PyTorch's fastest
CPU layout on this machine). One difference that does not change the cost: the stride-2
convolutions pad one pixel on every side (PyTorch's padding=1) where kinegrad pads as TensorFlow's
'same' (none before, one after); the output sizes and the FLOPs are the same.

Prints one JSON object: parameters, training images/s (batch 16, pair mode) and the keypoint
inference time of one image, each the best of several timed rounds. Run it with glibc told to keep
freed memory (MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=...), as scripts/bench_nn_vs_torch.sh does:
without that, page faults of the re-allocated activations halve PyTorch's speed.

Usage: torch_reference.py [--threads N] [--batch 16] [--min-time 3] [--rounds 3]
"""
import argparse
import json
import math
import sys
import time

import torch
import torch.nn as tnn
import torch.nn.functional as F

SIZE, CHANNELS, K, FILTERS, FEATURE_MAP, LAYERS_PER_SCALE = 64, 4, 3, 32, 16, 2
SLOPE, SIGMA, SPARSITY, SEPARATION, SEPARATION_SIGMA, DECAY = 0.2, 1.5, 0.01, 0.1, 0.1, 1e-5
EPS = 1e-6


def grid(n, start, end):
    # Pixel centres from start to end inclusive (kinegrad's gridCoordinate).
    return torch.linspace(start, end, n)


def coord_channels(n, h, w):
    x = grid(w, -1.0, 1.0).view(1, 1, 1, w).expand(n, 1, h, w)
    y = grid(h, 1.0, -1.0).view(1, 1, h, 1).expand(n, 1, h, w)
    return torch.cat([x, y], 1)


def add_coords(t):
    n, _, h, w = t.shape
    return torch.cat([t, coord_channels(n, h, w).contiguous(memory_format=torch.channels_last)], 1)


class Conv(tnn.Module):
    def __init__(self, cin, cout, k=3, stride=1, act="leaky"):
        super().__init__()
        self.conv = tnn.Conv2d(cin, cout, k, stride=stride, padding=k // 2)
        tnn.init.kaiming_uniform_(self.conv.weight, a=math.sqrt(5))
        self.act = act

    def forward(self, x):
        y = self.conv(x)
        if self.act == "leaky":
            return F.leaky_relu(y, SLOPE)
        if self.act == "softplus":
            return F.softplus(y)
        return y


def image_encoder(cin):
    layers, ch = [Conv(cin, FILTERS)], FILTERS
    layers += [Conv(ch, ch) for _ in range(LAYERS_PER_SCALE)]
    size = SIZE
    while size > FEATURE_MAP:
        layers.append(Conv(ch, 2 * ch, stride=2))
        ch, size = 2 * ch, size // 2
        layers += [Conv(ch, ch) for _ in range(LAYERS_PER_SCALE)]
    return tnn.Sequential(*layers), ch


def heatmaps_to_keypoints(maps):
    n, k, h, w = maps.shape
    gx = grid(w, -1.0, 1.0).view(1, 1, 1, w)
    gy = grid(h, 1.0, -1.0).view(1, 1, h, 1)
    s = maps.sum((2, 3))
    x = (maps * gx).sum((2, 3)) / (s + EPS)
    y = (maps * gy).sum((2, 3)) / (s + EPS)
    mean = s / (h * w)
    intensity = mean / (EPS + mean.max(1, keepdim=True).values)
    return torch.stack([x, y, intensity], 2)  # [n, K, 3]


def gaussian_maps(kp, size):
    gx = grid(size, -1.0, 1.0).view(1, 1, 1, size)
    gy = grid(size, 1.0, -1.0).view(1, 1, size, 1)
    width = 2.0 * (SIGMA / size) ** 2  # video_structure's convention, as keypoint_ops.hpp
    x, y, intensity = (kp[:, :, i].unsqueeze(-1).unsqueeze(-1) for i in range(3))
    return intensity * torch.exp(-((gx - x) ** 2 + (gy - y) ** 2) / width)


def separation_loss(reference, target):
    traj = torch.stack([reference[:, :, :2], target[:, :, :2]], 1)  # [n, T=2, K, 2]
    u = traj - traj.mean(1, keepdim=True)
    d = ((u.unsqueeze(3) - u.unsqueeze(2)) ** 2).sum(-1).mean(1)  # [n, K, K]
    e = torch.exp(-d / (2 * SEPARATION_SIGMA ** 2))
    off = 1.0 - torch.eye(K)
    return SEPARATION * (e * off).sum() / (reference.shape[0] * K * (K - 1))


class Autoencoder(tnn.Module):
    def __init__(self):
        super().__init__()
        self.keypoint_encoder, ch = image_encoder(CHANNELS + 2)
        self.heat = Conv(ch, K, k=1, act="softplus")
        self.appearance_encoder, _ = image_encoder(CHANNELS)
        layers = [Conv(2 * K + ch + 2, ch, k=1)]
        size, prev = FEATURE_MAP, ch
        while size < SIZE:
            layers.append(tnn.Upsample(scale_factor=2, mode="bilinear", align_corners=True))
            ch, size = max(1, ch // 2), 2 * size
            for _ in range(LAYERS_PER_SCALE):
                layers.append(Conv(prev, ch))
                prev = ch
        layers.append(Conv(prev, CHANNELS, k=1, act=None))
        self.decoder = tnn.Sequential(*layers)

    def keypoints(self, images):
        heat = self.heat(self.keypoint_encoder(add_coords(images)))
        return heatmaps_to_keypoints(heat), heat

    def loss(self, target, reference):
        n = target.shape[0]
        kp, heat = self.keypoints(torch.cat([target, reference], 0))
        kp_t, kp_r = kp[:n], kp[n:]
        features = self.appearance_encoder(reference)
        joined = torch.cat([gaussian_maps(kp_t, FEATURE_MAP), features, gaussian_maps(kp_r, FEATURE_MAP)], 1)
        recon = self.decoder(add_coords(joined.contiguous(memory_format=torch.channels_last))) + reference
        loss = ((recon - target) ** 2).sum() / n
        loss = loss + SPARSITY * heat.abs().sum() / (2 * n)
        loss = loss + separation_loss(kp_r, kp_t)
        decay = sum((m.conv.weight ** 2).sum() for m in self.modules() if isinstance(m, Conv))
        return loss + DECAY * decay


def best_rate(fn, min_time, rounds):
    """Best (shortest) seconds per call over `rounds` rounds of at least min_time / rounds each."""
    best = float("inf")
    for _ in range(rounds):
        calls, start = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_time / rounds and calls >= 2:
                break
        best = min(best, elapsed / calls)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--min-time", type=float, default=3.0, help="seconds of timed training per measurement")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(1)
    model = Autoencoder().to(memory_format=torch.channels_last)
    params = sum(p.numel() for p in model.parameters())
    adam = torch.optim.Adam(model.parameters(), lr=1e-3)
    g = torch.Generator().manual_seed(3)
    target = torch.rand(a.batch, CHANNELS, SIZE, SIZE, generator=g).contiguous(memory_format=torch.channels_last)
    reference = torch.rand(a.batch, CHANNELS, SIZE, SIZE, generator=g).contiguous(memory_format=torch.channels_last)

    def step():
        adam.zero_grad(set_to_none=False)
        model.loss(target, reference).backward()
        adam.step()

    for _ in range(3):
        step()  # warm-up: oneDNN primitives, allocator
    train_s = best_rate(step, a.min_time, a.rounds)

    image = torch.rand(1, CHANNELS, SIZE, SIZE, generator=g).contiguous(memory_format=torch.channels_last)
    with torch.inference_mode():
        for _ in range(10):
            model.keypoints(image)
        infer_s = best_rate(lambda: model.keypoints(image), 1.0, a.rounds)

    json.dump({"torch": torch.__version__, "threads": a.threads, "batch": a.batch, "params": params,
               "train_images_per_s": a.batch / train_s, "inference_ms": 1e3 * infer_s}, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
