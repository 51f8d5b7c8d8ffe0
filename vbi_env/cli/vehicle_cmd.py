"""``vbi vehicle NAME_OR_FILE``: vehicle data, static loads, frequencies."""
from __future__ import annotations

from . import add_common


def add_parser(sub):
    p = sub.add_parser("vehicle", help="vehicle data, static loads and natural frequencies")
    p.add_argument("vehicle", help="built-in name (scania-48t, goldhofer-106t, ...) or a vehicle TOML")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter of a simple vehicle (force, mass, stiffness, ...) or a dotted path into "
                        "a vehicle data file (tyres.rear.k_t, modules.1.mass, ...)")
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    import pathlib

    from ..vehicles import describe_vehicle, load_vehicle
    from ..scenario import parse_sets

    model = load_vehicle(args.vehicle, parse_sets(args.param), pathlib.Path.cwd())
    out = describe_vehicle(model)
    if not args.json:
        print(f"{model.name}: {out['n_dof']} DOF, total mass {out['total_mass_kg']:.0f} kg")
        for name, load in out["axle_loads_kg"].items():
            print(f"  axle {name:28s} {load:9.0f} kg")
        for name, load in out["hinge_loads_kg"].items():
            print(f"  hinge {name:27s} {load:9.0f} kg")
        print("  natural frequencies (Hz, rigid ground, undamped): "
              + ", ".join(f"{f:.2f}" for f in out["frequencies_hz"]))
    return out
