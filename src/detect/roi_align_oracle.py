#!/usr/bin/python3
"""Writes torchvision.ops.roi_align(aligned=True) inputs, output and input gradient for the RoiAlign
test (detect_torch_test RoiOpsTest.AlignMatchesTorchvision) as a torch.save dict.

    src/detect/roi_align_oracle.py OUT.pt
"""
import sys

import torch
import torchvision


def main():
    torch.manual_seed(11)
    stride, pool, sampling = 8, 7, 2
    features = torch.randn(1, 37, 23, 31)
    # Boxes inside the map (input pixels, x0 y0 x1 y1): small, thin, large, on the far edge.
    boxes = torch.tensor([[0.0, 0.0, 248.0, 184.0], [13.0, 21.0, 60.0, 50.0],
                          [100.0, 7.0, 104.5, 90.0], [200.0, 150.0, 248.0, 184.0],
                          [31.3, 44.7, 150.2, 120.9], [5.0, 5.0, 9.0, 9.0]])
    x = features.clone().requires_grad_(True)
    rois = torch.cat([torch.zeros(len(boxes), 1), boxes], 1)
    out = torchvision.ops.roi_align(x, rois, (pool, pool), spatial_scale=1.0 / stride,
                                    sampling_ratio=sampling, aligned=True)
    grad_output = torch.randn(out.shape)
    (out * grad_output).sum().backward()
    torch.save({"features": features, "boxes": boxes, "output": out.detach(),
                "grad_output": grad_output, "grad_features": x.grad,
                "stride": torch.tensor(stride), "pool": torch.tensor(pool),
                "sampling": torch.tensor(sampling)}, sys.argv[1])


if __name__ == "__main__":
    main()
