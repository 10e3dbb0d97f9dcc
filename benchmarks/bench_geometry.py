"""Time building the MuJoCo collision boxes of a ~10-element network (prints JSON).

``piece_arrays_cold_ms`` builds every element shape afresh; ``piece_arrays_ms`` is the steady
state, where element shapes seen before come from the translation-invariant cache.

    .venv/bin/python benchmarks/bench_geometry.py [--repeat 200] [--seed 0]

Reports the hand-built network below and, when ``piratenav.pipes.generate`` is available,
generated networks too.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any, Callable

import numpy as np

from piratenav.pipes.elements import Element, make_corner, make_reducer, make_straight, make_tee
from piratenav.pipes.collision import (
    GeometryConfig,
    clear_piece_cache,
    network_collision_pieces,
    network_piece_arrays,
)
from piratenav.pipes.mesh import network_mesh
from piratenav.pipes.network import PipeNetwork, validate_network


def hand_network(d: float = 0.1) -> PipeNetwork:
    """Ten elements: straights, a smooth and a mitred corner, two tees and a reducer."""
    X, Y, Z = np.eye(3)
    els: list[Element] = []
    conns = []

    def add(e: Element, attach: tuple[int, int] | None) -> Element:
        els.append(e)
        if attach is not None:
            conns.append((attach, (e.index, e.entry_port)))
        return e

    s0 = add(make_straight(0, np.zeros(3), X, 0.3, d), None)
    c1 = add(make_corner(1, s0.ports[1].pos, X, Z, 0.15, d, sharp=False), (0, 1))
    s2 = add(make_straight(2, c1.ports[1].pos, Z, 0.3, d), (1, 1))
    t3 = add(make_tee(3, s2.ports[1].pos, Z, Y, 0.15, d, "longitudinal"), (2, 1))
    add(make_straight(4, t3.ports[1].pos, Z, 0.3, d), (3, 1))
    s5 = add(make_straight(5, t3.ports[2].pos, Y, 0.3, d), (3, 2))
    c6 = add(make_corner(6, s5.ports[1].pos, Y, -X, 0.15, d, sharp=True), (5, 1))
    r7 = add(make_reducer(7, c6.ports[1].pos, -X, 0.1, d, 1.2 * d), (6, 1))
    s8 = add(make_straight(8, r7.ports[1].pos, -X, 0.3, 1.2 * d), (7, 1))
    add(make_tee(9, s8.ports[1].pos, -X, Z, 0.15, 1.2 * d, "transversal"), (8, 1))
    net = PipeNetwork(nominal_diameter=d, elements=tuple(els), connections=tuple(conns),
                      start=(0, 0))
    validate_network(net)
    return net


def best_ms(fn: Callable[[], Any], repeat: int) -> tuple[float, float]:
    """(best, median) wall time in milliseconds."""
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * min(times), 1e3 * float(np.median(times))


def measure(net: PipeNetwork, repeat: int, cfg: GeometryConfig) -> dict[str, Any]:
    pos = network_piece_arrays(net, cfg)[0]

    def cold() -> None:
        clear_piece_cache()
        network_piece_arrays(net, cfg)

    arrays_cold = best_ms(cold, repeat)
    arrays = best_ms(lambda: network_piece_arrays(net, cfg), repeat)
    objects = best_ms(lambda: network_collision_pieces(net, cfg), max(1, repeat // 4))
    mesh = best_ms(lambda: network_mesh(net), max(1, repeat // 50))
    return {
        "elements": len(net.elements),
        "counts": net.counts(),
        "pieces": int(len(pos)),
        "distinct_shapes": len({(e.kind, e.sharp, tuple(
            (tuple(np.round(p.pos - e.ports[0].pos, 9)), p.direction, p.diameter) for p in e.ports))
            for e in net.elements}),
        "piece_arrays_cold_ms": {"best": round(arrays_cold[0], 3),
                                 "median": round(arrays_cold[1], 3)},
        "piece_arrays_ms": {"best": round(arrays[0], 3), "median": round(arrays[1], 3)},
        "piece_objects_ms": {"best": round(objects[0], 3), "median": round(objects[1], 3)},
        "network_mesh_ms": {"best": round(mesh[0], 2), "median": round(mesh[1], 2)},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--generated", type=int, default=3, help="generated networks to time")
    args = parser.parse_args()
    cfg = GeometryConfig()
    out: dict[str, Any] = {"config": cfg.__dict__,
                           "hand_built": measure(hand_network(), args.repeat, cfg)}
    try:
        from piratenav.pipes.config import NetworkConfig
        from piratenav.pipes.generate import generate
    except ImportError:
        generated = None
    else:
        rng = np.random.default_rng(args.seed)
        generated = []
        for _ in range(args.generated):
            try:
                net = generate(NetworkConfig(), rng)
            except Exception as err:  # the generator is optional here; report, don't fail
                generated.append({"error": f"{type(err).__name__}: {err}"})
                continue
            generated.append(measure(net, args.repeat, cfg))
    out["generated"] = generated
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
