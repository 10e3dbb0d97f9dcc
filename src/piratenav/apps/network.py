"""The network a job runs on (generated from options and a seed, or a preset) and its pictures."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from piratenav.pipes.network import PipeNetwork


def make_network(seed: int, options: Mapping[str, Any], preset: str | None = None,
                 wide: bool = False, rotation: int = 0) -> PipeNetwork:
    """Generate the network of ``options`` (``NetworkConfig`` keywords; ``None``: the default)
    from ``seed`` (§5.1), or build the named preset with that config."""
    from piratenav.pipes.config import NetworkConfig
    from piratenav.pipes.generate import generate
    from piratenav.pipes.presets import preset as build_preset

    config = NetworkConfig.from_options(**options)
    if preset:
        return build_preset(preset, wide=wide, rotation=rotation, config=config)
    return generate(config, np.random.default_rng(seed), meta={"seed": seed})


def write_pictures(net: PipeNetwork, png: Path | None, stl: Path | None,
                   graph_png: Path | None = None, waypoints: list[int] | None = None) -> None:
    """Whichever of the 3D picture (fig. 5.2; with a route, fig. 5.7), the graph (fig. 5.3)
    and the STL mesh are asked for."""
    if png is not None:
        from piratenav.pipes.plot import plot_network

        plot_network(net, png, waypoints=waypoints)
    if graph_png is not None:
        from piratenav.pipes.plot import plot_graph

        plot_graph(net, graph_png, waypoints=waypoints)
    if stl is not None:
        from piratenav.pipes.mesh import export_stl

        export_stl(net, stl)
