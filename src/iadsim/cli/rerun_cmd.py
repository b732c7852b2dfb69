"""``iadsim rerun``: compute a sweep again from its NetCDF output file alone.

A sweep file records its spec (``spec_json``: grid, fixed values, solver settings, chunk
size), the spec's content hash and the package version (:mod:`iadsim.sweep.dataset`).  This
command reads them, checks that the spec still hashes to the recorded value, computes the
sweep with this package and writes it to a new file.  ``--compare`` then checks every
variable, coordinate and attribute against the recorded file, bit for bit (NaN where NaN).
(A single trajectory is rerun with ``iadsim simulate --from FILE``.)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from iadsim import __version__
from iadsim.errors import InputError
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep.spec import from_json


def register(commands) -> None:
    parser = commands.add_parser(
        "rerun", help="compute a sweep again from its NetCDF output file",
        description="Read the spec recorded in an 'iadsim sweep' NetCDF file, compute the "
                    "sweep again and write it to OUTPUT; with --compare, check that the new "
                    "dataset equals the recorded one bit for bit.")
    parser.add_argument("recorded", type=Path, help="a NetCDF file written by 'iadsim sweep'")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="where the recomputed sweep goes (.nc; chunks in OUTPUT.chunks/)")
    parser.add_argument("--workers", type=int,
                        help="local worker processes (default: one per core)")
    parser.add_argument("--compare", action="store_true",
                        help="exit 1 unless the recomputed dataset equals the recorded one")
    parser.set_defaults(handler=run)


def recorded_spec(path: Path):
    """The :class:`iadsim.sweep.SweepSpec` recorded in a sweep file, and its attributes."""
    try:
        with xr.open_dataset(path, engine="netcdf4") as recorded:  # attributes only
            attrs = dict(recorded.attrs)
    except (OSError, ValueError) as error:
        raise InputError(str(path), "be a readable NetCDF file", str(error)) from None
    if "spec_json" not in attrs:
        hint = "a trajectory reruns with 'iadsim simulate --from FILE'" \
            if "config_toml" in attrs else ""
        raise InputError(str(path), "carry an iadsim sweep spec (spec_json attribute)",
                         sorted(attrs), hint)
    try:
        spec = from_json(attrs["spec_json"])
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: spec_json", "be valid JSON", str(error)) from None
    except InputError as error:
        raise error.within(f"{path}: spec_json") from None
    recorded_version = attrs.get("iadsim_version")
    if recorded_version == __version__ and spec.content_hash() != attrs.get("spec_hash"):
        raise InputError(f"{path}: spec_hash", f"match its spec ({spec.content_hash()})",
                         attrs.get("spec_hash"))
    return spec, attrs


def differences(expected, actual) -> list[str]:
    """Names of the variables or attributes that differ (floats bit for bit, NaN == NaN)."""
    out = [f"attribute {name}" for name in sorted(set(expected.attrs) | set(actual.attrs))
           if expected.attrs.get(name) != actual.attrs.get(name)]
    for name in sorted(set(expected.variables) | set(actual.variables)):
        if name not in expected.variables or name not in actual.variables:
            out.append(name)
            continue
        want, got = expected[name], actual[name]
        if want.dims != got.dims or want.shape != got.shape or want.attrs != got.attrs:
            out.append(name)
            continue
        want, got = np.asarray(want.values), np.asarray(got.values)
        if want.dtype.kind == "f" and got.dtype.kind == "f":
            nan = np.isnan(want)
            same = np.array_equal(nan, np.isnan(got)) and \
                want[~nan].tobytes() == got[~nan].astype(want.dtype).tobytes()
        else:
            same = np.array_equal(want, got)
        if not same:
            out.append(name)
    return out


def run(args) -> int:
    from iadsim.sweep.run import run_sweep  # xarray (JAX to compute): see iadsim.cli

    if args.output.suffix != ".nc":
        raise InputError("--output", "end in .nc (NetCDF)", str(args.output))
    if args.output.resolve() == args.recorded.resolve():
        raise InputError("--output", "differ from the recorded file (it is compared)",
                         str(args.output))
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", "be >= 1", args.workers)
    spec, attrs = recorded_spec(args.recorded)
    if attrs.get("iadsim_version") != __version__:
        print(f"rerun: {args.recorded} was written by iadsim {attrs.get('iadsim_version')}, "
              f"this is {__version__}: results may differ", file=sys.stderr)
    dataset, summary = run_sweep(spec, args.output, workers=args.workers)
    print(f"rerun: {summary.cases} {spec.case_name} cases of spec {spec.content_hash()} "
          f"({summary.computed_cases} computed, {summary.resumed_cases} resumed), "
          f"{summary.failures} failed -> {args.output}")
    if not args.compare:
        return 0
    changed = differences(sweep_dataset.read(args.recorded), sweep_dataset.read(args.output))
    if changed:
        print(f"rerun: differs from {args.recorded} in {len(changed)}: {', '.join(changed)}")
        return 1
    print(f"rerun: identical to {args.recorded}")
    return 0
