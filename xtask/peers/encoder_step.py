"""PyTorch CPU peer of `train_step_200` and `encoder_forward` on the architecture autolfd ships.

The shared anchor script (`../shared/anchors/python/bench_siamese.py`) times a different
network (N = 200, ReLU, average pooling). This one builds autolfd's letter encoder layer for
layer — conv1d 4->32->64->64 (kernel 5, stride 2, padding 2), SiLU, flatten (64 x 13), dense
128, SiLU, dense 16 — on N = 100 inputs, and times one AdamW step on 200 triplets (600
trajectories through the encoder, triplet loss with margin 0.5, backward, update) and one forward
pass of a single trajectory, at 1 and 2 threads. Prints one JSON object.

Run with the anchors' virtual environment (it has torch):
    ~/.cache/autolfd-anchors-venv/bin/python xtask/peers/encoder_step.py
"""
import argparse
import json
import statistics
import time

import torch
import torch.nn as nn


def encoder():
    return nn.Sequential(
        nn.Conv1d(4, 32, 5, stride=2, padding=2), nn.SiLU(),
        nn.Conv1d(32, 64, 5, stride=2, padding=2), nn.SiLU(),
        nn.Conv1d(64, 64, 5, stride=2, padding=2), nn.SiLU(),
        nn.Flatten(), nn.Linear(64 * 13, 128), nn.SiLU(), nn.Linear(128, 16))


def timed(fn, repeats, warmup=3):
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return {"median_ms": 1e3 * statistics.median(samples), "min_ms": 1e3 * min(samples),
            "n": repeats}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--steps", type=int, default=30)
    args = ap.parse_args()
    torch.manual_seed(0)
    a, p, n = (torch.randn(200, 4, 100) for _ in range(3))
    single = torch.randn(1, 4, 100)
    out = {"torch": torch.__version__, "architecture": "autolfd letters encoder (N = 100)"}
    for threads in args.threads:
        torch.set_num_threads(threads)
        torch.manual_seed(0)
        net = encoder()
        opt = torch.optim.AdamW(net.parameters(), lr=5e-4, weight_decay=1e-4)
        loss_fn = nn.TripletMarginLoss(margin=0.5)

        def step():
            opt.zero_grad(set_to_none=True)
            e = net(torch.cat([a, p, n]))
            loss = loss_fn(e[:200], e[200:400], e[400:])
            loss.backward()
            opt.step()

        def forward():
            with torch.inference_mode():
                net(single)

        out[f"threads{threads}"] = {"train_step_200": timed(step, args.steps),
                                     "encoder_forward": timed(forward, 500)}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
