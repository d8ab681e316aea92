"""The paper's offline pipeline on joint-angle logs and gait libraries: kMPs by PCA, derived gaits,
comparisons, figures, the paper's tables (``stoch-pi kmp ...``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from stoch_pi.cli import Parser, load_library_or_shipped, output_dir, output_file
from stoch_pi.errors import InputError

PROG = "stoch-pi kmp"


def _parse_offsets(text: str) -> dict[str, float]:
    from stoch_pi import robot

    out = {}
    for part in text.split(","):
        leg, _, value = part.partition("=")
        try:
            out[leg.strip()] = float(value)
        except ValueError:
            raise InputError(f"--source-offsets: {part!r} is not LEG=CYCLES (e.g. LF=0,RF=0.5,LH=0.5,RH=0)") from None
    if sorted(out) != sorted(robot.LEGS) or not all(0 <= v < 1 for v in out.values()):
        raise InputError("--source-offsets: give LF, RF, LH, RH once each, values in [0, 1) cycles")
    return out


def cmd_kmp_extract(args: argparse.Namespace) -> int:
    from sim_backend.lab.kmp.derive import DeriveSpec, load_derive_specs
    from sim_backend.lab.kmp.extract import extract_library
    from sim_backend.lab.kmp.log import load_log
    from stoch_pi.fileio import invoked_command, provenance

    log = load_log(args.log, args.angles)
    specs = {n.strip(): DeriveSpec.canonical(n.strip()) for n in args.derive.split(",") if n.strip()}
    for path in args.derive_spec:
        specs.update({s.name: s for s in load_derive_specs(path)})
    derive = list(specs.values())
    ex = extract_library(
        log,
        components=args.components,
        gait_name=args.gait_name,
        source_offsets=_parse_offsets(args.source_offsets) if args.source_offsets else None,
        derive=derive,
        samples=args.samples,
        reference_joint=args.reference_joint,
        trim=args.trim,
        provenance=provenance(invoked_command()),
    )
    ex.library.save(args.out)
    cv = " / ".join(f"{100 * v:.1f}" for v in ex.library.kmps.cumulative_variance)
    print(
        f"{args.out}: {ex.cycles.cycles.shape[0]} cycles ({ex.cycles.rejected} rejected), "
        f"{ex.library.kmps.components} kMPs explaining {cv} %, gaits: {', '.join(ex.library.names())}"
    )
    for note in ex.notes:
        hint = "; --angles commanded takes what the runtime sent" if args.angles == "measured" else ""
        print(f"note: {note}{hint}")
    found = ", ".join(f"{leg} {v:.2f}" for leg, v in ex.estimated_offsets.items())
    print(f"footfall phases read from the log: {found} (cycles); the {args.gait_name}'s are {ex.offsets_from}'s")
    return 0


def cmd_kmp_derive(args: argparse.Namespace) -> int:
    from sim_backend.lab.kmp.derive import load_derive_specs
    from sim_backend.lab.kmp.extract import derived_gait
    from stoch_pi.fileio import invoked_command, provenance

    lib = load_library_or_shipped(args.library)
    src = lib[args.source]
    if src.reference_cycle is None:
        raise InputError(f"{args.library}: gaits.{src.name}.reference_cycle: missing; derive from an extracted gait")
    specs = []
    for path in args.derive_spec:
        for spec in load_derive_specs(path):
            if spec.name == src.name:
                raise InputError(f"{path}: {spec.name}: a derived gait may not replace its source; rename it")
            specs.append(spec)
    made = provenance(invoked_command())
    for spec in specs:
        gait = derived_gait(lib.kmps.P, src.reference_cycle, src.phase_offsets, src.frequency_hz, spec, src.name)
        gait.provenance["made_by"] = made
        replaced = spec.name in lib.gaits
        lib.add(gait)
        origin = spec.source.name if spec.source else src.name
        print(f"{spec.name}: {'replaced' if replaced else 'added'} ({gait.frequency_hz:.2f} Hz, from {origin})")
    lib.save(args.out)
    print(f"{args.out}: {', '.join(lib.names())}; the other gaits as they were")
    return 0


def _kmps_of(spec: str):
    """``LIB`` -> the library's kMPs; ``LIB:GAIT`` -> kMPs of that gait's own cycle (PCA of it)."""
    import numpy as np

    from sim_backend.lab.kmp.pca import principal_kmps

    path, _, gait_name = spec.partition(":")
    lib = load_library_or_shipped(Path(path))
    if not gait_name:
        return lib.kmps.P
    gait = lib[gait_name]
    n = lib.kmps.samples
    cycle = gait.reference_cycle if gait.reference_cycle is not None else gait.q_many(np.arange(n) / n)
    return principal_kmps(cycle, lib.kmps.components).P


def cmd_kmp_compare(args: argparse.Namespace) -> int:
    from sim_backend.lab.kmp.compare import compare_kmps

    sims = compare_kmps(_kmps_of(args.a), _kmps_of(args.b))
    if args.json:
        print(json.dumps([{"kmp": i + 1, **vars(s)} for i, s in enumerate(sims)]))
        return 0
    print(f"{args.a}  vs  {args.b}")
    print("            " + "".join(f"{i + 1:>8}" for i in range(len(sims))))
    print("cross-cov   " + "".join(f"{s.covariance:8.2f}" for s in sims))
    print("delay       " + "".join(f"{s.delay:8.2f}" for s in sims))
    print("sign        " + "".join(f"{s.sign:8d}" for s in sims))
    return 0


def cmd_kmp_report(args: argparse.Namespace) -> int:
    from sim_backend.lab.kmp.report import write_report

    lib = load_library_or_shipped(args.library)
    for path in write_report(lib, args.out):
        print(path)
    return 0


def cmd_kmp_paper(args: argparse.Namespace) -> int:
    from sim_backend.lab.kmp.paper import write_paper_tables

    learned = {g: load_library_or_shipped(getattr(args, g)) for g in ("trot", "pace", "bound")}
    for path in write_paper_tables(load_library_or_shipped(args.library), learned, args.out):
        print(path)
    return 0


def cmd_kmp_bench(args: argparse.Namespace) -> int:
    """The extraction's cost on synthetic logs: the paper's 4800 steps, and two hours of a 100 Hz run."""
    import statistics
    import time

    from sim_backend.lab.kmp.extract import extract_library
    from sim_backend.lab.kmp.log import check_log
    from sim_backend.lab.kmp.synthetic import synthetic_log
    from stoch_pi import robot

    if args.repeats < 1:
        raise InputError(f"--repeats must be at least 1, got {args.repeats}")
    out = {}
    for label, steps, rate in (("4800_steps", 4800, 100.0), ("720000_steps", 720_000, 200.0)):
        s = synthetic_log(steps=steps, rate_hz=rate)
        log = check_log(s.t, s.q, list(robot.JOINTS), f"synthetic-{label}")
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            extract_library(log)
            times.append(time.perf_counter() - t0)
        out[f"kmp_extract_{label}_ms"] = round(statistics.median(times) * 1e3, 1)
    print(json.dumps(out) if args.json else "\n".join(f"{k:<28} {v}" for k, v in out.items()))
    return 0


def parser() -> Parser:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    ksub = p.add_subparsers(
        dest="kmp_command", required=True, parser_class=Parser, metavar="{extract,derive,compare,report,paper,bench}"
    )
    k = ksub.add_parser("extract", help="kMPs and synergies from a joint-angle log (.npz or .csv)")
    k.add_argument("log", type=Path, help="joint-angle log: .npz (t, q), .csv, or a run's telemetry")
    k.add_argument("--angles", choices=["measured", "commanded"], default="measured",
                   help="of a run's telemetry: the encoders' angles (default, as the paper's experimental kMPs) or "
                   "the commanded ones")  # fmt: skip
    k.add_argument("--components", type=int, default=4, help="kMPs to keep (default 4, as the paper)")
    k.add_argument("--out", type=output_file, required=True, help="gait library YAML to write")
    k.add_argument("--gait-name", default="trot", help="name of the logged gait (default trot)")
    k.add_argument("--source-offsets", help="footfall phases of the logged gait, e.g. LF=0,RF=0.5,LH=0.5,RH=0 "
                   "(default: the canonical ones of --gait-name, else read from the log; both printed)")  # fmt: skip
    k.add_argument("--derive", default="", help="comma-separated derived gaits: walk,pace,bound,gallop,pronk")
    k.add_argument(
        "--derive-spec",
        action="append",
        default=[],
        type=Path,
        help="stoch-derive/1 YAML of reshaped derived gaits (repeatable; overrides --derive of the same name)",
    )
    k.add_argument("--samples", type=int, default=128, help="samples per cycle (default 128)")
    k.add_argument("--reference-joint", default="LF_hip", help="joint whose peaks start cycles")
    k.add_argument("--trim", type=float, default=0.15, help="fraction dropped at each end (default 0.15)")
    k.set_defaults(func=cmd_kmp_extract)
    k = ksub.add_parser("derive", help="add derived (or reshaped) gaits to a library, over its kMPs")
    k.add_argument("library", type=Path, help="gait library YAML with the source gait (its reference cycle)")
    k.add_argument("--derive-spec", action="append", required=True, type=Path,
                   help="stoch-derive/1 YAML (stoch-pi reshape writes them; repeatable)")  # fmt: skip
    k.add_argument("--source", default="trot", help="the gait they derive from (default trot)")
    k.add_argument("--out", type=output_file, required=True, help="library to write (may be the input)")
    k.set_defaults(func=cmd_kmp_derive)
    k = ksub.add_parser("compare", help="cross-covariance and delay between two kMP sets")
    k.add_argument("a", help="LIB.yaml or LIB.yaml:GAIT")
    k.add_argument("b", help="LIB.yaml or LIB.yaml:GAIT")
    k.add_argument("--json", action="store_true")
    k.set_defaults(func=cmd_kmp_compare)
    k = ksub.add_parser("report", help="PNG figures of a library's kMPs, reconstructions and foot paths")
    k.add_argument("library", type=Path, help="gait library YAML")
    k.add_argument("--out", type=output_dir, required=True, help="folder for the figures")
    k.set_defaults(func=cmd_kmp_report)
    k = ksub.add_parser("paper", help="the paper's variance, cross-covariance and speed tables on our data")
    k.add_argument("library", type=Path, help="the gait library (its gaits' measured speeds)")
    for g in ("trot", "pace", "bound"):
        k.add_argument(f"--{g}", type=Path, required=True, help=f"library of a separately learned {g} (stoch-pi learn)")
    k.add_argument("--out", type=output_dir, required=True, help="folder for paper.md and its figures")
    k.set_defaults(func=cmd_kmp_paper)
    k = ksub.add_parser("bench", help="the extraction's time on synthetic logs of 4800 and 720 000 steps")
    k.add_argument("--repeats", type=int, default=3, help="runs per figure; the median is reported")
    k.add_argument("--json", action="store_true", help="one JSON object")
    k.set_defaults(func=cmd_kmp_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    return args.func(args)
