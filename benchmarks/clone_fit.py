"""How well can a state MLP fit a demonstration folder's labels? An offline check of cloning.

    .venv/bin/python benchmarks/clone_fit.py --demos runs/demos/rot-expert-rel \
        [--hidden 256,256] [--epochs 30] [--lr 3e-4] [--holdout 0.1] [--seed 0] [--json]

Fits ``state ⊕ goal → action`` by mean squared error (Adam, batch 256, cosine learning rate,
inputs standardised) on all but a held-out share of the *episodes*, then reports on the held-out
episodes the mean absolute error of the continuous components and the sign agreement of the
components the env reads by their sign (a rotate map's apex switches and wheels-free actions,
:attr:`~piratenav.envs.actions.ActionMap.switches`). No env runs: this separates "the labels
cannot be fitted" from "the fitted policy drifts where the labels were not collected".
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def load(folder: Path, previous: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inputs, actions, episode index) of every step of the folder's episodes; with
    ``previous`` the inputs end with the action executed one step before (zeros at the start)."""
    xs, ys, es = [], [], []
    files = sorted(folder.glob("episode-*.npz"))
    if not files:
        raise SystemExit(f"--demos: no episode-*.npz in {folder}")
    for i, f in enumerate(files):
        d = np.load(f)
        parts = [d["obs_state"]] + ([d["obs_goal"]] if "obs_goal" in d.files else [])
        if previous:
            executed = d["executed"] if "executed" in d.files else d["actions"]
            parts.append(np.concatenate([np.zeros_like(executed[:1]), executed[:-1]]))
        xs.append(np.concatenate(parts, axis=1))
        ys.append(d["actions"])
        es.append(np.full(len(d["actions"]), i))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(es)


def main(argv: list[str] | None = None) -> int:
    import torch

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", type=Path, required=True)
    ap.add_argument("--hidden", default="256,256", help="hidden layer widths, comma-separated")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--holdout", type=float, default=0.1, help="share of episodes held out")
    ap.add_argument("--switches", default="auto",
                    help="indices read by sign, comma-separated; auto: the last 4 of a 10-wide "
                         "(rotate 6+2+2) action, none otherwise")
    ap.add_argument("--previous-action", action="store_true",
                    help="add the action executed one step before to the inputs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not 0.0 < args.holdout < 1.0:
        raise SystemExit(f"--holdout: must be within (0, 1), got {args.holdout}")
    try:
        hidden = [int(h) for h in args.hidden.split(",")]
    except ValueError:
        raise SystemExit(f"--hidden: comma-separated integers, got {args.hidden!r}") from None
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    x, y, ep = load(args.demos, args.previous_action)
    n_ep = int(ep.max()) + 1
    rng = np.random.default_rng(args.seed)
    held = np.isin(ep, rng.choice(n_ep, max(1, int(round(n_ep * args.holdout))), replace=False))
    if args.switches == "auto":
        switches = list(range(6, 10)) if y.shape[1] == 10 else []
    else:
        switches = [int(k) for k in args.switches.split(",") if k]
    cont = [k for k in range(y.shape[1]) if k not in switches]
    mu, sd = x[~held].mean(0), x[~held].std(0) + 1e-6
    xn = ((x - mu) / sd).astype(np.float32)
    xt, yt = torch.tensor(xn[~held]), torch.tensor(y[~held])
    xv = torch.tensor(xn[held])
    layers: list[torch.nn.Module] = []
    width = x.shape[1]
    for h in hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.Tanh()]
        width = h
    net = torch.nn.Sequential(*layers, torch.nn.Linear(width, y.shape[1]))
    opt = torch.optim.Adam(net.parameters(), args.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, args.epochs)
    t0 = time.perf_counter()
    for _ in range(args.epochs):
        perm = torch.randperm(len(xt))
        for k in range(0, len(xt), 256):
            b = perm[k:k + 256]
            loss = ((net(xt[b]) - yt[b]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        sched.step()
    with torch.no_grad():
        pred_v, pred_t = net(xv).numpy(), net(xt).numpy()

    def scores(pred: np.ndarray, target: np.ndarray, episode: np.ndarray
               ) -> dict[str, float | None]:
        agree = (pred[:, switches] >= 0) == (target[:, switches] >= 0)
        # the steps where a switch label differs from the step before's, in the same episode
        flips = np.zeros(len(target), dtype=bool)
        if switches:
            signs = target[:, switches] >= 0
            flips[1:] = (signs[1:] != signs[:-1]).any(axis=1) & (episode[1:] == episode[:-1])
        return {"continuous_mae": round(float(np.abs(pred[:, cont] - target[:, cont]).mean()), 4),
                "switch_sign_agreement": round(float(agree.mean()), 4) if switches else None,
                "switch_agreement_at_flips": (round(float(agree[flips].all(axis=1).mean()), 4)
                                              if flips.any() else None)}

    out = {"demos": str(args.demos), "episodes": n_ep, "steps": int(len(y)),
           "held_out_episodes": int(len(np.unique(ep[held]))), "hidden": hidden,
           "epochs": args.epochs, "lr": args.lr, "seed": args.seed,
           "previous_action": args.previous_action,
           "held_out": scores(pred_v, y[held], ep[held]),
           "train": scores(pred_t, y[~held], ep[~held]),
           "wall_s": round(time.perf_counter() - t0, 1)}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{args.demos}: {n_ep} episodes, {len(y)} steps; MLP {hidden}, {args.epochs} epochs")
        for part in ("train", "held_out"):
            s = out[part]
            print(f"  {part}: continuous MAE {s['continuous_mae']}, switch sign agreement "
                  f"{s['switch_sign_agreement']}, all switches right where a label flips "
                  f"{s['switch_agreement_at_flips']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
