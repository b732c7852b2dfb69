"""``iadsim design``: stability boundaries and the stiffness and damping a vehicle needs.

Sub-commands ``boundary``, ``min-stiffness``, ``best-damping`` and ``sensitivities`` take
CONFIG and the run flags of ``iadsim simulate``.  Here ``--kappa-hat`` / ``--eta-hat`` are
the query's values, not the interface: the boundary needs none.  The interface flown by a
free flight (whose frozen points are linearised) is the config's ``[interface]`` or
``--kappa`` / ``--eta``, else the placeholder ``FLOWN_PLACEHOLDER`` (stated in the output).
"""

import copy
import time
from pathlib import Path

import numpy as np

from iadsim import config
from iadsim.cli import design_limit_cycle
from iadsim.cli.common import SECTION_PRESETS, add_run_arguments, overlay_from_args
from iadsim.design import output
from iadsim.design.continuation import Box, ContinuationSettings, trace_boundaries
from iadsim.design.queries import best_damping, min_stiffness
from iadsim.design.references import (
    flight_references,
    is_trimmed,
    least_stable,
    trim_reference,
)
from iadsim.design.sensitivities import boundary_sensitivities
from iadsim.design.spectrum import Margin
from iadsim.errors import InputError
from iadsim.sweep.dataset import read

FORMATS = ("text", "json", "csv")
#: Interface flown by a free flight when neither the config nor the flags give one.
FLOWN_PLACEHOLDER = {"kappa_hat": 1.0, "eta_hat": 1.0}


def _common(parser) -> None:
    add_run_arguments(parser)
    for action in parser._actions:  # the hats are the query's values here
        if action.dest == "kappa_hat":
            action.help = "query: the kappa_hat of best-damping"
        elif action.dest == "eta_hat":
            action.help = "query: the eta_hat of min-stiffness / sensitivities"
    parser.add_argument("--margin-b", type=float, metavar="B",
                        help="required decay rate: Re(lambda) <= B [1/s], B <= 0 "
                             "(default 0: the stability boundary)")
    parser.add_argument("--margin-zeta", type=float, metavar="Z",
                        help="required damping ratio zeta >= Z of the least-damped mode")
    parser.add_argument("--kappa-hat-range", type=float, nargs=2, metavar=("LO", "HI"),
                        default=(1e-3, 1e3), help="kappa_hat box (default 1e-3 1e3)")
    parser.add_argument("--eta-hat-range", type=float, nargs=2, metavar=("LO", "HI"),
                        default=(0.05, 5.0), help="eta_hat box (default 0.05 5)")
    parser.add_argument("--times", type=float, nargs="+", metavar="T",
                        help="free flight: freeze at these times [s]")
    parser.add_argument("--every", type=float, metavar="S",
                        help="free flight: freeze every S seconds (default 1)")
    parser.add_argument("--format", choices=FORMATS, default="text", help="output format")
    parser.add_argument("-o", "--output", type=Path, help="write here instead of stdout")


def register(commands) -> None:
    design = commands.add_parser(
        "design", help="stability boundaries and interface requirements",
        description="Design answers from the linearised motion: boundaries in kappa_hat x "
                    "eta_hat by continuation, the least stiffness and the best damping for "
                    "a margin, and the boundary's sensitivities (docs/design.md).")
    queries = design.add_subparsers(dest="query", required=True)
    boundary = queries.add_parser(
        "boundary", help="trace the dynamic and static boundaries",
        description="Trace B = B_req (or zeta = zeta_req) and real-root = 0 boundaries by "
                    "pseudo-arclength continuation, every branch in the box.  A free "
                    "flight is frozen at its least stable point, or at each of --times.")
    _common(boundary)
    boundary.add_argument("--max-step", type=float, default=0.01,
                          help="largest continuation step [decades] (default 0.01)")
    boundary.add_argument("--map", type=Path, metavar="OUT.nc",
                          help="sweep dataset to draw the boundaries on (with --figure)")
    boundary.add_argument("--figure", type=Path, metavar="PNG",
                          help="write a figure of the boundaries")
    boundary.set_defaults(handler=run_boundary)

    stiffness = queries.add_parser(
        "min-stiffness", help="smallest kappa_hat meeting the margin at --eta-hat",
        description="The smallest kappa_hat (and kappa in N m/rad) meeting the margin at "
                    "--eta-hat, where it is lost again above, and for a free flight the "
                    "value that keeps every frozen point stable (worst point named).")
    _common(stiffness)
    stiffness.add_argument("--max-amplitude-deg", type=float, metavar="A",
                           help="instead of a decay margin: keep the predicted limit-cycle "
                                "amplitude of a C_mQ(alpha) <= A deg (docs/design.md, "
                                "'Limit cycles')")
    stiffness.set_defaults(handler=run_min_stiffness)

    damping = queries.add_parser(
        "best-damping", help="eta_hat maximising the least-damped mode's damping",
        description="The eta_hat in the box that maximises the damping of the least-damped "
                    "oscillatory mode at --kappa-hat (decay rate, or damping ratio with "
                    "--margin-zeta).")
    _common(damping)
    damping.set_defaults(handler=run_best_damping)

    sensitivity = queries.add_parser(
        "sensitivities", help="d(kappa_hat on the boundary)/dp, ranked",
        description="Sensitivities of the lowest boundary crossing at --eta-hat (default 1) "
                    "to the vehicle parameters, by implicit differentiation, each checked "
                    "against a finite difference of the re-solved boundary.")
    _common(sensitivity)
    sensitivity.set_defaults(handler=run_sensitivities)
    design_limit_cycle.register(queries)


# ----------------------------------------------------------------------------- inputs


def design_config(args) -> tuple[config.RunConfig, bool]:
    """The run of CONFIG and flags; (run, placeholder) where the interface was supplied."""
    flags = copy.copy(args)
    flags.kappa_hat = flags.eta_hat = None  # query values, not the interface
    overlay = overlay_from_args(flags)
    if "interface" in overlay:
        overlay["interface"].pop("preset")
    tables = config.read_toml(args.config) if args.config else {}
    for section, default in SECTION_PRESETS.items():
        tables.setdefault(section, dict(default))
    if "interface" in overlay:
        tables.pop("interface", None)
    placeholder = "interface" not in tables and "interface" not in overlay
    if placeholder:
        tables["interface"] = dict(FLOWN_PLACEHOLDER)
    base_dir = args.config.resolve().parent if args.config else Path.cwd()
    return config.from_dict(config.merge(tables, overlay), base_dir), placeholder


def _box(args) -> Box:
    return Box(tuple(args.kappa_hat_range), tuple(args.eta_hat_range))


def _margin(args) -> Margin:
    return Margin.from_options(args.margin_b, args.margin_zeta)


def _references(run, args, margin, at_worst: bool):
    if is_trimmed(run.case):
        if args.times or args.every:
            raise InputError("--times/--every", "apply to a free flight only (the "
                             "constant-velocity case has one trim)", args.times or args.every)
        return [trim_reference(run.vehicle, run.environment, run.case)]
    refs = flight_references(run.vehicle, run.environment, run.case, run.solver,
                             times_s=args.times, every_s=args.every)
    if at_worst and not args.times:
        return [least_stable(refs, margin, run.kappa_hat, run.eta_hat)]
    return refs


def _query_value(args, name: str, default=None) -> float:
    value = getattr(args, name)
    if value is None:
        if default is None:
            raise InputError(f"--{name.replace('_', '-')}", "be given for this query",
                             "missing")
        value = default
    if not value > 0.0:
        raise InputError(f"--{name.replace('_', '-')}", "be > 0", value)
    return float(value)


def _write(args, text: str) -> None:
    if args.output:
        args.output.write_text(text if text.endswith("\n") else text + "\n")
    else:
        print(text)


def _note(placeholder: bool, run) -> str:
    if placeholder and not is_trimmed(run.case):
        return (f" [flight simulated with the placeholder interface kappa_hat "
                f"{FLOWN_PLACEHOLDER['kappa_hat']:g}, eta_hat {FLOWN_PLACEHOLDER['eta_hat']:g}]")
    return ""


# ----------------------------------------------------------------------------- handlers


def run_boundary(args) -> int:
    started = time.perf_counter()
    margin, box = _margin(args), _box(args)
    settings = ContinuationSettings(max_step=args.max_step)
    dataset = None
    if args.map is not None:
        if args.figure is None:
            raise InputError("--map", "come with --figure PNG (the map is drawn under the "
                             "boundaries)", str(args.map))
        dataset = read(args.map)
        output.map_values(dataset)
    run, placeholder = design_config(args)
    references = _references(run, args, margin, at_worst=True)
    boundaries = [(trace_boundaries(ref, margin, box, settings), ref) for ref in references]
    document = output.boundary_document(boundaries, time.perf_counter() - started)
    document["message"] += _note(placeholder, run)
    if args.figure is not None:
        from iadsim.design import figures  # matplotlib: see iadsim.cli

        figures.save_figure(args.figure, [b for b, _ in boundaries], dataset,
                            document["message"][:110])
    if args.format == "json":
        _write(args, output.to_json(document))
    elif args.format == "csv":
        _write(args, output.to_csv(document["points"], output.BOUNDARY_COLUMNS))
    else:
        _write(args, output.boundary_text(document))
    return 0


def run_min_stiffness(args) -> int:
    eta_hat = _query_value(args, "eta_hat")
    margin, box = _margin(args), _box(args)
    run, placeholder = design_config(args)
    references = _references(run, args, margin, at_worst=False)
    if args.max_amplitude_deg is not None:
        if args.margin_b is not None or args.margin_zeta is not None:
            raise InputError("--max-amplitude-deg", "not be combined with --margin-b or "
                             "--margin-zeta (one requirement at a time)", args.max_amplitude_deg)
        answer = _amplitude_requirement(run, references, eta_hat, args.max_amplitude_deg, box)
    else:
        answer = min_stiffness(references, eta_hat, margin, box)
    document = answer.as_dict()
    document["message"] += _note(placeholder, run)
    document["references"] = [r.label for r in references]
    _emit_answer(args, document)
    return 0


def _amplitude_requirement(run, references, eta_hat, max_amplitude_deg, box):
    from iadsim.design.limit_cycle import aero_of
    from iadsim.design.limit_cycle_map import (
        interface_damping_affine,
        min_stiffness_for_amplitude,
    )

    models = [interface_damping_affine(run.vehicle, run.environment, run.case,
                                       np.asarray(r.reference_state), r.label)
              for r in references]
    return min_stiffness_for_amplitude(models, aero_of(run.vehicle), eta_hat,
                                       max_amplitude_deg, box.kappa_hat)


def run_best_damping(args) -> int:
    kappa_hat = _query_value(args, "kappa_hat")
    margin, box = _margin(args), _box(args)
    run, placeholder = design_config(args)
    references = _references(run, args, margin, at_worst=True)
    answer = best_damping(references[0], kappa_hat, margin, box)
    document = answer.as_dict()
    document["reference"] = references[0].label
    document["message"] += f" at {references[0].label}" + _note(placeholder, run)
    _emit_answer(args, document)
    return 0


def run_sensitivities(args) -> int:
    eta_hat = _query_value(args, "eta_hat", default=1.0)
    margin, box = _margin(args), _box(args)
    run, placeholder = design_config(args)
    references = _references(run, args, margin, at_worst=True)
    reference = references[0]
    answer = min_stiffness(reference, eta_hat, margin, box)
    if not answer.crossings:
        raise InputError("--eta-hat", f"have a boundary crossing in the box ({answer.message})",
                         eta_hat)
    crossing = answer.crossings[0]
    state = np.asarray(reference.reference_state)
    table = boundary_sensitivities(run.vehicle, run.environment, run.case, state, crossing,
                                   margin)
    header = (f"boundary at kappa_hat = {crossing.kappa_hat:.6g}, eta_hat = {eta_hat:g} "
              f"({crossing.cause}, becomes {crossing.becomes} with increasing kappa_hat), "
              f"{reference.label}" + _note(placeholder, run))
    rows = output.sensitivity_rows(table)
    if args.format == "json":
        _write(args, output.to_json({"query": "sensitivities", "crossing": crossing.as_dict(),
                                     "message": header, "sensitivities": rows}))
    elif args.format == "csv":
        _write(args, output.to_csv(rows, output.SENSITIVITY_COLUMNS))
    else:
        _write(args, output.sensitivity_text(header, table))
    return 0


def _emit_answer(args, document: dict) -> None:
    if args.format == "json":
        _write(args, output.to_json(document))
    elif args.format == "csv":
        flat = {k: v for k, v in document.items() if not isinstance(v, (dict, list))}
        _write(args, output.to_csv([flat]))
    else:
        _write(args, output.answer_text(document))


__all__ = ["FLOWN_PLACEHOLDER", "design_config", "register"]
