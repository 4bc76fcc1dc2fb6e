#!/usr/bin/env python3
"""The PyTorch peer of auface-bench's network benchmarks, on the CPU, timed like the
harness (warm-up, then the median of --reps runs):

  --convs JSON    list of [N, Cin, H, W, Cout, K, S, P]: forward, input-gradient and
                  weight-gradient GFLOP/s of F.conv2d (oneDNN on x86)
  --step B,H      one ResNet training step (forward, MSE, backward, AdamW) at batch B, HxH
                  (--arch resnet18 or resnet50)
  --device D      cpu (default) or cuda: where the tensors live (cuda timings synchronise
                  before the clock is read, cuDNN fp32 with TF32 off, as auface computes)
  --memory B,H    ResNet-50 training-step memory at batch B, HxH: parameters, gradients and
                  AdamW state, plus the bytes autograd saves for backward, measured with
                  torch.autograd.graph.saved_tensors_hooks over one forward (distinct
                  storages counted once, the parameters themselves excluded)

The networks are written out here with torchvision's layout (torchvision is optional).
Run by `auface-bench --torch` or by hand with Debian's /usr/bin/python3 (python3-torch).
"""
import argparse, json, statistics, sys, time

try:
    import torch
    import torch.nn as nn
    import torch.nn.functional as F
except ImportError as e:
    print(f"torch_nn.py: {e}: apt-get install python3-torch", file=sys.stderr)
    sys.exit(3)


SYNC = lambda: None


def timed(fn, warmup, reps):
    for _ in range(warmup):
        fn()
    SYNC()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        fn()
        SYNC()
        ts.append(time.perf_counter_ns() - t0)
    return {"median": statistics.median(ts), "min": min(ts), "max": max(ts)}


class Basic(nn.Module):
    expansion = 1

    def __init__(self, cin, w, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, w, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(w)
        self.conv2 = nn.Conv2d(w, w, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(w)
        self.downsample = None
        if stride != 1 or cin != w:
            self.downsample = nn.Sequential(nn.Conv2d(cin, w, 1, stride, bias=False), nn.BatchNorm2d(w))

    def forward(self, x):
        y = self.bn2(self.conv2(F.relu(self.bn1(self.conv1(x)))))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, cin, w, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, w, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(w)
        self.conv2 = nn.Conv2d(w, w, 3, stride, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(w)
        self.conv3 = nn.Conv2d(w, 4 * w, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(4 * w)
        self.downsample = None
        if stride != 1 or cin != 4 * w:
            self.downsample = nn.Sequential(nn.Conv2d(cin, 4 * w, 1, stride, bias=False), nn.BatchNorm2d(4 * w))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = F.relu(self.bn2(self.conv2(y)))
        y = self.bn3(self.conv3(y))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class ResNet(nn.Module):
    def __init__(self, block, layers, outputs):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        cin, stages = 64, []
        for i, (n, w) in enumerate(zip(layers, [64, 128, 256, 512])):
            blocks = []
            for b in range(n):
                blocks.append(block(cin, w, 2 if (i > 0 and b == 0) else 1))
                cin = w * block.expansion
            stages.append(nn.Sequential(*blocks))
        self.layer1, self.layer2, self.layer3, self.layer4 = stages
        self.fc = nn.Linear(cin, outputs)

    def forward(self, x):
        x = F.max_pool2d(F.relu(self.bn1(self.conv1(x))), 3, 2, 1)
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return self.fc(torch.flatten(F.adaptive_avg_pool2d(x, 1), 1))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--convs")
    ap.add_argument("--step")
    ap.add_argument("--memory")
    ap.add_argument("--outputs", type=int, default=257)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    ap.add_argument("--arch", default="resnet18", choices=["resnet18", "resnet50"])
    a = ap.parse_args()
    global SYNC
    if a.device == "cuda":
        if not torch.cuda.is_available():
            print("torch_nn.py: --device cuda, but this PyTorch sees no CUDA device", file=sys.stderr)
            sys.exit(3)
        torch.backends.cuda.matmul.allow_tf32 = False
        torch.backends.cudnn.allow_tf32 = False
        torch.backends.cudnn.benchmark = True
        SYNC = torch.cuda.synchronize
    dev = torch.device(a.device)
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    out = {"config": {"torch": torch.__version__, "threads": torch.get_num_threads(), "device": a.device,
                      "device_name": torch.cuda.get_device_name() if a.device == "cuda" else "cpu",
                      "mkldnn": torch.backends.mkldnn.is_available()}}
    if a.convs:
        res = []
        for n, cin, h, w, cout, k, s, p in json.loads(a.convs):
            x = torch.randn(n, cin, h, w, device=dev, requires_grad=True)
            wt = torch.randn(cout, cin, k, k, device=dev, requires_grad=True)
            y = F.conv2d(x, wt, stride=s, padding=p)
            dy = torch.randn_like(y)
            flops = 2.0 * y.numel() * cin * k * k
            with torch.no_grad():
                fwd = timed(lambda: F.conv2d(x, wt, stride=s, padding=p), a.warmup, a.reps)
            def dgrad():
                torch.nn.grad.conv2d_input(x.shape, wt, dy, stride=s, padding=p)
            def wgrad():
                torch.nn.grad.conv2d_weight(x, wt.shape, dy, stride=s, padding=p)
            with torch.no_grad():
                dg = timed(dgrad, a.warmup, a.reps)
                wg = timed(wgrad, a.warmup, a.reps)
            res.append({"shape": [n, cin, h, w, cout, k, s, p], "flops": flops, "fwd_ns": fwd, "dgrad_ns": dg, "wgrad_ns": wg})
        out["convs"] = res
    if a.step:
        b, h = map(int, a.step.split(","))
        net = (ResNet(Basic, [2, 2, 2, 2], a.outputs) if a.arch == "resnet18"
               else ResNet(Bottleneck, [3, 4, 6, 3], a.outputs)).to(dev)
        opt = torch.optim.AdamW(net.parameters(), lr=1e-4)
        x, t = torch.randn(b, 3, h, h, device=dev), torch.randn(b, a.outputs, device=dev)
        def step():
            opt.zero_grad(set_to_none=True)
            F.mse_loss(net(x), t).backward()
            opt.step()
        out["step"] = {"arch": a.arch, "batch": b, "size": h, "wall_ns": timed(step, a.warmup, a.reps)}
    if a.memory:
        b, h = map(int, a.memory.split(","))
        net = ResNet(Bottleneck, [3, 4, 6, 3], a.outputs)
        params = sum(p.numel() for p in net.parameters())
        buffers = sum(x.numel() for x in net.buffers())
        weights = {p.data_ptr() for p in net.parameters()}  # saved weights are not activations
        seen, saved = set(), [0]
        def pack(t):
            key = (t.storage().data_ptr(), t.storage().size())
            if key not in seen and t.storage().data_ptr() not in weights:
                seen.add(key)
                saved[0] += t.storage().size() * t.element_size()
            return t
        x = torch.randn(b, 3, h, h)
        with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
            y = net(x)
        loss = y.square().mean()
        out["memory"] = {"batch": b, "size": h, "params_bytes": params * 4, "buffers_bytes": buffers * 4,
                         "grads_bytes": params * 4, "adamw_bytes": 2 * params * 4, "saved_bytes": saved[0],
                         "output_bytes": y.numel() * 4,
                         "method": "autograd saved tensors over one forward (saved_tensors_hooks, distinct storages, parameters excluded)"}
        del loss, y
    print(json.dumps(out))


if __name__ == "__main__":
    main()
