"""A seeded mutator of taxitest's inputs: the shipped scenario files, --set values, CLI arguments and
the project's airport file (airports/KLAF.geojson).

Every mutant says whether it is nonsense: a value no valid input may hold (NaN, ±inf, 1e300, a boolean
or a string where a number goes, an unknown key, bytes that are not UTF-8, nesting past the limit, a
pipe or a device as a file). A nonsense mutant must never exit 0. Any other mutant (a plausible change:
a number scaled, a key removed, a line cut) may exit 0, 1 or 2; none may raise a traceback.

The same seed gives the same mutants, so a finding is reproduced from its seed and label.
"""

from __future__ import annotations

import copy
import json
import math
import random
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((REPO / "scenarios").rglob("*.toml"))
AIRPORT_FILE = REPO / "airports" / "KLAF.geojson"
ROUTE = ("Purdue University Hangar 1", "RWY 28")  # a route of KLAF that the airport mutants try

NONSENSE_NUMBERS = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e30, -1e30)
# --set values that no numeric key accepts (as TOML they are NaN, ±inf, out of range, or not numbers)
NONSENSE_NUMBER_TEXT = ("nan", "-nan", "inf", "+inf", "-inf", "1e999", "-1e999", "1e300", "-1e300", "true", "false",
                        '"3"', "[1, 2]", "{a = 1}", "0x7fffffffffffffff", "1e30", "[" * 40 + "1" + "]" * 40)
# what no string key accepts
NONSENSE_STRING_TEXT = ("nan", "inf", "true", "[]", "{}", "3", '"a\\u0000b"', '"' + "x" * 20_000 + '"')
# keys of the sensing tables (issue 13) that take numbers; "region" is a [[surface.regions]] entry
SENSING_KEYS = {
    "sensors": ("gnss_sigma_m", "gnss_bias_walk_m_per_sqrt_s", "gnss_rate_hz", "gnss_latency_s",
                "gnss_velocity_sigma_m_s", "heading_sigma_deg", "heading_rate_hz", "yaw_rate_sigma_deg_s",
                "yaw_rate_bias_deg_s", "yaw_rate_rate_hz", "speed_sigma_m_s", "speed_bias_m_s", "speed_rate_hz",
                "ekf_accel_noise", "ekf_yaw_accel_noise"),
    "actuation": ("delay_s", "throttle_rate", "brake_rate", "steer_rate_deg_s", "force_rate", "torque_rate"),
    "surface": ("friction_factor", "rolling_factor"),
    "region": ("friction_factor", "radius_m", "center[0][0]", "center[0][1]"),
    "loading": ("payload_kg", "payload_forward_m", "payload_right_m", "fuel_fraction"),
}
NONSENSE_BOOL_TEXT = ("1", "0", "nan", '"yes"', "[]")
ODD_STRINGS = ("", " ", "x" * 10_000, "\udcff", "../../etc", "/", "RWY 99", "id:99999", "28L", "名前", "a\tb", "-x",
               "Purdue University Hangar 1", "RWY 28", "RWY 10", "10/28", "Main_Term", "0", "9")


@dataclass
class Mutant:
    label: str  # what was changed (with the seed, enough to reproduce it)
    argv: list[str]  # the taxitest command line; "{dir}" stands for the case's folder
    files: dict[str, bytes] = field(default_factory=dict)  # written into the case's folder first
    nonsense: bool = False  # True: exit 0 would be a false verdict
    special: str | None = None  # "fifo": files[...] names a FIFO to make instead of a file
    results: str | None = None  # a run's results folder ("{dir}/out"): its verdict must match its exit code


def toml_text(data: dict) -> str:
    """TOML for any mix of tables, lists and scalars: one line per top-level key, inline tables below."""
    return "".join(f"{_key(k)} = {_value(v)}\n" for k, v in data.items())


def _key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "_-" for c in k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are TOML basic-string escapes
    if isinstance(v, list):
        return "[" + ", ".join(_value(i) for i in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(i)}" for k, i in v.items()) + "}"
    raise TypeError(type(v))


def leaves(value, path=()):
    """(path, value) of every scalar in nested dicts and lists."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from leaves(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from leaves(v, path + (i,))
    else:
        yield path, value


def dotted(path) -> str:
    text = ""
    for p in path:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else p)
    return text


def _set(data, path, value):
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _delete(data, path):
    node = data
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class Mutator:
    def __init__(self, seed: int):
        self.seed = seed
        self.rng = random.Random(seed)
        self.scenarios = [(p, tomllib.loads(p.read_text())) for p in SCENARIOS]
        self.airport = json.loads(AIRPORT_FILE.read_text())

    # -- scenario files -------------------------------------------------------------------------
    def scenario(self) -> Mutant:
        path, data = self.rng.choice(self.scenarios)
        data = copy.deepcopy(data)
        kind = self.rng.choice(("value", "value", "value", "set", "set", "text", "structure", "sensing"))
        return getattr(self, f"_scenario_{kind}")(path, data)

    def _scenario_sensing(self, path, data) -> Mutant:
        """A key of [sensors], [actuation], [surface] (or one of its regions) or [loading] added to any scenario,
        in the file or by --set: nonsense (NaN, ±inf, huge, a boolean, a string, a list) or a plausible number."""
        table = self.rng.choice(list(SENSING_KEYS))
        key = self.rng.choice(SENSING_KEYS[table])
        if table == "sensors":
            data["sensors"] = {"type": "noisy"}
        if table == "region":
            data.setdefault("surface", {})["regions"] = [{"condition": "icy", "center": [[0.0, 0.0]], "radius_m": 5.0}]
            table, key = "surface.regions[0]", key
        r = self.rng.random()
        if r < 0.6:
            value, nonsense = self.rng.choice(NONSENSE_NUMBERS + (True, False, "3", [1.0], {"v": 1.0})), True
        else:
            value, nonsense = self.rng.choice((0.0, 0.05, 0.5, 1.0, 2.0, 10.0)), False
        dotted_key = f"{table}.{key}"
        if self.rng.random() < 0.5 and "[" not in key:
            node = data
            for part in table.replace("[0]", "").split("."):
                node = node.setdefault(part, {}) if isinstance(node, dict) else node[0]
            node = node[0] if isinstance(node, list) else node
            node[key] = value
            return Mutant(f"{path.name}: {dotted_key} = {value!r}", self._argv(), {"s.toml": toml_text(data).encode()},
                          nonsense)
        item = f"{dotted_key}={_value(value)}"
        return Mutant(f"{path.name}: --set {item[:80]}", self._argv("--set", item),
                      {"s.toml": toml_text(data).encode()}, nonsense)

    def _argv(self, *extra) -> list[str]:
        return ["run", "{dir}/s.toml", "--check", *extra]

    def _scenario_value(self, path, data) -> Mutant:
        where, old = self.rng.choice(list(leaves(data)))
        label = f"{path.name}: {dotted(where)} = "
        r = self.rng.random()
        if _is_number(old):
            if r < 0.45:
                new, nonsense = self.rng.choice(NONSENSE_NUMBERS), True
            elif r < 0.55:
                new, nonsense = self.rng.choice((True, False, "3", [old], {"v": old})), True
            else:
                nonsense = False
                if isinstance(old, float):
                    new = old * self.rng.choice((0.0, -1.0, 0.5, 2.0, 10.0, 1e3))
                else:
                    new = old + self.rng.choice((-1000, -1, 1, 1000))
        elif isinstance(old, bool):
            new, nonsense = (self.rng.choice((1, 0.0, "true", math.nan)), True) if r < 0.5 else (not old, False)
        else:  # a string
            new, nonsense = (self.rng.choice((1.5, math.nan, True, ["x"])), True) if r < 0.4 else \
                (self.rng.choice(ODD_STRINGS), False)
        _set(data, where, new)
        return Mutant(label + repr(new)[:60], self._argv(), {"s.toml": toml_text(data).encode()}, nonsense)

    def _scenario_set(self, path, data) -> Mutant:
        where, old = self.rng.choice(list(leaves(data)))
        key = dotted(where)
        if _is_number(old):
            text = self.rng.choice(NONSENSE_NUMBER_TEXT)
        elif isinstance(old, bool):
            text = self.rng.choice(NONSENSE_BOOL_TEXT)
        else:
            text = self.rng.choice(NONSENSE_STRING_TEXT)
        if self.rng.random() < 0.15:  # a key that does not exist
            key = key + self.rng.choice(("x", ".extra", "[0]", "[99].x"))
        item = f"{key}={text}"
        return Mutant(f"{path.name}: --set {item[:80]}", self._argv("--set", item),
                      {"s.toml": toml_text(data).encode()}, True)

    def _scenario_structure(self, path, data) -> Mutant:
        r = self.rng.random()
        if r < 0.3:
            where, _ = self.rng.choice(list(leaves(data)))
            _delete(data, where)
            return Mutant(f"{path.name}: without {dotted(where)}", self._argv(), {"s.toml": toml_text(data).encode()})
        if r < 0.5:
            table = self.rng.choice([k for k, v in data.items() if isinstance(v, dict)] or [None])
            target = data[table] if table else data
            target[self.rng.choice(("extra", "sped", "horizn", "Type"))] = 1.0
            return Mutant(f"{path.name}: unknown key in {table or 'top'}", self._argv(),
                          {"s.toml": toml_text(data).encode()}, True)
        if r < 0.7:
            n = self.rng.choice((51, 200, 1000))
            data["obstacles"] = [{"xy": [float(i), 0.0]} for i in range(n)]
            return Mutant(f"{path.name}: {n} obstacles", self._argv(), {"s.toml": toml_text(data).encode()}, True)
        if r < 0.85:
            depth = self.rng.choice((33, 100, 600, 5000))
            if self.rng.random() < 0.5:
                where, text = "array", toml_text(data) + f"deep = {'[' * depth}{']' * depth}\n"
            else:
                where, text = "dotted table", toml_text(data) + "[x" + ".x" * depth + "]\ny = 1\n"
            return Mutant(f"{path.name}: {where} nesting {depth} deep", self._argv(), {"s.toml": text.encode()}, True)
        data.pop("airport", None)
        return Mutant(f"{path.name}: no airport", self._argv(), {"s.toml": toml_text(data).encode()}, True)

    def _scenario_text(self, path, data) -> Mutant:
        raw = path.read_bytes()
        r = self.rng.random()
        at = self.rng.randrange(len(raw))
        if r < 0.3:
            bad = self.rng.choice((b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80\x80"))
            return Mutant(f"{path.name}: byte {bad!r} at {at}", self._argv(), {"s.toml": raw[:at] + bad + raw[at:]},
                          True)
        if r < 0.4:
            return Mutant(f"{path.name}: NUL at {at}", self._argv(), {"s.toml": raw[:at] + b"\x00" + raw[at:]}, True)
        if r < 0.7:
            return Mutant(f"{path.name}: cut at {at}", self._argv(), {"s.toml": raw[:at]})
        if r < 0.85:
            lines = raw.splitlines(keepends=True)
            i = self.rng.randrange(len(lines))
            twice = b"".join(lines[: i + 1] + lines[i:])
            return Mutant(f"{path.name}: line {i + 1} twice", self._argv(), {"s.toml": twice})
        return Mutant(f"{path.name}: 2 MB", self._argv(), {"s.toml": raw + b"#" * (2 << 20) + b"\n"}, True)

    def short_run(self) -> Mutant:
        """A plausible change to a shipped scenario, really run for 2 s of simulated time."""
        path, data = self.rng.choice(self.scenarios)
        data = copy.deepcopy(data)
        numbers = [(p, v) for p, v in leaves(data) if _is_number(v) and p[0] != "duration"]
        where, old = self.rng.choice(numbers)
        new = old * self.rng.choice((0.5, 0.9, 1.1, 2.0)) if isinstance(old, float) else old + self.rng.choice((-1, 1))
        _set(data, where, new)
        argv = ["run", "{dir}/s.toml", "--out", "{dir}/out", "--set", "duration=2.0", "--no-plots", "--quiet"]
        return Mutant(f"{path.name}: {dotted(where)} = {new!r}, run 2 s", argv, {"s.toml": toml_text(data).encode()},
                      results="{dir}/out")

    # -- command-line arguments -----------------------------------------------------------------
    def cli(self) -> Mutant:
        return getattr(self, f"_cli_{self.rng.choice(('run', 'plan', 'plan', 'show', 'compare', 'files'))}")()

    def _cli_run(self) -> Mutant:
        path, data = self.rng.choice(self.scenarios)
        argv = ["run", "{dir}/s.toml", "--check"]
        nonsense = False
        for _ in range(self.rng.randrange(1, 4)):
            flag = self.rng.choice(("--out", "--set", "--bogus", "--no-plots", "--quiet", "--set"))
            if flag == "--out":
                argv += ["--out", self.rng.choice(ODD_STRINGS) or "x"]
            elif flag == "--set":
                argv += ["--set", self.rng.choice(("=", "x", "a..b=1", "route=1", "controller=[]", "obstacles[0]=1",
                                                   "name=\udcff", "name=" + "x" * 300, "duration=1e9",
                                                   "controller.horizon=" + "[" * 50, "seed=-1"))]
                nonsense = True
            elif flag == "--bogus":
                argv.append("--bogus")
                nonsense = True
            else:
                argv.append(flag)
        return Mutant(f"{path.name}: {' '.join(argv[3:])[:100]}", argv, {"s.toml": path.read_bytes()}, nonsense)

    def _cli_plan(self) -> Mutant:
        odd = ("klaf", "KXYZ", "", "{dir}/nope.geojson", "/dev/zero", "/", "\udcff")
        airport = self.rng.choice(("KLAF",) * 6 + odd)
        nonsense = airport not in ("KLAF", "klaf")
        valid = ("Purdue University Hangar 1", "RWY 28", "RWY 10", "Main_Term", "Main_Trem_GA", "28")
        start, goal = (self.rng.choice(valid if self.rng.random() < 0.7 else ODD_STRINGS) for _ in range(2))
        argv = ["plan", airport, "--from", start, "--to", goal]
        r = self.rng.random()
        if r < 0.4:
            q, turn = self.rng.choice(("12", "nan", "inf", "-1", "1e300", "0", "abc")), \
                self.rng.choice(("90", "nan", "inf", "180", "-5", "1e300"))
            argv += ["--turn-radius", q, "--max-turn", turn]
            nonsense |= q not in ("12",) or turn not in ("90",)
        elif r < 0.6:
            argv += ["--aircraft", self.rng.choice(("c172p", "737", "unicycle", "cessna", "", "/dev/zero", "\udcff"))]
        if self.rng.random() < 0.3:
            ext = self.rng.choice((".png", ".xyz", "", ".PNG", ".svg"))
            argv += ["--plot", "{dir}/route" + ext]
            nonsense |= ext == ".xyz"
        if self.rng.random() < 0.3:
            runway = self.rng.choice(("10/28", "99/99", "", "28"))
            argv += ["--allow-runway", runway]
            nonsense |= runway in ("99/99", "")
        if self.rng.random() < 0.3:
            argv.append("--json")
        return Mutant(f"plan {' '.join(argv[1:])[:120]}", argv, {}, nonsense)

    def _cli_show(self) -> Mutant:
        airport = self.rng.choice(("KLAF", "KXYZ", "", "/dev/zero", "{dir}", "x" * 5000, "\udcff"))
        return Mutant(f"airport show {airport[:40]}", ["airport", "show", airport], {}, airport != "KLAF")

    def _cli_compare(self) -> Mutant:
        folder = self.rng.choice(("{dir}", "{dir}/none", "/dev/zero", "/"))
        return Mutant(f"compare {folder}", ["compare", folder, "--out", "{dir}/c.png"], {}, True)

    def _cli_files(self) -> Mutant:
        """A scenario 'file' that is not a regular file of reasonable size."""
        which = self.rng.choice(("fifo", "dev_zero", "dir", "missing", "empty", "dev_null"))
        if which == "fifo":
            return Mutant("run a FIFO", ["run", "{dir}/fifo.toml", "--check"], {"fifo.toml": b""}, True, special="fifo")
        target = {"dev_zero": "/dev/zero", "dir": "{dir}", "missing": "{dir}/missing.toml", "empty": "{dir}/e.toml",
                  "dev_null": "/dev/null"}[which]
        return Mutant(f"run {which}", ["run", target, "--check"], {"e.toml": b""}, True)

    # -- the airport file -----------------------------------------------------------------------
    def airport_file(self) -> Mutant:
        doc = copy.deepcopy(self.airport)
        r = self.rng.random()
        nonsense = False
        if r < 0.35:
            numeric = [(p, v) for p, v in leaves(doc) if _is_number(v)]
            where, _ = self.rng.choice(numeric)
            new = self.rng.choice(NONSENSE_NUMBERS)
            _set(doc, where, new)
            label, nonsense = f"{dotted(where)} = {new!r}", True
        elif r < 0.5:
            label, nonsense = self._airport_geometry(doc), True
        elif r < 0.65:
            where, old = self.rng.choice(list(leaves(doc)))
            new = self.rng.choice((None, "x", 1.5, True, [], {}))
            _set(doc, where, new)
            label = f"{dotted(where)} = {new!r}"
        elif r < 0.75:
            i = self.rng.randrange(len(doc["features"]))
            del doc["features"][i]
            label = f"without feature {i}"
        else:
            return self._airport_text()
        text = json.dumps(doc)  # NaN and inf become the NaN / Infinity that Python's json reads back
        return self._airport_mutant(label, text.encode(), nonsense)

    def _airport_geometry(self, doc) -> str:
        edges = [f for f in doc["features"] if f["properties"]["feature"] == "edge"]
        nodes = [f for f in doc["features"] if f["properties"]["feature"] == "node"]
        choice = self.rng.choice(("zero_edge", "width0", "width_neg", "ref_lat", "ref_lon", "same_place", "one_way",
                                  "dup_id", "runway_zero"))
        if choice == "zero_edge":
            e = self.rng.choice(edges)
            e["properties"]["b"] = e["properties"]["a"]
        elif choice in ("width0", "width_neg"):
            self.rng.choice(edges)["properties"]["width_m"] = 0.0 if choice == "width0" else -5.0
        elif choice == "ref_lat":
            doc["airport"]["ref_lat"] = self.rng.choice((91.0, -90.5, 1000.0))
        elif choice == "ref_lon":
            doc["airport"]["ref_lon"] = self.rng.choice((500.0, -181.0))
        elif choice == "same_place":
            a, b = self.rng.sample(nodes, 2)
            b["geometry"]["coordinates"] = list(a["geometry"]["coordinates"])
        elif choice == "one_way":
            for e in edges:
                e["properties"]["one_way"] = True
            return "all edges one-way"  # plausible: a strange but valid network
        elif choice == "dup_id":
            a, b = self.rng.sample(nodes, 2)
            b["properties"]["id"] = a["properties"]["id"]
        else:
            rw = next(f for f in doc["features"] if f["properties"]["feature"] == "runway")
            rw["properties"]["ends"][1] = dict(rw["properties"]["ends"][0])
        return choice

    def _airport_text(self) -> Mutant:
        raw = AIRPORT_FILE.read_bytes()
        r = self.rng.random()
        at = self.rng.randrange(len(raw))
        if r < 0.3:
            return self._airport_mutant(f"cut at {at}", raw[:at], False)
        if r < 0.55:
            return self._airport_mutant(f"byte 0xff at {at}", raw[:at] + b"\xff" + raw[at:], True)
        depth = self.rng.choice((1000, 100_000))
        deep = raw.replace(b'"sources": [', b'"sources": [' + b"[" * depth + b"]" * depth + b",", 1)
        return self._airport_mutant(f"nesting {depth} deep", deep, True)

    def _airport_mutant(self, label: str, data: bytes, nonsense: bool) -> Mutant:
        if self.rng.random() < 0.5:
            route = {"from": ROUTE[0], "to": ROUTE[1]}
            scenario = toml_text({"name": "a", "airport": "{dir}/KLAF.geojson", "route": route})
            return Mutant(f"KLAF.geojson via run: {label}", ["run", "{dir}/s.toml", "--check"],
                          {"KLAF.geojson": data, "s.toml": scenario.encode()}, nonsense)
        return Mutant(f"KLAF.geojson via plan: {label}",
                      ["plan", "{dir}/KLAF.geojson", "--from", ROUTE[0], "--to", ROUTE[1]], {"KLAF.geojson": data},
                      nonsense)
