#!/usr/bin/env python3
"""Convert a PyTorch state dict (e.g. torchvision's ImageNet ResNet weights, a .pth file) to
safetensors, the format auface reads, without the safetensors package:

    /usr/bin/python3 tools/torch_to_safetensors.py resnet50-0676ba61.pth resnet50.safetensors

Floating tensors are stored as F32, integer ones (num_batches_tracked) as I64; names are
kept, so torchvision's layout loads into `auface net init --from resnet50.safetensors`.
Needs python3-torch (and python3-torchvision only to produce the .pth in the first place).
"""
import json, struct, sys

try:
    import torch
except ImportError as e:
    print(f"torch_to_safetensors.py: {e}: apt-get install python3-torch", file=sys.stderr)
    sys.exit(3)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    src, dst = sys.argv[1], sys.argv[2]
    sd = torch.load(src, map_location="cpu")
    if isinstance(sd, dict) and "state_dict" in sd and isinstance(sd["state_dict"], dict):
        sd = sd["state_dict"]
    header, blobs, offset = {}, [], 0
    for name in sorted(sd):
        t = sd[name]
        if not torch.is_tensor(t):
            continue
        t = t.detach().contiguous()
        t, dtype = (t.to(torch.float32), "F32") if t.is_floating_point() else (t.to(torch.int64), "I64")
        data = t.numpy().tobytes()
        header[name] = {"dtype": dtype, "shape": list(t.shape), "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    header["__metadata__"] = {"source": src}
    h = json.dumps(header).encode()
    h += b" " * (-len(h) % 8)
    tmp = dst + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
    import os
    os.replace(tmp, dst)
    print(f"wrote {dst}: {len(blobs)} tensors, {offset / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
