#!/usr/bin/env python3
"""PyTorch peer of driver-sft's training step: the same decoder-only pre-norm transformer (tied
head, learned positions, GELU MLP, manual causal attention with a key-padding mask), the same
AdamW / clipping, the same micro-batch shape. Prints training tokens/s as JSON.

  python3 bench/driver_bench_pytorch.py --width 128 --layers 4 --heads 4 --vocab 416 \
      --batch-size 16 --seq-len 298 --steps 8 --threads 2
"""
import argparse, json, math, time
import torch
import torch.nn as nn
import torch.nn.functional as F


class Block(nn.Module):
    def __init__(s, d, h, ff):
        super().__init__()
        s.h = h
        s.ln1, s.ln2 = nn.LayerNorm(d), nn.LayerNorm(d)
        s.qkv, s.proj = nn.Linear(d, 3 * d), nn.Linear(d, d)
        s.fc1, s.fc2 = nn.Linear(d, ff), nn.Linear(ff, d)

    def forward(s, x, mask):
        B, T, D = x.shape
        hd = D // s.h
        q, k, v = s.qkv(s.ln1(x)).view(B, T, 3, s.h, hd).permute(2, 0, 3, 1, 4)
        att = (q @ k.transpose(-2, -1)) * (1.0 / math.sqrt(hd))
        att = att.masked_fill(~mask, -1e9).softmax(-1)
        y = (att @ v).transpose(1, 2).reshape(B, T, D)
        x = x + s.proj(y)
        return x + s.fc2(F.gelu(s.fc1(s.ln2(x))))


class LM(nn.Module):
    def __init__(s, vocab, d, layers, h, ff, ctx):
        super().__init__()
        s.tok, s.pos = nn.Embedding(vocab, d), nn.Embedding(ctx, d)
        s.blocks = nn.ModuleList([Block(d, h, ff) for _ in range(layers)])
        s.ln_f = nn.LayerNorm(d)

    def forward(s, ids, pos, valid):
        T = ids.shape[1]
        causal = torch.ones(T, T, dtype=torch.bool).tril()
        mask = causal[None, None] & valid[:, None, None, :]
        x = s.tok(ids) + s.pos(pos)
        for b in s.blocks:
            x = b(x, mask)
        return s.ln_f(x)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--layers", type=int, default=4)
    ap.add_argument("--heads", type=int, default=4)
    ap.add_argument("--vocab", type=int, default=416)
    ap.add_argument("--context", type=int, default=1024)
    ap.add_argument("--batch-size", type=int, default=16)
    ap.add_argument("--seq-len", type=int, default=298)
    ap.add_argument("--target-len", type=int, default=140)
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--peak-gflops", type=float, default=0.0, help="MFU denominator (0: no MFU)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    m = LM(a.vocab, a.width, a.layers, a.heads, 4 * a.width, a.context)
    opt = torch.optim.AdamW(m.parameters(), lr=1e-3, betas=(0.9, 0.95), weight_decay=0.01)
    B, T = a.batch_size, a.seq_len
    ids = torch.randint(4, a.vocab, (B, T))
    pos = torch.arange(T).expand(B, T)
    valid = torch.ones(B, T, dtype=torch.bool)
    tgt_idx = torch.arange(T - a.target_len - 1, T - 1)
    def step():
        opt.zero_grad()
        h = m(ids, pos, valid)
        sel = h[:, tgt_idx].reshape(-1, a.width)
        logits = sel @ m.tok.weight.t()
        loss = F.cross_entropy(logits, ids[:, tgt_idx + 1].reshape(-1), reduction="sum") / (B * a.target_len)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(m.parameters(), 1.0)
        opt.step()
    step()  # warm-up
    t0 = time.perf_counter()
    for _ in range(a.steps):
        step()
    dt = time.perf_counter() - t0
    params = sum(p.numel() for p in m.parameters())
    tps = a.steps * B * T / dt
    d, L = a.width, a.layers
    # the same count as driver_bench's BM_TrainStep
    flops = 6.0 * L * 12 * d * d + 6.0 * L * 2 * T * d + 6.0 * d * a.vocab * a.target_len / T
    out = {"impl": "pytorch", "torch": torch.__version__, "parameters": params, "seq_len": T,
           "tokens_per_s": tps, "seconds": dt, "steps": a.steps}
    if a.peak_gflops > 0:
        out["mfu"] = tps * flops / 1e9 / a.peak_gflops
    print(json.dumps(out))


if __name__ == "__main__":
    main()
