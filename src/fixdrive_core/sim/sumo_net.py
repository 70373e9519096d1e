"""A scenario's road layout as an Eclipse SUMO network (plain XML through ``netconvert``).

The network repeats the built-in simulator's geometry (``fixdrive_core.sim.roads``) in the
same coordinates, so a SUMO position projects onto the same route tables:

* a straight road is one edge ``fwd0`` from (0, 0) to (length, 0) and, with opposite lanes,
  one edge ``opp0`` back (split into ``fwd1``, ``opp1``, ... at crosswalks when pedestrians
  walk); SUMO places lanes to the right of the edge line and numbers them from the right
  (lane 0 = rightmost), the scenario's convention;
* a 4-way or T junction is a node ``C`` at the origin whose shape is the junction square
  ``|x|, |y| ≤ h`` (``roads.JUNCTION_MARGIN_M``), and per arm an edge ``{arm}_in`` towards it
  and ``{arm}_out`` away from it, ``arm_length_m`` long. The node type carries the
  right-of-way: ``traffic_light`` when an approach has a light (the programme is set at run
  time from the scenario's phases, ``traffic_light_phases``), ``allway_stop`` when every
  approach has a stop sign, ``priority_stop`` with the signed arms at a lower edge priority
  when some have, ``priority`` otherwise (SUMO's netconvert rules pick the major road);
* when a scenario has pedestrians, every edge gets a sidewalk and every crosswalk becomes a
  SUMO crossing with priority (SUMO's vehicles yield to people on it), at the junction's
  crosswalk arms or at a node half a crosswalk before a straight road's crosswalk centre.

``netconvert`` comes with the ``eclipse-sumo`` package; a built network is kept per
geometry in one temporary folder per process.
"""

from __future__ import annotations

import atexit
import hashlib
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..scenarios import schema as S
from .roads import ARM_ROTATION, CROSSWALK_WIDTH_M, JUNCTION_MARGIN_M, _exit_arm

__all__ = ["SumoNetwork", "build_network", "netconvert_binary", "traffic_light_phases", "work_dir", "ARMS", "SIDEWALK_WIDTH_M"]

ARMS = ("south", "east", "north", "west")
SIDEWALK_WIDTH_M = 2.0
_CACHE: dict[tuple[int, str], "SumoNetwork"] = {}
_DIR: dict[int, str] = {}


@dataclass(frozen=True)
class SumoNetwork:
    """A built network: the ``.net.xml`` file and what the run needs to know about it.

    ``walkers``: the edges have sidewalks (lane 0, so a road lane k is SUMO lane k + 1) and the
    crosswalks are SUMO crossings; ``cuts_m``: where a straight road is split into segments
    (one node per crosswalk, which holds the crossing).
    """

    net_file: str
    kind: str  # "straight" | "four_way" | "t_junction"
    node_type: str  # the junction's SUMO type ("" on a straight road)
    arms: tuple[str, ...]
    tls_id: str | None  # the junction's traffic-light id when it has lights
    walkers: bool = False
    cuts_m: tuple[float, ...] = ()
    length_m: float = 0.0  # a straight road's length; a junction arm's
    setback_m: tuple[tuple[str, float], ...] = ()  # per junction arm: how much shorter than the arm its edges are

    def arm_edge_m(self, arm: str) -> float:
        """The length of an arm's SUMO edges."""
        return self.length_m - dict(self.setback_m).get(arm, 0.0)

    @property
    def lane_shift(self) -> int:
        return 1 if self.walkers else 0

    def edges(self, route: S.Route) -> tuple[str, ...] | None:
        """The SUMO edges a road route drives (``None``: a crossing, which is a walk)."""
        if route.crossing or route.crossing_m is not None:
            return None
        if self.kind == "straight":
            k = len(self.cuts_m) + 1
            return tuple(f"opp{j}" for j in reversed(range(k))) if route.opposite else tuple(f"fwd{j}" for j in range(k))
        return (f"{route.arm}_in", f"{_exit_arm(route.arm, route.movement)}_out")

    def straight_start(self, edges: tuple[str, ...], front_m: float, opposite: bool) -> tuple[tuple[str, ...], float]:
        """The segments from the one holding arc length ``front_m`` on, and the position on it."""
        bounds = (0.0, *self.cuts_m, self.length_m)
        x = self.length_m - front_m if opposite else front_m
        j = next((j for j in range(len(bounds) - 1) if x <= bounds[j + 1]), len(bounds) - 2)
        pos = (bounds[j + 1] - x) if opposite else (x - bounds[j])
        seg = len(bounds) - 2 - j if opposite else j
        return edges[seg:], min(max(pos, 0.1), bounds[j + 1] - bounds[j] - 0.1)

    def walk(self, route: S.Route, lanes: int) -> tuple[str, float, str, float]:
        """A crossing route as a SUMO walk: (start edge, position, end edge, position).

        ``from_left`` False starts on the right of the road (the forward lanes' or the
        approach's sidewalk), as ``roads`` draws the crossing path.
        """
        if self.kind == "straight":
            c = route.crossing_m if route.crossing_m is not None else self.length_m / 2
            j = min(range(len(self.cuts_m)), key=lambda k: abs(self.cuts_m[k] - c)) + 1
            seg = (self.cuts_m + (self.length_m,))[j] - self.cuts_m[j - 1]
            right, left = (f"fwd{j}", 0.5), (f"opp{j}", seg - 0.5)
        else:
            right, left = (f"{route.arm}_in", self.arm_edge_m(route.arm) - 0.5), (f"{route.arm}_out", 0.5)
        a, b = (left, right) if route.from_left else (right, left)
        return a[0], a[1], b[0], b[1]


def netconvert_binary() -> str:
    """The ``netconvert`` of the ``eclipse-sumo`` package (or ``$SUMO_HOME/bin``)."""
    try:
        import sumo  # eclipse-sumo

        home = sumo.SUMO_HOME
    except ImportError:
        home = os.environ.get("SUMO_HOME", "")
    exe = Path(home) / "bin" / "netconvert"
    if not exe.exists():
        raise FileNotFoundError(
            "netconvert was not found: install the sumo extra (pip install -e \".[sumo]\", which brings eclipse-sumo) or set SUMO_HOME"
        )
    return str(exe)


def _rot(x: float, y: float, angle: float) -> tuple[float, float]:
    c, s = math.cos(angle), math.sin(angle)
    return (x * c - y * s, x * s + y * c)


def _fmt(p: tuple[float, float]) -> str:
    return f"{p[0]:.3f},{p[1]:.3f}"


def _plain_xml(lay: S.StraightLayout | S.JunctionLayout, walkers: bool) -> tuple[str, str, str, tuple[str, ...], str, tuple[float, ...]]:
    """(nodes, edges, node type, arms, junction id, straight-road cuts) of the layout's plain-XML network."""
    speed = lay.speed_limit_kmh / 3.6
    w = lay.lane_width_m
    # sidewalks (and the crossings' walking areas) only where someone walks: lane indices stay the road's otherwise
    side = f' sidewalkWidth="{SIDEWALK_WIDTH_M}"' if walkers else ""
    if isinstance(lay, S.StraightLayout):
        # a crossing sits beside its node, on the downstream segments: the node is half a crosswalk before its centre
        cuts = tuple(sorted(c - lay.crosswalk_width_m / 2 for c in lay.crosswalks_m)) if walkers else ()
        xs = (0.0, *cuts, lay.length_m)
        nodes = [f'<node id="n{j}" x="{x:.3f}" y="0" type="priority"/>' for j, x in enumerate(xs)]
        edges = []
        for j in range(len(xs) - 1):
            edges.append(f'<edge id="fwd{j}" from="n{j}" to="n{j + 1}" numLanes="{lay.lanes}" speed="{speed:.4f}" width="{w:.3f}"{side}/>')
            if lay.opposite_lanes:
                edges.append(f'<edge id="opp{j}" from="n{j + 1}" to="n{j}" numLanes="{lay.opposite_lanes}" speed="{speed:.4f}" width="{w:.3f}"{side}/>')
        return "\n".join(nodes), "\n".join(edges), "", (), "", cuts
    h = lay.lanes * w + JUNCTION_MARGIN_M
    arms = tuple(a for a in ARMS if not (lay.kind == "t_junction" and a == lay.missing_arm))
    present_signs = [a for a in arms if a in lay.stop_signs]
    if any(a in lay.lights for a in arms):
        node_type = "traffic_light"
    elif present_signs and len(present_signs) == len(arms):
        node_type = "allway_stop"
    elif present_signs:
        node_type = "priority_stop"
    else:
        node_type = "priority"
    square = " ".join(_fmt(p) for p in ((-h, -h), (h, -h), (h, h), (-h, h)))
    # with crossings netconvert draws the junction itself (its shape must hold the crossings)
    shape = "" if walkers else f' shape="{square}"'
    nodes = [f'<node id="C" x="0" y="0" type="{node_type}"{shape}/>']
    edges = []
    for arm in arms:
        end = _rot(0.0, -h - lay.arm_length_m, ARM_ROTATION[arm])
        # a crosswalk arm's edges end at its stop line, so SUMO's crossing (inside the junction's
        # shape) lies where the scenario's crosswalk is, and its vehicles stop where ours do
        edge_end = _rot(0.0, -h - crosswalk_setback(lay, arm, walkers), ARM_ROTATION[arm])
        nodes.append(f'<node id="{arm}_end" x="{end[0]:.3f}" y="{end[1]:.3f}" type="dead_end"/>')
        prio = 1 if (node_type == "priority_stop" and arm in lay.stop_signs) else 2
        # the edge's own shape stops at the junction square, so SUMO's lane is the arm exactly
        edges.append(
            f'<edge id="{arm}_in" from="{arm}_end" to="C" numLanes="{lay.lanes}" speed="{speed:.4f}" width="{w:.3f}" priority="{prio}" '
            f'shape="{_fmt(end)} {_fmt(edge_end)}"{side}/>'
        )
        edges.append(
            f'<edge id="{arm}_out" from="C" to="{arm}_end" numLanes="{lay.lanes}" speed="{speed:.4f}" width="{w:.3f}" priority="{prio}" '
            f'shape="{_fmt(edge_end)} {_fmt(end)}"{side}/>'
        )
    return "\n".join(nodes), "\n".join(edges), node_type, arms, "C", ()


def crosswalk_setback(lay: S.JunctionLayout, arm: str, walkers: bool) -> float:
    """How far before the junction square an arm's SUMO edges end (``roads._stop_line_setback``
    on an arm with a SUMO crossing, 0 elsewhere)."""
    return CROSSWALK_WIDTH_M + 2.0 if walkers and arm in lay.crosswalks else 0.0


def _connections(lay: S.StraightLayout | S.JunctionLayout, arms: tuple[str, ...], walkers: bool, cuts: tuple[float, ...], shift: int) -> str:
    """Lane k turns into lane k of the exit arm (``roads._junction_route``'s turns), every
    movement from every lane; the crosswalks as prioritised crossings (SUMO's vehicles yield)."""
    out = []
    if isinstance(lay, S.StraightLayout):
        for j in range(len(cuts)):
            crossed = f"fwd{j + 1} opp{j + 1}" if lay.opposite_lanes else f"fwd{j + 1}"
            out.append(f'<crossing node="n{j + 1}" edges="{crossed}" priority="true" width="{lay.crosswalk_width_m:.3f}"/>')
        return "\n".join(out)
    for arm in arms:
        for movement in ("right", "straight", "left"):
            exit_arm = _exit_arm(arm, movement)
            if exit_arm not in arms:
                continue
            for k in range(lay.lanes):
                out.append(f'<connection from="{arm}_in" to="{exit_arm}_out" fromLane="{k + shift}" toLane="{k + shift}"/>')
        if walkers and arm in lay.crosswalks:
            out.append(f'<crossing node="C" edges="{arm}_in {arm}_out" priority="true" width="{CROSSWALK_WIDTH_M}"/>')
    return "\n".join(out)


def work_dir() -> Path:
    """This process's folder for networks and demand files (a temporary folder, made once per
    process: forked pool workers must not write into their parent's, or two of them would
    build the same network file at once and one would read it half-written)."""
    pid = os.getpid()
    if pid not in _DIR:
        _DIR[pid] = tempfile.mkdtemp(prefix=f"fixdrive-sumo-{pid}-")
        atexit.register(shutil.rmtree, _DIR[pid], True)
    return Path(_DIR[pid])


def build_network(lay: S.StraightLayout | S.JunctionLayout, walkers: bool = False) -> SumoNetwork:
    """The layout's ``.net.xml`` (built with netconvert once per geometry and process);
    ``walkers``: with sidewalks and the crosswalks as crossings."""
    walkers = walkers and bool(lay.crosswalks_m if isinstance(lay, S.StraightLayout) else lay.crosswalks)
    key = hashlib.sha256((lay.model_dump_json() + str(walkers)).encode()).hexdigest()[:16]
    hit = _CACHE.get((os.getpid(), key))
    if hit is not None and os.path.exists(hit.net_file):
        return hit
    folder = work_dir()
    nodes, edges, node_type, arms, jid, cuts = _plain_xml(lay, walkers)
    (folder / f"{key}.nod.xml").write_text(f"<nodes>\n{nodes}\n</nodes>\n")
    (folder / f"{key}.edg.xml").write_text(f'<edges spreadType="right">\n{edges}\n</edges>\n')
    (folder / f"{key}.con.xml").write_text(f"<connections>\n{_connections(lay, arms, walkers, cuts, 1 if walkers else 0)}\n</connections>\n")
    net = folder / f"{key}.net.xml"
    cmd = [
        netconvert_binary(),
        "--node-files", str(folder / f"{key}.nod.xml"),
        "--edge-files", str(folder / f"{key}.edg.xml"),
        "--connection-files", str(folder / f"{key}.con.xml"),
        "--output-file", str(net),
        # the scenario's coordinates as they are (netconvert would move the network to the origin)
        "--offset.disable-normalization", "true",
        "--no-turnarounds", "true",
        "--tls.default-type", "static",
        "--default.lanewidth", f"{lay.lane_width_m:.3f}",
        "--junctions.corner-detail", "8",
        "--no-warnings", "true",
        "--seed", "0",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0 or not net.exists():
        raise RuntimeError(f"netconvert failed for the {lay.kind} layout: {done.stderr.strip()[:800]}")
    kind = "straight" if isinstance(lay, S.StraightLayout) else lay.kind
    length = lay.length_m if isinstance(lay, S.StraightLayout) else lay.arm_length_m
    setback = () if isinstance(lay, S.StraightLayout) else tuple((a, crosswalk_setback(lay, a, walkers)) for a in arms)
    result = SumoNetwork(str(net), kind, node_type, arms, jid if node_type == "traffic_light" else None, walkers, cuts, length, setback)
    _CACHE[(os.getpid(), key)] = result
    return result


def traffic_light_phases(links: list[tuple[str, str]], colour_at, horizon_s: float, step_s: float = 0.1) -> list[tuple[float, str]]:
    """SUMO phases ``(duration_s, state)`` that repeat the scenario's per-arm light plans up to ``horizon_s``.

    ``links``: per SUMO link index, its (approach arm, movement); ``colour_at(arm, t)`` the
    arm's colour name at ``t`` (``None`` for an arm without a light). The arms' plans may have
    different cycles, so the programme is not a cycle but the run's whole sequence: one
    phase between consecutive colour changes of any arm (times on SUMO's step). Green is
    ``G`` (priority), except a left turn facing a green oncoming arm, which is ``g`` (green,
    yield: SUMO's permissive left); an arm without a light is ``o`` (no signal, yield).
    """
    n_steps = int(math.ceil(horizon_s / step_s)) + 1
    phases: list[tuple[float, str]] = []
    last = None
    count = 0
    for k in range(n_steps):
        t = k * step_s
        state = _link_state(links, colour_at, t)
        if state != last and last is not None:
            phases.append((count * step_s, last))
            count = 0
        last = state
        count += 1
    phases.append((count * step_s + 3600.0, last))  # the last one holds past the run's end
    # SUMO drops a vehicle at insertion when its link "never switches to green" (a light red for
    # the whole run, S1's cross street): a green phase after the run's end, never reached, keeps it
    if any(c in "ry" for c in last):
        phases.append((1.0, "G" * len(last)))
    return phases


_OPPOSITE = {"south": "north", "north": "south", "east": "west", "west": "east"}


def _link_state(links, colour_at, t: float) -> str:
    chars = []
    for arm, movement in links:
        c = colour_at(arm, t)
        if c is None:
            chars.append("o")
        elif c == "green":
            chars.append("g" if movement == "left" and colour_at(_OPPOSITE[arm], t) == "green" else "G")
        elif c == "yellow":
            chars.append("y")
        elif c == "red":
            chars.append("r")
        else:  # black / unknown: the light is out
            chars.append("o")
    return "".join(chars)
