"""Airport figures on the local map [m]: the undirected taxiway graph with names (the paper's Fig. 1),
the turn-feasible directed graph (Fig. 2) and a route with its reference trajectory."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taxitest.airport.model import Airport, NodeKind
from taxitest.errors import InputError
from taxitest.reference import build_reference

_KIND_STYLE = {
    NodeKind.PARKING: ("tab:green", "s"),
    NodeKind.HANGAR: ("tab:olive", "s"),
    NodeKind.GATE: ("tab:cyan", "s"),
    NodeKind.HOLD_SHORT: ("tab:red", "D"),
    NodeKind.RUNWAY: ("black", "o"),
    NodeKind.INTERSECTION: ("tab:blue", "o"),
}


def _figure(size=(11, 9)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=size, dpi=150)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.grid(True, lw=0.3, alpha=0.5)
    return fig, ax


def check_figure_path(path: str | Path, flag: str) -> Path:
    """A figure file name whose extension matplotlib can write (png, pdf, svg, ...); else an InputError
    naming the flag, checked before any work is done."""
    from matplotlib.backend_bases import FigureCanvasBase

    path = Path(path)
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in formats:
        given = f"extension .{suffix}" if suffix else "no extension"
        raise InputError(f"{flag} {path}: {given}; expected one of .{', .'.join(formats)}")
    if path.is_dir():
        raise InputError(f"{flag} {path}: is a folder; expected a figure file name")
    return path


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def draw_runways(ax, airport: Airport) -> None:
    for rw in airport.runways:
        xy = airport.runway_xy(rw)
        width = rw.width_m or 30.0
        d = (xy[1] - xy[0]) / np.linalg.norm(xy[1] - xy[0])
        n = np.array([-d[1], d[0]]) * width / 2
        poly = np.array([xy[0] + n, xy[1] + n, xy[1] - n, xy[0] - n])
        ax.fill(poly[:, 0], poly[:, 1], color="0.85", zorder=0)
        for k, end in enumerate(rw.ends):
            ax.annotate(end.ident, xy[k] - d * (1 if k == 0 else -1) * 40, ha="center", va="center",
                        fontsize=8, weight="bold", color="0.3")


def draw_network(ax, airport: Airport, *, color="0.55", lw=0.8, names=True, label_kinds=None) -> None:
    """Edges (runway edges dark, derived links dashed), nodes by kind, and names of the labelled kinds."""
    from matplotlib.collections import LineCollection

    segs, styles = [], []
    for e in airport.edges:
        segs.append([airport.xy(e.a), airport.xy(e.b)])
        styles.append("dashed" if e.derived else "solid")
    cols = ["0.2" if e.runway else color for e in airport.edges]
    ax.add_collection(LineCollection(segs, colors=cols, linewidths=lw, linestyles=styles, zorder=1))
    label_kinds = label_kinds or {NodeKind.PARKING, NodeKind.HANGAR, NodeKind.GATE, NodeKind.HOLD_SHORT,
                                  NodeKind.RUNWAY}
    for kind, (c, m) in _KIND_STYLE.items():
        pts = [airport.xy(n.id) for n in airport.nodes.values() if n.kind == kind]
        if pts:
            pts = np.array(pts)
            ax.scatter(pts[:, 0], pts[:, 1], s=9, c=c, marker=m, label=kind.value, zorder=3)
    if names:
        for n in airport.nodes.values():
            if n.kind in label_kinds or (n.kind == NodeKind.INTERSECTION and n.name and n.name != n.id):
                p = airport.xy(n.id)
                ax.annotate(n.name, p, xytext=(2, 2), textcoords="offset points", fontsize=4.5, zorder=4)
    ax.autoscale()


def save_undirected_graph_plot(airport: Airport, path: Path) -> Path:
    """The taxiway graph with node names (the paper's Fig. 1)."""
    fig, ax = _figure()
    draw_runways(ax, airport)
    draw_network(ax, airport)
    ax.legend(loc="best", fontsize=7, markerscale=1.5)
    ax.set_title(f"{airport.icao}: taxiway graph ({len(airport.nodes)} nodes, {len(airport.edges)} edges)")
    return _save(fig, path)


def turn_graph_positions(airport: Airport, graph, offset_m: float = 4.0) -> dict:
    """Where to draw each directed-edge node: its edge's midpoint shifted offset_m to the right of travel."""
    pos = {}
    for node, data in graph.nodes(data=True):
        edge = data.get("edge")
        if edge is None:
            continue
        a, b = airport.xy(edge[0]), airport.xy(edge[1])
        d = b - a
        d = d / (np.linalg.norm(d) or 1.0)
        pos[node] = 0.5 * (a + b) + offset_m * np.array([d[1], -d[0]])
    return pos


def save_turn_graph_plot(airport: Airport, graph, path: Path, *, offset_m: float = 6.0) -> Path:
    """The turn-feasible directed graph (Fig. 2): a dot per directed edge beside its edge, an arrow per
    allowed move. Split nodes of tight edges (one per way of entering) are drawn in orange."""
    fig, ax = _figure()
    draw_runways(ax, airport)
    draw_network(ax, airport, color="0.8", lw=0.6, names=False)
    pos = turn_graph_positions(airport, graph, offset_m)
    src, dst = [], []
    for u, v in graph.edges():
        if u in pos and v in pos:
            src.append(pos[u])
            dst.append(pos[v])
    if src:
        src, dst = np.array(src), np.array(dst)
        ax.quiver(src[:, 0], src[:, 1], dst[:, 0] - src[:, 0], dst[:, 1] - src[:, 1], angles="xy",
                  scale_units="xy", scale=1, width=0.0012, headwidth=4, headlength=5, color="tab:purple",
                  alpha=0.6, zorder=2)
    plain = np.array([p for n, p in pos.items() if len(n) == 2])
    split = np.array([p for n, p in pos.items() if len(n) == 3])
    if len(plain):
        ax.scatter(plain[:, 0], plain[:, 1], s=3, c="tab:purple", zorder=3, label="directed edge (u→v)")
    if len(split):
        ax.scatter(split[:, 0], split[:, 1], s=6, c="tab:orange", zorder=4, label="tight edge, split by entry")
    ax.legend(loc="best", fontsize=7)
    q, lim = graph.graph.get("turn_radius_m"), graph.graph.get("max_turn_deg")
    ax.set_title(f"{airport.icao}: turn-feasible directed graph, q = {q:g} m, max turn {lim:g}° "
                 f"({len(pos)} nodes, {sum(1 for u, v in graph.edges() if u in pos and v in pos)} moves)")
    return _save(fig, path)


def save_route_plot(airport: Airport, route, path: Path, *, speed: float = 3.0, undirected: bool = True) -> Path:
    """The route on the map with its reference trajectory (fillets), the shortest undirected path for
    comparison, and a zoomed inset on the route's sharpest turn."""
    fig, ax = _figure()
    draw_runways(ax, airport)
    draw_network(ax, airport, names=True)
    if undirected and route.undirected_nodes and route.undirected_nodes != route.nodes:
        u = np.array([airport.xy(i) for i in route.undirected_nodes])
        ax.plot(u[:, 0], u[:, 1], color="tab:red", lw=2.5, alpha=0.35, ls="--", zorder=5,
                label=f"shortest undirected path ({route.undirected_length_m:.0f} m)")
    ax.plot(route.xy[:, 0], route.xy[:, 1], color="tab:blue", lw=1.0, marker=".", ms=3, zorder=6,
            label=f"route ({route.length_m:.0f} m)")
    ref = route.reference(speed)
    smp = ref.samples(0.2)
    ax.plot(smp.p[:, 0], smp.p[:, 1], color="tab:orange", lw=1.6, zorder=7,
            label=f"reference, q = {route.turn_radius_m:g} m "
                  f"({ref.length:.0f} m, {ref.duration:.0f} s at {speed:g} m/s)")
    if route.manoeuvres:
        for m in (m for m in route.manoeuvres if len(m.xy) > 1):  # a pivot turns in place
            towed = build_reference(m.xy, m.turn_radius_m, 1.0).samples(0.5).p
            ax.plot(towed[:, 0], towed[:, 1], color="tab:green", lw=2, ls=":", zorder=7)
        ax.plot([], [], color="tab:green", lw=2, ls=":",
                label="stand manoeuvre: " + "; ".join(map(str, route.manoeuvres)))
    ax.scatter(*route.xy[0], s=60, c="tab:green", marker="^", zorder=8, label=f"start {route.names[0]}")
    ax.scatter(*route.xy[-1], s=60, c="tab:red", marker="v", zorder=8, label=f"goal {route.names[-1]}")
    pad = 80.0
    lo, hi = route.xy.min(axis=0) - pad, route.xy.max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.legend(loc="best", fontsize=6.5)
    ax.set_title(f"{airport.icao}: {route.start} → {route.goal}, largest turn {route.max_turn_taken_deg:.0f}°")
    if route.turn_angles_deg:
        k = int(np.argmax(route.turn_angles_deg)) + 1 + route.taxi_span[0]
        c = route.xy[k]
        r = 3 * route.turn_radius_m + 10
        inset = ax.inset_axes([0.70, 0.02, 0.28, 0.28])
        inset.set_aspect("equal")
        inset.plot(route.xy[:, 0], route.xy[:, 1], color="tab:blue", lw=0.8, marker=".", ms=3)
        inset.plot(smp.p[:, 0], smp.p[:, 1], color="tab:orange", lw=1.4)
        inset.set_xlim(c[0] - r, c[0] + r)
        inset.set_ylim(c[1] - r, c[1] + r)
        turn = route.turn_angles_deg[k - 1 - route.taxi_span[0]]
        inset.set_title(f"{route.names[k]}: {turn:.0f}° fillet", fontsize=6)
        inset.tick_params(labelsize=5)
        ax.indicate_inset_zoom(inset, edgecolor="0.4")
    return _save(fig, path)
