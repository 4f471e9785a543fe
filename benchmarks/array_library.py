"""Why numpy: the engine's typical operation mix timed in numpy and in torch, at batch 1 and 4096.

`python -m benchmarks.array_library` prints one JSON line per library and batch. The kernel is the
movement rule (gather offsets, floor lookup, pairwise collision test, revert) plus a table lookup and
a scatter, the kinds of operation `overcooked.dynamics.step` is made of.
"""

from __future__ import annotations

import json
import time

import numpy as np
import torch

from overcooked.layouts import LAYOUTS


def numpy_kernel(cell, actions, offset, floor, table, counter, rows):
    target = cell + offset[actions]
    target = np.where(floor[target], target, cell)
    same = target[:, :, None] == target[:, None, :]
    swap = (target[:, :, None] == cell[:, None, :]) & (cell[:, :, None] == target[:, None, :])
    collide = ((same | swap) & ~np.eye(2, dtype=bool)).any(axis=(1, 2))
    moved = np.where(collide[:, None], cell, target)
    key = table[actions[:, 0] * 4 + counter[rows + moved[:, 0]]]
    counter[rows + moved[:, 0]] = key
    return moved


def torch_kernel(cell, actions, offset, floor, table, counter, rows):
    target = cell + offset[actions]
    target = torch.where(floor[target], target, cell)
    same = target[:, :, None] == target[:, None, :]
    swap = (target[:, :, None] == cell[:, None, :]) & (cell[:, :, None] == target[:, None, :])
    collide = ((same | swap) & ~torch.eye(2, dtype=torch.bool)).any(dim=2).any(dim=1)
    moved = torch.where(collide[:, None], cell, target)
    key = table[actions[:, 0] * 4 + counter[rows + moved[:, 0]]]
    counter[rows + moved[:, 0]] = key
    return moved


def time_kernel(kernel, args, seconds: float = 0.7) -> float:
    calls, began = 0, time.perf_counter()
    while time.perf_counter() - began < seconds:
        for _ in range(100):
            kernel(*args)
        calls += 100
    return (time.perf_counter() - began) / calls


def main() -> None:
    torch.set_num_threads(2)
    layout = LAYOUTS["cramped_room"]
    n = layout.height * layout.width
    for batch in (1, 4096):
        rng = np.random.default_rng(0)
        np_args = (
            np.broadcast_to(layout.start_cell, (batch, 2)).copy(), rng.integers(0, 6, size=(batch, 2)),
            layout.move_offset, layout.is_floor, rng.integers(0, 4, size=24),
            np.zeros(batch * n, dtype=np.int8), np.arange(batch) * n,
        )
        np_args = (*np_args[:5], np_args[5].astype(np.int64), np_args[6])
        torch_args = tuple(torch.from_numpy(np.array(a)) for a in np_args)
        for library, kernel, args in (("numpy", numpy_kernel, np_args), ("torch", torch_kernel, torch_args)):
            seconds = time_kernel(kernel, args)
            print(json.dumps({"library": library, "batch": batch, "kernel_us": round(seconds * 1e6, 1),
                              "games_per_s": round(batch / seconds)}), flush=True)


if __name__ == "__main__":
    main()
