"""The ``sphmpi`` command: argument parsing only; the work lives in the library."""
from __future__ import annotations

import argparse
import sys


def _kernels(args):
    from sphmpi import kernels

    print(f"{'name':<16} {'dims':<8} {'support/h':>9}  reference")
    for name in kernels.names():
        dims = []
        for dim in (1, 2, 3):
            try:
                k = kernels.get(name, dim)
            except kernels.UnknownKernelError:
                continue
            dims.append(str(dim))
        print(f"{name:<16} {','.join(dims):<8} {k.support:>9g}  {k.reference}")
    return 0


def build_parser():
    from sphmpi import __version__

    parser = argparse.ArgumentParser(prog="sphmpi", description=__doc__.split(":")[0])
    parser.add_argument("--version", action="version", version=f"sphmpi {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("kernels", help="list the smoothing kernels").set_defaults(func=_kernels)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
