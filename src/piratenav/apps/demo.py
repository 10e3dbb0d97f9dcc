"""The demo job: a seeded random network, its route (§5.2), and the top level (§4.1, §4.4)
driving it with the best controller available for each situation — the shipped policies where
they exist (clamp drive), the scripted moves elsewhere (rotate, turn) and as the fallback — with
pictures, a video and ``summary.json``."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from piratenav.sim.render import VideoSettings

#: The demo network's segments unless given.
DEMO_SEGMENTS = 3
#: The demo network's straights per segment (first, fewest, most) unless any is given: long
#: straight runs, so the learned clamp drive has room.
DEMO_LENGTHS = {"first_length": 8, "min_length": 6, "max_length": 10}
VIDEO_NAME = "demo.mp4"


@dataclass(frozen=True)
class DemoOptions:
    """What the demo runs on; ``network`` holds ``NetworkConfig`` options (``None``: default)."""

    out: Path = Path("runs/demo")
    seed: int = 0
    network: Mapping[str, Any] = field(default_factory=dict)
    preset: str | None = None
    wide: bool = False
    rotation: int = 0
    video: bool = True
    #: Frame size and rate of the video (default 512×240 at 10 fps; ``HD``: 1280×720 at 30).
    video_settings: VideoSettings = field(default_factory=VideoSettings)
    scripted: bool = False  # the scripted moves everywhere: the baseline, no learned option


@dataclass(frozen=True)
class DemoResult:
    """``summary``: the one-line JSON the CLI prints; ``detail``: ``summary.json``."""

    summary: dict[str, Any]
    detail: dict[str, Any]

    @property
    def success(self) -> bool:
        return bool(self.summary["success"])


def demo_network_options(given: Mapping[str, Any]) -> dict[str, Any]:
    """``given`` with the demo's defaults filled in: :data:`DEMO_SEGMENTS` segments and, when no
    length is given, :data:`DEMO_LENGTHS`."""
    options = dict(given)
    if options.get("segments") is None:
        options["segments"] = DEMO_SEGMENTS
    if all(options.get(k) is None for k in DEMO_LENGTHS):
        options.update(DEMO_LENGTHS)
    return options


def run_demo(options: DemoOptions) -> DemoResult:
    """Run the demo into ``options.out``: ``network.json``, ``network.png`` (with the route),
    ``graph.png``, ``network.stl``, ``demo.mp4`` (unless ``video`` is off), ``summary.json``."""
    from piratenav.apps.gl import select_gl_backend

    if options.video:
        select_gl_backend()
    from piratenav.apps.network import make_network, write_pictures
    from piratenav.hierarchy import build_registry, run_hierarchy
    from piratenav.apps.video import VideoRecorder, narrate
    from piratenav.pipes.planning import plan_route
    from piratenav.robot.clamping import check_clamping_range
    from piratenav.sim.render import check_rendering, check_video_path

    out = Path(options.out)
    video = out / VIDEO_NAME
    check_video_path(video)
    net = make_network(options.seed, demo_network_options(options.network), preset=options.preset,
                       wide=options.wide, rotation=options.rotation)
    check_clamping_range(net)  # before anything is written
    if options.video:
        check_rendering()
    route = plan_route(net)
    registry = build_registry(learned=not options.scripted)
    net.save(out / "network.json")
    write_pictures(net, out / "network.png", out / "network.stl", out / "graph.png",
                   waypoints=[w.index for w in route.waypoints])
    settings = options.video_settings
    recorder = VideoRecorder(video, settings, option="top level") if options.video else None
    with recorder or contextlib.nullcontext():
        result = run_hierarchy(net, seed=options.seed,
                               registry=narrate(registry, recorder) if recorder else registry,
                               on_frame=recorder, frame_every=settings.frame_every)
    summary = {
        "out": str(out), "seed": options.seed, "controller": "hierarchy", **net.summary(),
        "route_to": route.target, "route_elements": len(route.elements),
        "success": result.success, "reason": result.reason,
        "sim_time": round(result.sim_time, 2), "distance": round(result.distance, 3),
        "elements_visited": len(result.elements_visited),
        "options": result.options(), "fallbacks": result.fallbacks,
        "learned_distance": round(result.learned_distance, 3),
        "learned_share": round(result.learned_share, 3),
        "option_choice": result.registry,
        "video": str(video) if options.video else None,
    }
    detail = {**summary, "option_why": result.why, "log": [r.to_dict() for r in result.log],
              "problems": result.problems[:5]}
    (out / "summary.json").write_text(json.dumps(detail, indent=1) + "\n")
    return DemoResult(summary, detail)
