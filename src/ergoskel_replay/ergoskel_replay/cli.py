"""The ``ergoskel`` command: the graph without ROS, and the tools around it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ergoskel_common.params import ParamError

from .bagio import BagError, print_progress
from .faults import FaultError


def _replay(args) -> int:
    from .faults import FaultSpec
    from .graph import GraphParams
    from .replay import replay
    from .report import human_summary

    params = GraphParams.from_yaml(args.params)
    faults = [FaultSpec.parse(text) for text in args.fault]
    summary = replay(args.bag, args.out, params, None if args.quiet else print_progress, faults)
    if not args.quiet:
        print('\r', end='', file=sys.stderr)
    print(human_summary(summary))
    print(f'wrote {args.out}/: bag/ ({summary["messages_written"]} messages), summary.json, '
          f'{", ".join(summary["figures"])}')
    return 0


def _synth(args) -> int:
    from .bagio import atomic_dir
    from .synth import LiftSpec, write_trial

    spec = LiftSpec(posture=args.posture, body_mass_kg=args.body_mass_kg,
                    height_m=args.height_m, load_kg=args.load_kg,
                    lift_duration_s=args.lift_duration_s, repetitions=args.repetitions,
                    rate_hz=args.rate_hz, seed=args.seed)
    out = Path(args.out)
    with atomic_dir(out.parent / (out.name + '.synth')) as tmp:
        trial = write_trial(tmp / out.name, spec)
        (tmp / out.name).rename(out)
    print(f'wrote {out}: {spec.posture}, {spec.load_kg:g} kg, {trial["t_s"].size} samples '
          f'at {spec.rate_hz:g} Hz')
    return 0


def _compare(args) -> int:
    from .compare import compare, format_table

    diffs = compare(args.recording, args.reference)
    print(format_table(diffs))
    bad = [d for d in diffs if d.missing or d.max_abs_diff > args.tolerance]
    print(f'{"agree" if not bad else "DIFFER"}: tolerance {args.tolerance:g} '
          f'in the units of each signal')
    return 1 if bad else 0


def _fault_sweep(args) -> int:
    from .fault_sweep import format_table, sweep
    from .graph import GraphParams

    bags = [Path(b) for b in args.bags] or sorted(
        p for p in Path('bags').iterdir() if (p / 'metadata.yaml').is_file())
    results = sweep(bags, GraphParams.from_yaml(args.params))
    print(format_table(results))
    return 1 if any(r.violations for r in results) else 0


def _params(args) -> int:
    from .config import default_markdown, default_yaml

    print(default_markdown() if args.markdown else default_yaml(), end='')
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='ergoskel', description=__doc__)
    sub = ap.add_subparsers(dest='command', required=True)

    p = sub.add_parser('replay', help='run the whole graph over a lift bag, in one process')
    p.add_argument('bag', help='rosbag2 MCAP bag folder (or its .mcap file)')
    p.add_argument('--out', required=True, help='output folder; must not exist or be empty')
    p.add_argument('--params', help='ROS 2 parameter YAML (the file the nodes read)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.add_argument('--fault', action='append', default=[], metavar='SPEC',
                   help='inject a fault, e.g. dropout:joints@2.0+0.3, nan:insole@2+0.01, '
                        'spike:, saturate:, freeze:, jump:, reorder:, param:pid.kp=10@2, '
                        'estop@3, rearm@5 (repeatable; see ergoskel_replay/faults.py)')
    p.set_defaults(func=_replay)

    p = sub.add_parser('synth', help='generate a lift trial bag from the sagittal lifter model')
    p.add_argument('out', help='bag folder to create')
    p.add_argument('--posture', default='stoop', choices=('stoop', 'semi_squat', 'squat'))
    p.add_argument('--body-mass-kg', type=float, default=78.0)
    p.add_argument('--height-m', type=float, default=1.75)
    p.add_argument('--load-kg', type=float, default=10.0)
    p.add_argument('--lift-duration-s', type=float, default=1.2)
    p.add_argument('--repetitions', type=int, default=1)
    p.add_argument('--rate-hz', type=float, default=1000.0)
    p.add_argument('--seed', type=int, default=0)
    p.set_defaults(func=_synth)

    p = sub.add_parser('compare', help='compare a recording of the graph with a replay output bag')
    p.add_argument('recording', help='bag recorded from the live graph (ros2 bag record)')
    p.add_argument('reference', help='output bag of ergoskel replay on the same input')
    p.add_argument('--tolerance', type=float, default=1e-9,
                   help='largest difference accepted; the graph computes in float64 like the '
                        'replay, so any difference is an ordering bug (default 1e-9)')
    p.set_defaults(func=_compare)

    p = sub.add_parser('fault-sweep', help='replay bags with every fault and check every '
                                           'safety guarantee on every sample')
    p.add_argument('bags', nargs='*', help='bag folders (default: every bag in ./bags)')
    p.add_argument('--params', help='ROS 2 parameter YAML (the file the nodes read)')
    p.set_defaults(func=_fault_sweep)

    p = sub.add_parser('params', help='print every parameter with its default, unit and range')
    p.add_argument('--markdown', action='store_true', help='as Markdown tables, not YAML')
    p.set_defaults(func=_params)

    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (BagError, ParamError, FaultError) as exc:
        print(f'\nergoskel: error: {" ".join(str(exc).split())}', file=sys.stderr)  # one line
        return 2


if __name__ == '__main__':
    sys.exit(main())
