#!/usr/bin/env python3
"""The peer of `hri-bench bench intent`: one MINT-RVAE training epoch in PyTorch on CPU.

The same network, loss and optimiser as `hri_intent::rvae` (paper §III) at the same sizes, on
the same windows (a raw little-endian float32 file of N x 15 x 59 values written by the bench),
batch 64, teacher forcing 1 and beta 0 as in the bench's single Rust epoch.

Usage: peer_mint_rvae.py WINDOWS.f32 N THREADS   -> prints {"windows_per_second": ...}
"""
import json
import sys
import time

import numpy as np
import torch
from torch import nn

POSE, EMO, FEAT, FRAME, KP = 51, 7, 58, 59, 17


class MintRvae(nn.Module):
    def __init__(self):
        super().__init__()
        layers, width = [], FRAME
        for nxt in (256, 128, 64):
            layers += [nn.Linear(width, nxt), nn.BatchNorm1d(nxt), nn.ReLU(), nn.Dropout(0.1)]
            width = nxt
        self.mlp = nn.Sequential(*layers)
        self.encoder = nn.GRU(64, 128, batch_first=True)
        self.mean = nn.Linear(128, 32)
        self.log_variance = nn.Linear(128, 32)
        self.latent_to_state = nn.Linear(32, 128)
        self.project = nn.Linear(FRAME, 64)
        self.decoder = nn.GRU(32 + 64, 128, batch_first=True)
        self.output_hidden = nn.Linear(128, 128)
        self.output = nn.Linear(128, FRAME)

    def forward(self, frames):
        b, t, d = frames.shape
        enc_in = frames[:, : t - 1]
        x = self.mlp(enc_in.reshape(-1, d)).reshape(b, t - 1, -1)
        states, _ = self.encoder(x)
        last = states[:, -1]
        mu, lv = self.mean(last), self.log_variance(last)
        z = mu + torch.exp(0.5 * lv) * torch.randn_like(mu)
        state = torch.tanh(self.latent_to_state(z)).unsqueeze(0)
        outputs = []
        for k in range(t - 1):  # teacher forcing 1: the true frame every step
            inp = torch.cat([z, torch.relu(self.project(frames[:, k]))], 1).unsqueeze(1)
            out, state = self.decoder(inp, state)
            outputs.append(self.output(torch.relu(self.output_hidden(out[:, 0]))))
        return torch.stack(outputs, 1), mu, lv


def loss_fn(raw, targets, mu, lv):
    b, s, _ = raw.shape
    pred = raw[..., :POSE].reshape(b, s, KP, 3)
    tgt = targets[..., :POSE].reshape(b, s, KP, 3)
    sq = ((pred[..., :2] - tgt[..., :2]) ** 2).sum(-1)
    norm = torch.sqrt(sq + 1e-12)
    inside = (norm <= 1.0).float()
    huber = inside * sq / 2.0 + (1 - inside) * (norm - 0.5)
    conf = tgt[..., 2]
    coords = ((conf + 0.1) * huber).sum(-1).mean()
    pose = 0.8 * coords + 0.2 * ((pred[..., 2] - conf) ** 2).mean()
    e_hat = torch.softmax(raw[..., POSE:FEAT], -1)
    e = targets[..., POSE:FEAT]
    emo = (e * (torch.log(e + 1e-8) - torch.log(e_hat + 1e-8))).sum(-1).mean()
    label = nn.functional.binary_cross_entropy_with_logits(raw[..., FEAT], targets[..., FEAT])
    kl = (0.5 * (mu**2 + lv.exp() - lv - 1)).mean(0).clamp_min(0.1).sum()
    return 20 * pose + 10 * emo + label + 0.0 * kl


def main():
    path, count, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    torch.set_num_threads(threads)
    torch.manual_seed(42)
    data = torch.from_numpy(np.fromfile(path, dtype="<f4").reshape(count, 15, FRAME))
    model = MintRvae()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-5)
    order = torch.randperm(count)
    start = time.perf_counter()
    for i in range(0, count, 64):
        batch = data[order[i : i + 64]]
        raw, mu, lv = model(batch)
        loss = loss_fn(raw, batch[:, 1:], mu, lv)
        opt.zero_grad()
        loss.backward()
        opt.step()
    elapsed = time.perf_counter() - start
    print(json.dumps({"windows_per_second": count / elapsed, "threads": threads,
                      "torch": torch.__version__}))


if __name__ == "__main__":
    main()
