"""What a place the user types means: a node's name, a runway end, or a node id.

The order, first match wins:
1. `id:NNN` is the node whose id is NNN, and nothing else;
2. a node's name (case, spaces, '_' and '-' do not matter: see fold_name);
3. a runway end written as the airport writes it, with or without a prefix: "28", "28L", "05",
   "RWY 28", "runway 5";
4. a node id written bare ("103"), when nothing above matched;
5. a runway end without its leading zero ("5" for "05"), when nothing above matched.
Numeric stand names are the rule at real airports, so a stand named "103" wins over the node whose
id is 103, and a node id "9" is not taken for runway end "09". When a bare word matches more than
one thing, the first is taken and an InputWarning says how to name the other. A node named after a
runway end ("RWY 28") and that end are one place.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from taxitest.airport.model import Airport, Node, NodeKind, RunwayEnd, fold_name, ident_key
from taxitest.errors import InputError, nearest_choice, warn_input

_DESIGNATOR = re.compile(r"^\s*(?P<prefix>(?:runway|rwy|rw)\s*)?(?P<ident>\d{1,2}[LRC]?)\s*$", re.IGNORECASE)
_ID_PREFIX = re.compile(r"^\s*id\s*:\s*", re.IGNORECASE)
_SUFFIX = re.compile(r"#[^#]+$")  # the "#id" an importer appends to a name that several nodes share


@dataclass(frozen=True)
class PlaceMatch:
    """A place found: its node, and the runway end when the words named one."""

    node: Node
    runway_end: RunwayEnd | None = None


def nearest_end_nodes(ends, xy) -> dict[str, str]:
    """Runway end ident -> node id, the rule for where a departure from an end enters its runway: each end
    (ident, position (2,) [m], ids of its runway's nodes) takes its nearest node that no nearer end took,
    so the two ends of a runway never share one. xy: node id -> position [m]."""
    wishes = sorted((float(np.linalg.norm(xy[i] - here)), ident, i) for ident, here, ids in ends for i in ids)
    chosen: dict[str, str] = {}
    taken = set()
    for _, ident, i in wishes:
        if ident not in chosen and i not in taken:
            chosen[ident] = i
            taken.add(i)
    return chosen


def runway_end_node(airport: Airport, end: RunwayEnd) -> str | None:
    """The node where a departure from a runway end enters the runway: the one the importer recorded,
    else the node named "RWY <ident>", else nearest_end_nodes over the runway nodes (those of the
    runway's edges and every node of kind runway); None: no runway node."""
    if end.node is not None and end.node in airport.nodes:
        return end.node
    wanted = fold_name(f"RWY {end.ident}")
    for n in airport.nodes.values():
        if fold_name(n.name) == wanted:
            return n.id
    on_any = {n.id for n in airport.nodes_of_kind(NodeKind.RUNWAY)}
    ends = []
    for rw in airport.runways:
        members = sorted({i for e in airport.edges if e.runway == rw.name for i in (e.a, e.b)} | on_any)
        ends += [(e.ident, here, members) for e, here in zip(rw.ends, airport.runway_xy(rw))]
    xy = {i: airport.xy(i) for _, _, ids in ends for i in ids}
    return nearest_end_nodes(ends, xy).get(end.ident)


def _runway_ends(airport: Airport, text: str) -> tuple[RunwayEnd | None, RunwayEnd | None]:
    """(end written as the airport writes it, or with a prefix; end matched only without its leading zero)."""
    m = _DESIGNATOR.match(text)
    if not m:
        return None, None
    ident = m.group("ident").upper()
    ends = [e for rw in airport.runways for e in rw.ends]
    exact = next((e for e in ends if e.ident.upper() == ident), None)
    loose = next((e for e in ends if ident_key(e.ident) == ident_key(ident)), None)
    if exact is not None:
        return exact, None
    if m.group("prefix"):
        return loose, None
    return None, loose


def _describe_node(n: Node) -> str:
    what = "stand" if n.kind.is_stand else "node"
    return f"{what} {n.name!r} (id {n.id})" if n.name and n.name != n.id else f"node id {n.id}"


def _end_place(airport: Airport, end: RunwayEnd, text: str) -> PlaceMatch:
    node = runway_end_node(airport, end)
    if node is None:
        raise InputError(f"{airport.icao}: runway end {end.ident} ({text!r}) has no node on the taxi network")
    return PlaceMatch(airport.nodes[node], end)


def find_place(airport: Airport, text: str) -> PlaceMatch:
    """The place a user's words name (see the module docstring); unknown -> InputError with a hint."""
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"{airport.icao}: empty place name; expected a stand or node name, a runway end or id:NNN")
    if _ID_PREFIX.match(text):
        wanted = _ID_PREFIX.sub("", text).strip()
        if wanted in airport.nodes:
            return PlaceMatch(airport.nodes[wanted])
        raise InputError(f"{airport.icao}: no node has id {wanted!r} ({text!r})")

    key = fold_name(text)
    named = [n for n in airport.nodes.values() if fold_name(n.name) == key]
    if len(named) > 1:
        ids = ", ".join(f"id:{n.id}" for n in named)
        raise InputError(f"{airport.icao}: {len(named)} nodes are named {text!r}; write one of {ids}")
    exact_end, loose_end = _runway_ends(airport, text)
    by_id = airport.nodes.get(text.strip())
    if by_id is None:
        by_id = next((n for n in airport.nodes.values() if fold_name(n.id) == key), None)

    candidates: list[PlaceMatch] = []
    if named:
        candidates.append(PlaceMatch(named[0]))
    if exact_end is not None:
        candidates.append(_end_place(airport, exact_end, text))
    if by_id is not None:
        candidates.append(PlaceMatch(by_id))
    if loose_end is not None:
        candidates.append(_end_place(airport, loose_end, text))
    if not candidates:
        raise _unknown(airport, text)

    chosen = candidates[0]
    others = []
    for c in candidates[1:]:
        if c.node.id == chosen.node.id:
            if chosen.runway_end is None and c.runway_end is not None:
                chosen = PlaceMatch(chosen.node, c.runway_end)  # "RWY 28" names the node and the end
            continue
        if c.runway_end is not None and all(o.runway_end is not c.runway_end for o in others):
            others.append(c)
        elif c.runway_end is None and all(o.node.id != c.node.id for o in others):
            others.append(c)
    if others:
        taken = (f"runway end {chosen.runway_end.ident} (node {chosen.node.name or chosen.node.id!r})"
                 if chosen.runway_end is not None else _describe_node(chosen.node))
        hints = []
        for o in others:
            if o.runway_end is not None:
                hints.append(f"for runway end {o.runway_end.ident} write 'RWY {o.runway_end.ident}'")
            else:
                hints.append(f"for {_describe_node(o.node)} write 'id:{o.node.id}'")
        warn_input(f"{airport.icao}: {text!r} is taken as {taken}; {'; '.join(hints)}")
    return chosen


def _unknown(airport: Airport, text: str) -> InputError:
    """The error for words that name nothing: a close name, the runway ends, or how to add runways."""
    key = fold_name(text)
    shared = [n for n in airport.nodes.values() if fold_name(_SUFFIX.sub("", n.name)) == key]
    if shared:
        listed = ", ".join(repr(n.name) for n in shared[:8]) + (" …" if len(shared) > 8 else "")
        return InputError(f"{airport.icao}: {len(shared)} nodes share the name {text!r}; write one of {listed}")
    if _DESIGNATOR.match(text):
        if not airport.runways:
            return InputError(
                f"{airport.icao}: no runway end {text!r}: this airport has no runway data; import it with "
                "--runways FILE (an OurAirports runways.csv or an apt.dat with runway rows)"
            )
        ends = ", ".join(e.ident for rw in airport.runways for e in rw.ends)
        return InputError(f"{airport.icao}: no runway end or node named {text!r}; the runway ends are {ends}")
    names = sorted({n.name for n in airport.nodes.values() if n.name})
    hint = nearest_choice(text, names)
    more = (f"; did you mean {hint!r}?" if hint
            else f"; named nodes: {', '.join(names[:12])}{' …' if len(names) > 12 else ''}")
    return InputError(f"{airport.icao}: no node named {text!r}{more}")
