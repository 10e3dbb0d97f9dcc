"""The network and graph pictures are written, atomically, and show something."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from piratenav.pipes.elements import make_corner, make_reducer, make_straight, make_tee
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.plot import plot_graph, plot_network

X, Y, Z = np.eye(3)
D = 0.1


@pytest.fixture(scope="module")
def network() -> PipeNetwork:
    """Straight, corner, straight, longitudinal tee (branch up), reducer, sharp corner."""
    e = [make_straight(0, np.zeros(3), X, 1.0, D)]
    e.append(make_corner(1, e[0].ports[1].pos, X, Y, 0.15, D, False))
    e.append(make_straight(2, e[1].ports[1].pos, Y, 0.8, D))
    e.append(make_tee(3, e[2].ports[1].pos, Y, Z, 0.15, D, "longitudinal"))
    e.append(make_straight(4, e[3].ports[1].pos, Y, 0.6, D))
    e.append(make_straight(5, e[3].ports[2].pos, Z, 0.6, D))
    e.append(make_reducer(6, e[4].ports[1].pos, Y, 0.2, D, 1.2 * D))
    e.append(make_straight(7, e[6].ports[1].pos, Y, 0.5, 1.2 * D))
    e.append(make_corner(8, e[5].ports[1].pos, Z, -X, 0.1, D, True))
    e.append(make_straight(9, e[8].ports[1].pos, -X, 0.7, D))
    c = (((0, 1), (1, 0)), ((1, 1), (2, 0)), ((2, 1), (3, 0)), ((3, 1), (4, 0)),
         ((3, 2), (5, 0)), ((4, 1), (6, 0)), ((6, 1), (7, 0)), ((5, 1), (8, 0)), ((8, 1), (9, 0)))
    return PipeNetwork(D, tuple(e), c, (0, 0))


def _pixels(path: Path) -> np.ndarray:
    assert path.is_file() and path.stat().st_size > 0
    img = mpimg.imread(path)[..., :3]
    assert img.shape[0] > 200 and img.shape[1] > 200
    q = (img * 255).astype(np.int32).reshape(-1, 3)
    colours = np.unique(q[:, 0] << 16 | q[:, 1] << 8 | q[:, 2])
    assert len(colours) > 20, "a near-uniform picture"
    return img


def _count(img: np.ndarray, rgb: tuple[float, float, float], tol: float = 0.06) -> int:
    return int(np.all(np.abs(img - np.array(rgb)) < tol, axis=2).sum())


RED = (1.0, 0.0, 0.0)
GREEN = (0x2C / 255, 0xA0 / 255, 0x2C / 255)
PINK = (0xF4 / 255, 0xA6 / 255, 0xC9 / 255)


def test_plot_network(network: PipeNetwork, tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    plain = plot_network(network, tmp_path / "deep" / "er" / "net.png")
    assert plain == tmp_path / "deep" / "er" / "net.png"
    img = _pixels(plain)
    assert _count(img, RED) == 0
    path = _pixels(plot_network(network, tmp_path / "path.png", waypoints=[0, 2, 4, 7],
                                title="route"))
    assert _count(path, RED) > 30
    seen = _pixels(plot_network(network, tmp_path / "seen.png", visited={0, 1, 2, 3, 5}))
    assert _count(seen, GREEN) > 300 and _count(seen, PINK) > 300
    assert plt.get_fignums() == before  # no figures left registered
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deep", "path.png", "seen.png"]


def test_plot_graph(network: PipeNetwork, tmp_path: Path) -> None:
    out = plot_graph(network, tmp_path / "graph.png")
    img = _pixels(out)
    assert _count(img, RED) == 0
    with_path = _pixels(plot_graph(network, tmp_path / "graph.png", waypoints=[0, 2, 5, 9]))
    assert _count(with_path, RED) > 50
    assert [p.name for p in tmp_path.iterdir()] == ["graph.png"]  # replaced, no temp files
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask


def test_bad_waypoint(network: PipeNetwork, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="waypoint 99"):
        plot_network(network, tmp_path / "x.png", waypoints=[0, 99])
    with pytest.raises(ValueError):
        plot_graph(network, tmp_path / "y.png", waypoints=[-1])
    assert list(tmp_path.iterdir()) == []


def test_other_format_and_flat_network(tmp_path: Path) -> None:
    flat = PipeNetwork(D, (make_straight(0, np.zeros(3), X, 0.5, D),), (), (0, 0))
    assert plot_network(flat, tmp_path / "one.svg").read_text().lstrip().startswith("<?xml")
    _pixels(plot_graph(flat, tmp_path / "one.png", waypoints=[0]))


def test_generated_network(tmp_path: Path) -> None:
    gen = pytest.importorskip("piratenav.pipes.generate")
    config = pytest.importorskip("piratenav.pipes.config")
    net = gen.generate(config.NetworkConfig(closed=True), np.random.default_rng(3))
    straights = [e.index for e in net.elements if e.kind == "straight"][:5]
    _pixels(plot_network(net, tmp_path / "net.png", waypoints=straights,
                         visited=set(range(0, len(net.elements), 2))))
    _pixels(plot_graph(net, tmp_path / "graph.png", waypoints=straights))
