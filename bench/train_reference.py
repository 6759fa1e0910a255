#!/usr/bin/env python3
"""PyTorch eager reference for bench_train and bench_inference: one teacher
step and one student step, as STUN Studio's trainers run them
(core/train/steps.cpp), and eval-mode inference.

Not part of the product: bench_train runs it with Debian's python3-torch /
python3-torchvision, alternating with its own LibTorch steps.

  train_reference.py models OUT --arch small|resnet50 --seed 0
      Random-weight nets in the STUN state layout (backbone.0..8, and for the
      student var_head.0), written with torch.save as OUT/teacher.pth.tar and
      OUT/student.pth.tar ({"state_dict": ...}), which the project loads.

  train_reference.py infer CKPT --arch small|resnet50 --size PX --batch M
      --threads T --seconds S
      Eval-mode inference (BatchNorm's running statistics) of the student
      CKPT under torch.inference_mode, NCHW as torchvision runs it, on
      torch.randn images after torch.manual_seed(0): one untimed batch, then
      batches for S seconds (at least two); prints `images_per_second`.

  train_reference.py step CKPT --which teacher|student --arch ... --size PX
      [--tuples B --negatives N] [--batch M] --threads T --seconds S
      Loads CKPT, runs one step (its loss is printed as `first_loss`), then
      times steps for S seconds (at least two) and prints
      `images_per_second`. Inputs are torch.randn after torch.manual_seed(0)
      (teacher: queries [B, 3, PX, PX], then the database images
      [B (1 + N), 3, PX, PX]) or manual_seed(1) (student: images [M, 3, PX,
      PX], then the teacher's embeddings, L2-normalised randn [M, D]), in
      the same order bench_train draws them, so the first losses agree.

The step: train mode (BatchNorm on batch statistics), BatchNorm affine
parameters frozen, Adam(lr, weight_decay) over the rest; teacher: both
forwards, the triplet loss with margin m over every negative slot,
mean over tuples of sum_n max(d(a,p) - d(a,n) + m, 0) / N with
d = ||x - y + 1e-6||; student: the released-code loss with the triplet
teacher's shift, mean of ||mu_S - mu_T|| / exp(s') + s' with
s' = clamp(10 s + 0.2, 0, 1).
"""

import argparse
import os
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision
from torchvision.models.resnet import BasicBlock

# GeM as the interop test's reference defines it.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                                "python"))
from stun_reference import GeM  # noqa: E402


def small_trunk():
    """The project's `small` backbone (core/model/backbone.cpp): a
    ResNet-18-shaped net, one BasicBlock per layer, widths 32..256, a 5x5
    stem, layer4 at stride 1."""
    layers = [nn.Conv2d(3, 32, 5, 2, 2, bias=False), nn.BatchNorm2d(32),
              nn.ReLU(inplace=True), nn.MaxPool2d(3, 2, 1)]
    inplanes = 32
    for planes, stride in zip((32, 64, 128, 256), (1, 2, 2, 1)):
        down = None
        if stride != 1 or inplanes != planes:
            down = nn.Sequential(nn.Conv2d(inplanes, planes, 1, stride, bias=False),
                                 nn.BatchNorm2d(planes))
        layers.append(nn.Sequential(BasicBlock(inplanes, planes, stride, down)))
        inplanes = planes
    return layers


def trunk(arch):
    if arch == "small":
        return small_trunk(), 256
    return list(torchvision.models.resnet50(weights=None).children())[:-2], 2048


class PlaceNet(nn.Module):
    def __init__(self, arch, student):
        super().__init__()
        layers, self.dim = trunk(arch)
        self.backbone = nn.Sequential(*layers, GeM(3.0))
        self.var_head = nn.Sequential(nn.Linear(self.dim, self.dim), nn.Sigmoid()) \
            if student else None

    def forward(self, x):
        f = self.backbone(x)
        mu = F.normalize(f, p=2.0, dim=1)
        return mu, (self.var_head(f) if self.var_head is not None else None)


def freeze_batchnorm_affine(net):
    for m in net.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.weight.requires_grad_(False)
            m.bias.requires_grad_(False)


def cmd_models(a):
    os.makedirs(a.out, exist_ok=True)
    torch.manual_seed(a.seed)
    for name, student in (("teacher", False), ("student", True)):
        net = PlaceNet(a.arch, student)
        with torch.no_grad():
            for m in net.modules():
                if isinstance(m, nn.BatchNorm2d):  # random statistics and affine
                    m.running_mean.uniform_(-0.2, 0.2)
                    m.running_var.uniform_(0.5, 1.5)
                    m.weight.uniform_(0.5, 1.5)
                    m.bias.uniform_(-0.2, 0.2)
            if student:
                net.var_head[0].weight.normal_(0, 0.02)
                net.var_head[0].bias.uniform_(-1, 1)
        torch.save({"state_dict": net.state_dict()}, os.path.join(a.out, name + ".pth.tar"))


def triplet_loss(mu_q, pos, negs, margin):
    d_pos = F.pairwise_distance(mu_q, pos).unsqueeze(1)          # [B, 1]
    d_neg = F.pairwise_distance(mu_q.unsqueeze(1), negs)          # [B, N]
    terms = (d_pos - d_neg + margin).clamp_min(0)
    return (terms.sum(1) / negs.size(1)).mean()


def cmd_step(a):
    torch.set_num_threads(a.threads)
    student = a.which == "student"
    net = PlaceNet(a.arch, student)
    net.load_state_dict(torch.load(a.ckpt, map_location="cpu")["state_dict"], strict=True)
    freeze_batchnorm_affine(net)
    net.train()
    opt = torch.optim.Adam([p for p in net.parameters() if p.requires_grad], lr=a.lr,
                           weight_decay=a.weight_decay)
    if student:
        torch.manual_seed(1)
        x = torch.randn(a.batch, 3, a.size, a.size)
        mu_t = F.normalize(torch.randn(a.batch, net.dim), p=2.0, dim=1)
        images = a.batch

        def loss_fn():
            mu, s = net(x)
            s_prime = (10 * s + 0.2).clamp(0, 1)
            delta = (mu - mu_t).norm(2, 1, keepdim=True)
            return (delta / s_prime.exp() + s_prime).mean()
    else:
        torch.manual_seed(0)
        q = torch.randn(a.tuples, 3, a.size, a.size)
        db = torch.randn(a.tuples * (1 + a.negatives), 3, a.size, a.size)
        images = a.tuples * (2 + a.negatives)

        def loss_fn():
            mu_q, _ = net(q)
            mu_db, _ = net(db)
            mu_db = mu_db.view(a.tuples, 1 + a.negatives, -1)
            return triplet_loss(mu_q, mu_db[:, 0], mu_db[:, 1:], a.margin)

    def step():
        loss = loss_fn()
        opt.zero_grad()
        loss.backward()
        opt.step()
        return loss.item()

    print("trainable_parameters %d" % sum(p.numel() for p in net.parameters() if p.requires_grad))
    print("first_loss %.9g" % step(), flush=True)  # also the warm-up
    n, t0 = 0, time.perf_counter()
    while True:
        step()
        n += images
        elapsed = time.perf_counter() - t0
        if elapsed >= a.seconds and n >= 2 * images:
            break
    print("images_per_second %.4f" % (n / elapsed), flush=True)


def cmd_infer(a):
    torch.set_num_threads(a.threads)
    net = PlaceNet(a.arch, True)
    net.load_state_dict(torch.load(a.ckpt, map_location="cpu")["state_dict"], strict=True)
    net.eval()
    torch.manual_seed(0)
    x = torch.randn(a.batch, 3, a.size, a.size)
    with torch.inference_mode():
        net(x)  # warm-up
        n, t0 = 0, time.perf_counter()
        while True:
            net(x)
            n += a.batch
            elapsed = time.perf_counter() - t0
            if elapsed >= a.seconds and n >= 2 * a.batch:
                break
    print("images_per_second %.4f" % (n / elapsed), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("models")
    m.add_argument("out")
    m.add_argument("--arch", default="small", choices=["small", "resnet50"])
    m.add_argument("--seed", type=int, default=0)
    s = sub.add_parser("step")
    s.add_argument("ckpt")
    s.add_argument("--which", required=True, choices=["teacher", "student"])
    s.add_argument("--arch", default="small", choices=["small", "resnet50"])
    s.add_argument("--size", type=int, default=64)
    s.add_argument("--tuples", type=int, default=8)
    s.add_argument("--negatives", type=int, default=4)
    s.add_argument("--batch", type=int, default=32)
    s.add_argument("--lr", type=float, default=1e-3)
    s.add_argument("--weight-decay", type=float, default=1e-3)
    s.add_argument("--margin", type=float, default=0.1)
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--seconds", type=float, default=10.0)
    i = sub.add_parser("infer")
    i.add_argument("ckpt")
    i.add_argument("--arch", default="small", choices=["small", "resnet50"])
    i.add_argument("--size", type=int, default=64)
    i.add_argument("--batch", type=int, default=32)
    i.add_argument("--threads", type=int, default=2)
    i.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    {"models": cmd_models, "step": cmd_step, "infer": cmd_infer}[a.cmd](a)


if __name__ == "__main__":
    main()
