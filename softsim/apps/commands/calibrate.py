"""``softsim calibrate``: fit a robot's material parameters to measured marker positions.

Examples::

    softsim calibrate finger --synthesize finger.csv --noise-mm 0.1
    softsim calibrate finger finger.csv --fit finger.E --initial finger.E=400e3 --out fit.json
    softsim calibrate inchworm data.csv --fit grid.E,ends.E --markers markers.csv

SETUP is a shipped setup (``inchworm``: held by its front legs, cables pulled by tensions;
``finger``: the SoftRobots finger, its cable pulled by tensions) or a Python file defining
``calibration_setup()`` returning a :class:`softsim.calibration.setups.CalibrationSetup`. The CSV
holds one marker position per row (mm) with the actuation in ``ACTUATOR.QUANTITY_UNIT`` columns
(``_mm`` stroke, ``_N`` tension, ``_Pa`` pressure; see ``docs/calibration.md``). The fit
(Levenberg–Marquardt on the adjoint-exact Jacobian) prints a table of the fitted values with
their standard deviations and 95 % intervals and the residuals, and writes it as JSON.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ...arguments import check_output_file, int_in
from ...errors import ConfigError


def _nonnegative(text):
    import argparse
    import math
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def register(subparsers):
    p = subparsers.add_parser("calibrate", help="fit material parameters to measured marker positions",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("setup", metavar="SETUP", help="inchworm, finger, or a .py file defining calibration_setup()")
    p.add_argument("measurements", metavar="CSV", nargs="?", help="marker measurements (see docs/calibration.md)")
    p.add_argument("--fit", metavar="P,P", default=None,
                   help="parameters to fit, GROUP.E or GROUP.nu, comma-separated (default: the setup's)")
    p.add_argument("--initial", metavar="P=V,...", default=None,
                   help="starting values (SI: Pa for E), e.g. grid.E=400e3 (default: the model's)")
    p.add_argument("--truth", metavar="P=V,...", default=None,
                   help="known values: with CSV, report the error against them; with --synthesize, make the data there")
    p.add_argument("--markers", metavar="FILE", default=None,
                   help="marker rest positions, CSV marker,x_mm,y_mm,z_mm (default: the setup's)")
    p.add_argument("--tets", type=int_in(100, 10**6), default=None, metavar="N",
                   help="inchworm only: target tet count of the mesh (default 3000)")
    p.add_argument("--out", metavar="JSON", default=None, help="write the fit as JSON here")
    p.add_argument("--synthesize", metavar="CSV", default=None,
                   help="instead of fitting: write synthetic measurements of the setup's actuations and markers")
    p.add_argument("--noise-mm", type=_nonnegative, default=0.0, metavar="MM",
                   help="with --synthesize: sensor noise per coordinate, mm (motion capture ~0.5)")
    p.add_argument("--seed", type=int_in(0, 2**31), default=0, metavar="S", help="with --synthesize: noise seed")
    p.add_argument("--max-iterations", type=int_in(1, 1000), default=30, metavar="N")
    p.set_defaults(func=run)


def _assignments(text, option):
    out = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"{option}: expected NAME=VALUE items, got {item!r}") from None
        if not sep:
            raise ConfigError(f"{option}: expected NAME=VALUE items, got {item!r}")
    return out


def _setups():
    """Shipped setup name -> factory."""
    from ...calibration.setups import finger_setup
    from ..inchworm.calibration_setup import inchworm_setup
    return {"inchworm": inchworm_setup, "finger": finger_setup}


def load_setup(spec, tets=None):
    """A :class:`CalibrationSetup` from a shipped name or a Python file."""
    setups = _setups()
    if spec in setups:
        if tets is not None and spec != "inchworm":
            raise ConfigError("--tets applies to the inchworm setup only")
        return setups[spec](**({"target_tets": tets} if tets else {}))
    path = Path(spec)
    if path.suffix != ".py":
        raise ConfigError(f"unknown setup {spec!r}; expected one of {', '.join(setups)} or a .py file")
    import importlib.util
    if not path.is_file():
        raise ConfigError(f"setup file {spec!r} not found")
    module_spec = importlib.util.spec_from_file_location(f"softsim_calibration_{path.stem}", path)
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    if not callable(getattr(module, "calibration_setup", None)):
        raise ConfigError(f"{spec}: defines no calibration_setup() function")
    return module.calibration_setup()


def run(args) -> int:
    from ...calibration.fit import calibrate, synthesize
    from ...calibration.measurements import read_marker_file, read_measurements, write_marker_file
    from ...calibration.parameters import parse_parameter

    if (args.measurements is None) == (args.synthesize is None):
        raise ConfigError("give a measurement CSV to fit, or --synthesize OUT.csv to make one (not both)")
    out = check_output_file(args.out) if args.out else None
    synth = check_output_file(args.synthesize, "--synthesize") if args.synthesize else None
    if synth is not None:
        check_output_file(synth.with_name(synth.stem + "_markers.csv"), "--synthesize")
    setup = load_setup(args.setup, args.tets)
    if args.markers:
        setup.markers = read_marker_file(args.markers)
    specs = args.fit.split(",") if args.fit else setup.default_parameters
    try:
        parameters = [parse_parameter(s.strip(), setup.region_groups) for s in specs if s.strip()]
    except ValueError as exc:
        raise ConfigError(f"--fit: {exc}") from None
    names = [p.name for p in parameters]
    for option, table in (("--initial", _assignments(args.initial, "--initial")),
                          ("--truth", _assignments(args.truth, "--truth"))):
        unknown = sorted(set(table) - set(names))
        if unknown:
            raise ConfigError(f"{option}: {', '.join(unknown)} not among the fitted parameters {', '.join(names)}")
    initial_table, truth_table = _assignments(args.initial, "--initial"), _assignments(args.truth, "--truth")
    current = [p.value(setup.scene.body) for p in parameters]
    try:
        for p in parameters:
            for table in (initial_table, truth_table):
                if p.name in table:
                    p.to_theta(table[p.name])
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if synth is not None:
        truth = [truth_table.get(p.name, v) for p, v in zip(parameters, current)]
        data = synthesize(setup, parameters, truth, noise_mm=args.noise_mm, seed=args.seed)
        data.write(synth)
        markers = synth.with_name(synth.stem + "_markers.csv")
        write_marker_file(markers, {m: setup.markers[m] for m in data.markers})
        print(f"wrote {synth}: {len(data.actuations)} actuations x {len(data.markers)} markers of the {setup.name} "
              f"setup at {', '.join(f'{n} = {v:.6g}' for n, v in zip(names, truth))}, noise {args.noise_mm} mm; "
              f"the markers' rest positions in {markers}")
        return 0
    data = read_measurements(args.measurements, known_markers=list(setup.markers), known_actuators=setup.actuators)
    initial = [initial_table.get(p.name, v) for p, v in zip(parameters, current)]
    truth = [truth_table[p.name] for p in parameters] if len(truth_table) == len(parameters) else None
    print(f"{setup.name}: fitting {', '.join(names)} to {data.n_points} marker positions over "
          f"{len(data.actuations)} actuations ({setup.info.get('tets', '?')} tets)", flush=True)
    result = calibrate(setup, data, parameters, initial=initial, truth=truth, max_iterations=args.max_iterations,
                       progress=lambda it, cost, v: print(f"  iteration {it}: cost {cost:.6g} mm^2, "
                                                          + ", ".join(f"{n} = {x:.6g}" for n, x in zip(names, v)),
                                                          flush=True))
    print(result.table())
    if out is not None:
        report = {"setup": args.setup, "measurements": str(args.measurements), "markers": data.markers,
                  "actuation_columns": data.actuation_columns, **result.to_dict()}
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=2))
        print(f"wrote {out}")
    if not result.identifiable:
        print("softsim calibrate: warning: the data do not determine every fitted parameter (see the condition "
              "number); with stroke-controlled cables and no gravity only ratios of moduli are identifiable",
              file=sys.stderr)
    return 0
