#!/usr/bin/env python3
"""PyTorch twin of the networks `parallax bench train` measures.

`parallax bench train --vs-pytorch PYTHON` writes a spec file (the networks as parallax model
configs, their input shapes and outputs, batch, warm-up and timed steps, threads) and runs this
script twice with that Python: `--describe` (the parameters of every layer, compared with
parallax's own before any ratio is stated) and `--bench` (samples/s). The script builds each
network from the very model config parallax trains, so the two sides have the same layers, the
same initial scale (PyTorch's default initialisation is the one burn's default mirrors: Kaiming
uniform with gain 1/sqrt(3), biases uniform in +-1/sqrt(fan_in)), the same batch, the same
optimiser (SGD, momentum 0.9, lr 0.001, MSE) and the same deterministic data.

The stereo layers: `siamese` applies one tower (one set of weights) to both views. The views
are the two halves of the input's channels; like parallax (trainer/src/stereo/mod.rs) they are
stacked along the batch, view 1's samples first, so a tower's batch norm normalises over both
views together, and the tower's output goes back to channels, view 1 first. `correlation` is
parallax's horizontal correlation: for a shift d in min..max, a = ceil(d/2), b = floor(d/2),
out[n, d - min, y, x] = (1/C) sum_c L[n, c, y, x + a] * R[n, c, y, x - b], zero outside the map
(L = view 1's C channels, R = view 2's), computed the fast way PyTorch allows (one batched
matrix product of the two views' rows and a gather, see Correlation). `--describe` also reports the correlation of a fixed probe input, which parallax
compares with its own op, so the shift convention is checked, not assumed.

The data: value(seed, i) = murmur3 finaliser of (i * 0x9E3779B1 + seed * 0x632BE5AB) mod 2**32,
its top 24 bits / 2**24, in [0, 1). Batch k (of 4, cycled) has inputs value(1000 + 2k, .) in NCHW
order and targets value(1001 + 2k, .), mapped to [-1, 1) unless the output is a sigmoid.

Needs torch and numpy:  python3 -m venv DIR && DIR/bin/pip install torch numpy
Prints one JSON object on stdout.
"""
import argparse
import json
import sys
import time

import numpy as np

BATCHES = 4  # distinct batches, cycled through


def hashed_uniform(seed, n):
    """n values in [0, 1): the shared deterministic data (see the module docs)."""
    mask = 0xFFFFFFFF
    i = np.arange(n, dtype=np.uint64)
    h = (i * np.uint64(0x9E3779B1) + np.uint64((seed * 0x632BE5AB) & mask)) & np.uint64(mask)
    for shift, mult in ((16, 0x85EBCA6B), (13, 0xC2B2AE35)):
        h ^= h >> np.uint64(shift)
        h = (h * np.uint64(mult)) & np.uint64(mask)
    h ^= h >> np.uint64(16)
    return (h >> np.uint64(8)).astype(np.float32) / np.float32(1 << 24)


def net_batch(net, k, batch):
    """Inputs [batch, c, h, w] and targets [batch, outputs] of batch k, as float32 arrays."""
    c, h, w = net["input"]
    x = hashed_uniform(1000 + 2 * k, batch * c * h * w).reshape(batch, c, h, w)
    y = hashed_uniform(1001 + 2 * k, batch * net["outputs"]).reshape(batch, net["outputs"])
    if net["model"].get("output_activation", "linear") != "sigmoid":
        y = y * np.float32(2.0) - np.float32(1.0)
    return x, y


def activation(torch, name):
    nn = torch.nn

    class Exp(nn.Module):
        def forward(self, x):
            return torch.exp(x)

    table = {
        "relu": nn.ReLU,
        "elu": nn.ELU,
        "softplus": nn.Softplus,
        "softsign": nn.Softsign,
        "tanh": nn.Tanh,
        "sigmoid": nn.Sigmoid,
        "exponential": Exp,
        "linear": nn.Identity,
    }
    if name not in table:
        raise SystemExit(f"torch_twin: unknown activation {name!r}")
    return table[name]()


def stereo_modules(torch):
    """The siamese and correlation modules (see the module docs)."""
    nn = torch.nn

    class Siamese(nn.Module):
        def __init__(self, tower):
            super().__init__()
            self.tower = tower

        def forward(self, x):
            n, c = x.shape[0], x.shape[1] // 2
            y = self.tower(torch.cat([x[:, :c], x[:, c:]], 0))
            return torch.cat([y[:n], y[n:]], 1)

    class Correlation(nn.Module):
        """One batched matrix product per image row gives every pair of columns,
        m[x1, x2] = sum_c L[c, x1] R[c, x2]; the output gathers m[x + a, x - b] (zero where a
        column is outside the map). The fast way in PyTorch: the literal formula, a loop of one
        product and channel sum per shift, took ~25x as long for this layer's forward and
        backward (stereo preset, batch 20, measured on a loaded 2-core machine), its backward
        allocating two full-size gradients per shift."""

        def __init__(self, min_shift, max_shift):
            super().__init__()
            self.min_shift, self.max_shift = min_shift, max_shift
            self.cached = None  # (width, index, mask)

        def gather(self, w, device):
            if self.cached is None or self.cached[0] != w:
                d = np.arange(self.min_shift, self.max_shift + 1)[:, None]
                b = d // 2  # floor
                a = d - b  # ceil
                x = np.arange(w)[None, :]
                x1, x2 = x + a, x - b
                valid = (x1 >= 0) & (x1 < w) & (x2 >= 0) & (x2 < w)
                index = np.where(valid, x1 * w + x2, 0).reshape(-1)
                self.cached = (
                    w,
                    torch.from_numpy(index.astype(np.int64)),
                    torch.from_numpy(valid.reshape(-1).astype(np.float32)),
                )
            return self.cached[1].to(device), self.cached[2].to(device)

        def forward(self, x):
            n, c2, h, w = x.shape
            c = c2 // 2
            shifts = self.max_shift - self.min_shift + 1
            left = x[:, :c].permute(0, 2, 3, 1).reshape(n * h, w, c)
            right = x[:, c:].permute(0, 2, 1, 3).reshape(n * h, c, w)
            pairs = torch.bmm(left, right).reshape(n * h, w * w)
            index, mask = self.gather(w, x.device)
            out = pairs.index_select(1, index) * mask
            return out.reshape(n, h, shifts, w).permute(0, 2, 1, 3) / c

    return Siamese, Correlation


def expected_shift_module(torch):
    """parallax's `expected_shift`: the correlation's S channels with one channel appended,
    sum_s softmax(k * x)_s * s / (S - 1), k one learned scalar starting at 10."""
    nn = torch.nn

    class ExpectedShift(nn.Module):
        def __init__(self):
            super().__init__()
            self.sharpness = nn.Parameter(torch.tensor([10.0]))

        def forward(self, x):
            s = x.shape[1]
            weights = torch.softmax(x * self.sharpness, dim=1)
            positions = torch.arange(s, dtype=x.dtype, device=x.device) / max(s - 1, 1)
            expected = (weights * positions.view(1, s, 1, 1)).sum(1, keepdim=True)
            return torch.cat([x, expected], 1)

    return ExpectedShift


def centre_crop_module(torch):
    """parallax's `centre_crop`: the map's rows top..top+height and columns left..left+width
    (a view, as burn's narrow)."""
    nn = torch.nn

    class CentreCrop(nn.Module):
        def __init__(self, top, left, height, width):
            super().__init__()
            self.region = (top, left, height, width)

        def forward(self, x):
            top, left, height, width = self.region
            return x[:, :, top : top + height, left : left + width]

    return CentreCrop


def correlation_shifts(layers):
    """(min, max) of the first correlation layer, or None."""
    for layer in layers:
        if layer["type"] == "correlation":
            hi = layer["max_shift"]
            lo = layer.get("min_shift")
            return (-hi if lo is None else lo, hi)
        if layer["type"] == "siamese":
            inner = correlation_shifts(layer["layers"])
            if inner is not None:
                return inner
    return None


def correlation_fingerprint(torch, net):
    """The correlation of the fixed probe (parallax's `bench::correlation_fingerprint`): input
    value(5, .) shaped 1 x 8 x 3 x W (W = largest |shift| + 2), output weighted by value(6, .),
    summed in float64; None without a correlation layer."""
    shifts = correlation_shifts(net["model"]["layers"])
    if shifts is None:
        return None
    lo, hi = shifts
    shape = (1, 8, 3, max(abs(lo), abs(hi)) + 2)
    x = torch.from_numpy(hashed_uniform(5, int(np.prod(shape))).reshape(shape))
    _, Correlation = stereo_modules(torch)
    with torch.inference_mode():
        out = Correlation(lo, hi)(x).numpy().reshape(-1)
    weights = hashed_uniform(6, out.size)
    return float((out.astype(np.float64) * weights.astype(np.float64)).sum())


def build(torch, net):
    """The torch.nn.Sequential of a parallax model config (same order and sizes)."""
    model = net["model"]
    if model.get("init", "default") != "default":
        raise SystemExit(
            f"torch_twin: {net['name']}: only the default initialiser has a twin here, "
            f"not {model['init']!r}"
        )
    mods, flat, (c, h, w) = build_layers(torch, net["name"], model["layers"], net["input"])
    nn = torch.nn
    if flat is None:
        mods.append(nn.Flatten())
        flat = c * h * w
    mods.append(nn.Linear(flat, net["outputs"]))
    mods.append(activation(torch, model.get("output_activation", "linear")))
    return nn.Sequential(*mods)


def build_layers(torch, name, layers, shape):
    """The modules of `layers` on a [c, h, w] input: (modules, flattened size or None, final
    map shape [c, h, w])."""
    nn = torch.nn
    c, h, w = shape
    mods = []
    flat = None  # size of the vector once flattened

    def flatten():
        nonlocal flat
        if flat is None:
            mods.append(nn.Flatten())
            flat = c * h * w

    for layer in layers:
        kind = layer["type"]
        if kind == "conv":
            k = layer.get("kernel", 3)
            stride = layer.get("stride", 1)
            pad = (k - 1) // 2 if layer.get("padding", "same") == "same" else 0
            filters = layer["filters"]
            mods.append(nn.Conv2d(c, filters, k, stride=stride, padding=pad))
            if layer.get("batch_norm", False):
                mods.append(nn.BatchNorm2d(filters))
            mods.append(activation(torch, layer.get("activation", "relu")))
            h = (h + 2 * pad - k) // stride + 1
            w = (w + 2 * pad - k) // stride + 1
            c = filters
        elif kind == "pool":
            size = layer.get("size", 2)
            pool = nn.MaxPool2d if layer.get("kind", "max") == "max" else nn.AvgPool2d
            mods.append(pool(size))
            h, w = h // size, w // size
        elif kind == "global_avg_pool":
            mods.append(nn.AdaptiveAvgPool2d(1))
            h = w = 1
        elif kind == "flatten":
            flatten()
        elif kind == "dense":
            flatten()
            mods.append(nn.Linear(flat, layer["units"]))
            mods.append(activation(torch, layer.get("activation", "relu")))
            flat = layer["units"]
        elif kind == "dropout":
            # Element-wise on maps and vectors alike, as burn's Dropout.
            mods.append(nn.Dropout(layer["rate"]))
        elif kind == "siamese":
            Siamese, _ = stereo_modules(torch)
            tower, _, (tc, h, w) = build_layers(torch, name, layer["layers"], (c // 2, h, w))
            mods.append(Siamese(nn.Sequential(*tower)))
            c = 2 * tc
        elif kind == "correlation":
            _, Correlation = stereo_modules(torch)
            hi = layer["max_shift"]
            lo = layer.get("min_shift")
            lo = -hi if lo is None else lo
            mods.append(Correlation(lo, hi))
            c = hi - lo + 1
        elif kind == "expected_shift":
            mods.append(expected_shift_module(torch)())
            c += 1
        elif kind == "centre_crop":
            ch, cw = layer["height"], layer["width"]
            mods.append(centre_crop_module(torch)((h - ch) // 2, (w - cw) // 2, ch, cw))
            h, w = ch, cw
        else:
            raise SystemExit(f"torch_twin: {name}: no twin for layer type {kind!r}")
    return mods, flat, (c, h, w)


def describe(torch, net):
    """Every parameterised layer in order: kind, parameter count, weight shape (PyTorch layout)."""
    nn = torch.nn
    layers = []
    for m in build(torch, net).modules():
        kinds = ((nn.Conv2d, "conv"), (nn.BatchNorm2d, "batch_norm"), (nn.Linear, "dense"))
        for cls, kind in kinds:
            if isinstance(m, cls):
                shape = list(m.weight.shape)
                count = sum(p.numel() for p in m.parameters(recurse=False))
                layers.append({"kind": kind, "params": count, "weight_shape": shape})
        if type(m).__name__ == "ExpectedShift":
            layers.append({"kind": "expected_shift", "params": 1, "weight_shape": [1]})
    x, y = net_batch(net, 0, 1)
    return {
        "params": sum(l["params"] for l in layers),
        "layers": layers,
        # Sums of the first sample's inputs and targets: the data is the same on both sides.
        "data_fingerprint": [float(x.astype(np.float64).sum()), float(y.astype(np.float64).sum())],
        "correlation_fingerprint": correlation_fingerprint(torch, net),
    }


def bench(torch, net, batch, warmup, iters):
    """Train samples/s (forward, MSE, backward, SGD step) and inference samples/s."""
    model = build(torch, net)
    opt = torch.optim.SGD(model.parameters(), lr=0.001, momentum=0.9)
    loss_fn = torch.nn.MSELoss()
    data = [tuple(torch.from_numpy(a) for a in net_batch(net, k, batch)) for k in range(BATCHES)]

    def step(i):
        x, y = data[i % BATCHES]
        opt.zero_grad(set_to_none=True)
        loss = loss_fn(model(x), y)
        loss.backward()
        opt.step()
        return loss.item()

    model.train()
    for i in range(warmup):
        step(i)
    start = time.perf_counter()
    for i in range(iters):
        step(i)
    train = iters * batch / (time.perf_counter() - start)

    model.eval()
    with torch.inference_mode():
        for i in range(warmup):
            model(data[i % BATCHES][0]).sum().item()
        start = time.perf_counter()
        for i in range(iters):
            model(data[i % BATCHES][0]).sum().item()
        infer = iters * batch / (time.perf_counter() - start)
    return {"train_samples_per_s": train, "infer_samples_per_s": infer}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--spec", required=True, help="spec JSON written by parallax bench train")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--describe", action="store_true", help="parameters per layer, no timing")
    mode.add_argument("--bench", action="store_true", help="train and inference samples/s")
    args = p.parse_args()
    with open(args.spec) as f:
        spec = json.load(f)
    try:
        import torch
    except ImportError as e:
        raise SystemExit(
            f"torch_twin: {sys.executable} cannot import torch ({e}); make a venv with "
            "`python3 -m venv DIR && DIR/bin/pip install torch numpy` and pass DIR/bin/python"
        )
    torch.set_num_threads(spec["threads"])
    torch.manual_seed(0)
    out = {"torch_version": torch.__version__, "threads": torch.get_num_threads(), "nets": {}}
    for net in spec["nets"]:
        if args.describe:
            out["nets"][net["name"]] = describe(torch, net)
        else:
            out["nets"][net["name"]] = bench(
                torch, net, spec["batch"], spec["warmup"], spec["iters"]
            )
    if args.bench:
        import resource

        # ru_maxrss is in KiB on Linux: the peak of this process, over all its nets.
        out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(out))


if __name__ == "__main__":
    main()
