#!/usr/bin/env python3
"""Checks that torchvision's ResNets run identically in auface: builds torchvision's
resnet18/resnet50 (random weights, randomised batch-norm statistics, evaluation mode),
converts them with tools/torch_to_safetensors.py, runs `auface net forward` on IMAGE and
compares the 1000 outputs with PyTorch's on the same pixels.

    /usr/bin/python3 tools/compare_torchvision.py build/app/auface face224.png

Needs python3-torch, python3-torchvision, python3-pil (not part of CI).
"""
import json, os, subprocess, sys, tempfile

import numpy as np
import torch
import torchvision
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    auface, image = sys.argv[1], sys.argv[2]
    torch.manual_seed(0)
    img = Image.open(image).convert("RGB")
    x = torch.tensor(np.asarray(img), dtype=torch.float32).permute(2, 0, 1)[None] / 255.0
    mean = torch.tensor([0.485, 0.456, 0.406])[:, None, None]
    std = torch.tensor([0.229, 0.224, 0.225])[:, None, None]
    worst = 0.0
    with tempfile.TemporaryDirectory() as d:
        for arch in ["resnet18", "resnet50"]:
            net = getattr(torchvision.models, arch)()
            with torch.no_grad():
                for m in net.modules():
                    if isinstance(m, torch.nn.BatchNorm2d):
                        m.running_mean.uniform_(-0.2, 0.2)
                        m.running_var.uniform_(0.5, 1.5)
                        m.weight.uniform_(0.5, 1.5)
                        m.bias.uniform_(-0.2, 0.2)
            net.eval()
            pth, st, out = (os.path.join(d, arch + e) for e in (".pth", ".safetensors", ".json"))
            torch.save(net.state_dict(), pth)
            subprocess.run([sys.executable, os.path.join(HERE, "torch_to_safetensors.py"), pth, st], check=True)
            subprocess.run([auface, "net", "forward", "--checkpoint", st, image, "--arch", arch, "--outputs", "1000",
                            "-o", out], check=True)
            with torch.no_grad():
                want = net((x - mean) / std)[0].numpy()
            got = np.array(json.load(open(out))["outputs"])
            rel = float(np.abs(got - want).max() / np.abs(want).max())
            worst = max(worst, rel)
            print(f"{arch}: max |auface - torch| / max |torch| = {rel:.2e}; top-1 {got.argmax()} vs {want.argmax()}")
    sys.exit(0 if worst < 1e-4 else 1)


if __name__ == "__main__":
    main()
