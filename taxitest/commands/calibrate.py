"""`taxitest calibrate AIRCRAFT [--out DIR] [--write]`: measure a JSBSim aircraft and fit its descriptor numbers.

Without --write it prints the fitted [model] and [jsbsim] tables and writes the plot and the proposed
descriptor (NAME.toml) into DIR; with --write it also replaces the [model] and [jsbsim] sections of
aircraft/NAME.toml (the text before [model] is kept verbatim).
"""

from __future__ import annotations

from pathlib import Path


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("calibrate", help="run JSBSim experiments and fit an aircraft's model and adapter maps")
    p.add_argument("aircraft", help="aircraft name (aircraft/NAME.toml) or descriptor path")
    p.add_argument("--out", default=None,
                   help="folder for the plot and proposed descriptor (default results/calibration/NAME)")
    p.add_argument("--write", action="store_true", help="rewrite the descriptor's [model] and [jsbsim] sections")
    p.add_argument("--surface", choices=("dry", "wet", "icy"), default="dry",
                   help="runway surface for every experiment (taxitest/plants/surface.py); default dry")
    p.add_argument("--friction-factor", type=float, default=None, metavar="F",
                   help="a free tyre friction factor (0.01-2) instead of --surface")
    p.set_defaults(func=run)


def run(args) -> int:
    from taxitest.aircraft import load_aircraft
    from taxitest.calibration import calibrate, descriptor_text, plot
    from taxitest.errors import InputError
    from taxitest.plants.jsbsim_plant import JsbsimConfig
    from taxitest.resources import is_installed_copy

    aircraft = load_aircraft(args.aircraft)
    if args.write and is_installed_copy(aircraft.path, "aircraft"):
        raise InputError(
            f"--write: {aircraft.path} is the installed package's own copy of {aircraft.name}; copy it to "
            f"./aircraft/{aircraft.name}.toml (found before the bundled one) and calibrate that, or drop --write"
        )
    if not aircraft.jsbsim_model:
        raise InputError(f"aircraft {aircraft.name!r} has no jsbsim_model; nothing to calibrate")
    surface, label = _surface(args)
    if args.write and not surface.is_dry_default:
        raise InputError(f"--write with surface {label}: the descriptor holds the dry calibration; "
                         f"expected the proposed file from --out instead")
    cfg = JsbsimConfig.from_dict(aircraft.jsbsim, str(aircraft.path))
    suffix = "" if surface.is_dry_default else f"-{label}"
    out = Path(args.out) if args.out else Path("results") / "calibration" / f"{aircraft.name}{suffix}"
    out.mkdir(parents=True, exist_ok=True)
    cal = calibrate(aircraft, None if surface.is_dry_default else surface)
    text = descriptor_text(aircraft.path.read_text(), cal, cfg)
    (out / f"{aircraft.name}.toml").write_text(text)
    plot(cal, out / f"{aircraft.name}_calibration.png")
    print(text.split("\n[model]", 1)[1].join(("[model]", "")))
    print(f"plot: {out / (aircraft.name + '_calibration.png')}")
    if args.write:
        aircraft.path.write_text(text)
        print(f"wrote {aircraft.path}")
    return 0


def _surface(args):
    """(SurfaceSpec, label) from --surface / --friction-factor."""
    import math

    from taxitest.errors import InputError
    from taxitest.plants.surface import SurfaceSpec

    if args.friction_factor is None:
        return SurfaceSpec(condition=args.surface), args.surface
    f = args.friction_factor
    if not (math.isfinite(f) and 0.01 <= f <= 2.0):
        raise InputError(f"--friction-factor {f!r} is out of range; expected 0.01 to 2")
    if args.surface != "dry":
        raise InputError("give either --surface or --friction-factor, not both")
    return SurfaceSpec(friction_factor=f), f"friction{f:g}"
