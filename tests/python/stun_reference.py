#!/usr/bin/env python3
"""PyTorch reference for STUN Studio's interop test.

Not part of the product: the test suite runs it with
Debian's python3-torch / python3-torchvision to compare the project's
LibTorch networks against PyTorch on the same weights.

  stun_reference.py models OUT --arch resnet18 --size 64 --images 6 --seed 3
      Builds a torchvision ResNet with random weights (random BatchNorm
      statistics too, so eval-mode BatchNorm matters) and writes into OUT:
        torchvision.pth     its state_dict (torch.save)
        ckpt.pth.tar        a STUN-layout student checkpoint
                            {epoch, step, state_dict, optimizer, scheduler}
        student_script.pt   the student as TorchScript, forward -> (mu, sigma_sq)
        teacher_script.pt   the teacher as TorchScript, forward -> mu
        img_<i>.png         test images, SIZE x SIZE, lossless
        expected_teacher_mu.npy, expected_mu.npy, expected_sigma_sq.npy
      mu = L2-normalised GeM feature; sigma_sq = exp(sigmoid(W f + b)) of the
      unnormalised GeM feature f (docs/method.md "Heads"). The torchvision teacher uses
      GeM with p = 3 (no GeM in a torchvision file).
"""

import argparse

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision

MEAN = (0.485, 0.456, 0.406)
STD = (0.229, 0.224, 0.225)


class GeM(nn.Module):
    def __init__(self, p=3.0, eps=1e-6):
        super().__init__()
        self.p = nn.Parameter(torch.ones(1) * p)
        self.eps = eps

    def forward(self, x):
        return F.avg_pool2d(x.clamp(min=self.eps).pow(self.p),
                            (x.size(-2), x.size(-1))).pow(1.0 / self.p).flatten(1)


class Student(nn.Module):
    """The STUN layout: backbone.0..7 = the ResNet trunk, backbone.8 = GeM."""

    def __init__(self, resnet, dim, p=3.0):
        super().__init__()
        self.backbone = nn.Sequential(*list(resnet.children())[:-2], GeM(p))
        self.var_head = nn.Sequential(nn.Linear(dim, dim), nn.Sigmoid())

    def forward(self, x):
        f = self.backbone(x)
        return F.normalize(f, p=2.0, dim=1), torch.exp(self.var_head(f))


class Teacher(nn.Module):
    def __init__(self, backbone):
        super().__init__()
        self.backbone = backbone

    def forward(self, x):
        return F.normalize(self.backbone(x), p=2.0, dim=1)


def make_resnet(arch, seed):
    torch.manual_seed(seed)
    net = getattr(torchvision.models, arch)(weights=None)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 1.5)
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
    return net.eval()


def preprocess(images_hwc_uint8):
    x = torch.from_numpy(np.stack(images_hwc_uint8)).permute(0, 3, 1, 2).float() / 255.0
    mean = torch.tensor(MEAN).view(1, 3, 1, 1)
    std = torch.tensor(STD).view(1, 3, 1, 1)
    return (x - mean) / std


def test_images(n, size, seed):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float64) / size
    out = []
    for i in range(n):
        base = np.stack([np.sin(6.3 * (xx * (i + 1) + yy)), np.cos(4.1 * yy * (i + 2)),
                         np.sin(3.0 * (xx - yy) + i)], axis=-1)
        img = 127.5 + 90.0 * base + rng.normal(0, 20, size=(size, size, 3))
        out.append(np.clip(img, 0, 255).astype(np.uint8))
    return out


def cmd_models(a):
    import os
    os.makedirs(a.out, exist_ok=True)
    dim = 2048 if a.arch == "resnet50" else 512
    resnet = make_resnet(a.arch, a.seed)
    torch.save(resnet.state_dict(), os.path.join(a.out, "torchvision.pth"))

    student = Student(make_resnet(a.arch, a.seed + 1), dim, p=2.7).eval()
    with torch.no_grad():
        student.var_head[0].weight.normal_(0, 0.02)
        student.var_head[0].bias.uniform_(-1, 1)
    opt = torch.optim.Adam(student.parameters(), lr=1e-5)
    torch.save({"epoch": 3, "step": 1200, "state_dict": student.state_dict(),
                "optimizer": opt.state_dict(), "scheduler": {"last_epoch": 3}},
               os.path.join(a.out, "ckpt.pth.tar"))
    torch.jit.script(student).save(os.path.join(a.out, "student_script.pt"))
    teacher = Teacher(nn.Sequential(*list(resnet.children())[:-2], GeM(3.0))).eval()
    torch.jit.script(teacher).save(os.path.join(a.out, "teacher_script.pt"))

    images = test_images(a.images, a.size, a.seed)
    for i, img in enumerate(images):
        torchvision.io.write_png(torch.from_numpy(img).permute(2, 0, 1).contiguous(),
                                 os.path.join(a.out, "img_%d.png" % i))
    x = preprocess(images)
    with torch.no_grad():
        mu, sigma_sq = student(x)
        tmu = teacher(x)
    np.save(os.path.join(a.out, "expected_mu.npy"), mu.numpy().astype(np.float32))
    np.save(os.path.join(a.out, "expected_sigma_sq.npy"), sigma_sq.numpy().astype(np.float32))
    np.save(os.path.join(a.out, "expected_teacher_mu.npy"), tmu.numpy().astype(np.float32))


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("models")
    m.add_argument("out")
    m.add_argument("--arch", default="resnet18", choices=["resnet18", "resnet50"])
    m.add_argument("--size", type=int, default=64)
    m.add_argument("--images", type=int, default=6)
    m.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    {"models": cmd_models}[a.cmd](a)


if __name__ == "__main__":
    main()
