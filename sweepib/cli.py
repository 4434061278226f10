"""Command line: thin wrappers over the library.

User errors (bad scene, bad sweep, missing file) print one line to stderr
and exit with status 2; a run that diverges is a result (exit 0, status in
the file), and exit status 3 signals it when ``--strict`` is given.
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from .errors import SceneError

log = logging.getLogger("sweepib")


def _cmd_run(args) -> int:
    from . import simulate
    from .scene import apply_overrides, parse_set_options, read_scene_dict, scene_from_dict

    scene = scene_from_dict(apply_overrides(read_scene_dict(args.scene), parse_set_options(args.set)))
    out = Path(args.output) if args.output else Path("results") / f"{Path(args.scene).stem}.nc"
    ds = simulate(scene, output=out, progress=not args.quiet)
    a = ds.attrs
    msg = (f"{out}: status={a['status']} u_mean={float(ds.u_mean):.4g} "
           f"min_gap={a['min_gap']:.3g} steps={a['steps']} dt={a['dt']:.3g}s wall={a['wall_time']:.1f}s")
    if a["status"] != "ok":
        msg += f"\n  reason: {a['reason']} at t/T={a['fail_time']:.4g} ({a['fail_where']})"
    print(msg)
    return 3 if (args.strict and a["status"] != "ok") else 0


def _cmd_show(args) -> int:
    from .scene import apply_overrides, parse_set_options, read_scene_dict, scene_from_dict

    scene = scene_from_dict(apply_overrides(read_scene_dict(args.scene), parse_set_options(args.set)))
    print(scene.to_yaml(), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sweepib", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scene and write its NetCDF")
    r.add_argument("scene", help="scene YAML file")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set fluid.wo=2 (repeatable)")
    r.add_argument("-o", "--output", help="output NetCDF (default results/<scene>.nc)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    r.add_argument("--strict", action="store_true", help="exit 3 if the run does not finish ok")
    r.set_defaults(func=_cmd_run)

    s = sub.add_parser("show", help="print the fully resolved scene as YAML")
    s.add_argument("scene")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    s.set_defaults(func=_cmd_show)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except SceneError as exc:
        print(f"sweepib: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"sweepib: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
